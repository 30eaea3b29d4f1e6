"""How well a run's readings map the interaction view by position alone.

    python benchmarks/nearest_label_ceiling.py RECORD [RECORD ...] [--at 10,20,30]

For a categorical record made in simulation: every measured non-table pixel of the
interaction view gets the class of the nearest successful reading's 3D point (the table is
taken as known, as the table model makes it), and that map is scored with the run's own
mIoU. Where the run's map scores about the same, the field adds nothing beyond the
positions of its readings, and better maps need better-placed readings (or a field that sees
what separates the objects). Used for the laundry-pile analysis in docs/results.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from probefield.camera.rgbd import back_project
from probefield.camera.scan_view import project
from probefield.experiment.run_config import load_run_config
from probefield.experiment.scan import planning_models, scan_goals
from probefield.plugin_host import shared_registry
from probefield.scenes.loading import load_scene
from probefield.sim.factory import make_sim_robot

STRIDE = 4


def first_view(record: Path):  # type: ignore[no-untyped-def]
    """(frame, truth, head) of the record's interaction view, re-captured in a fresh sim."""
    config = load_run_config(record / "config.yaml")
    loaded = load_scene(config.scene)
    kinematics, world = planning_models(None, loaded.scene)
    goals = scan_goals(kinematics, world, loaded.scene, config.scan, config.seed)
    robot = make_sim_robot(loaded, seed=config.seed, registry=shared_registry())
    try:
        robot.move_joints(goals[0])
        frame = robot.capture()
        head = next(iter(loaded.scene.properties))
        return frame, robot.ground_truth(frame)[head], head
    finally:
        robot.close()


def nearest_label_miou(frame, truth: np.ndarray, points: np.ndarray,  # type: ignore[no-untyped-def]
                       values: np.ndarray) -> float:
    k, s = frame.intrinsics, STRIDE
    xyz = back_project(frame.depth[::s, ::s], frame.pose, (k.fx / s, k.fy / s, k.cx / s,
                                                          k.cy / s))
    gt = truth[::s, ::s]
    valid = (frame.depth[::s, ::s] > 0) & (gt >= 0)
    objects = valid & (gt > 0)
    predicted = np.where(gt == 0, 0, -1)
    d2 = ((xyz[objects][:, None, :] - points[None]) ** 2).sum(-1)
    predicted[objects] = values[d2.argmin(1)]
    ious = [((predicted == c) & (gt == c) & valid).sum() / max(((predicted == c) | (gt == c))
                                                              [valid].sum(), 1)
            for c in np.unique(gt[valid])]
    return float(np.mean(ious))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("records", nargs="+", type=Path)
    parser.add_argument("--at", default="10,20,30", help="interaction counts to score at")
    args = parser.parse_args()
    counts = [int(n) for n in args.at.split(",")]
    for record in args.records:
        entries = [json.loads(line) for line in
                   (record / "interactions.jsonl").read_text().splitlines() if line.strip()]
        frame, truth, head = first_view(record)
        first = next(e for e in entries if e["success"])
        hit = project(np.asarray(first["point"]), frame)
        if hit is None or np.hypot(hit[0] - first["pixel_native"][0],
                                   hit[1] - first["pixel_native"][1]) > 8:
            raise SystemExit(f"{record}: could not re-create its interaction view (the first "
                             "scan view was probably unreachable in that run)")
        for n in counts:
            done = [e for e in entries[:n] if e["success"] and e["label"] is not None]
            if not done or n > len(entries):
                continue
            points = np.array([e["point"] for e in done])
            values = np.array([int(e["label"]["value"]) for e in done])
            ceiling = nearest_label_miou(frame, truth, points, values)
            run = entries[n - 1]["metrics"].get(f"{head}.miou", entries[n - 1]["metrics"]
                                                .get("miou"))
            print(f"{record.name}: after {n} interactions, nearest-reading mIoU "
                  f"{ceiling:.3f}, the run's map {run:.3f}")


if __name__ == "__main__":
    main()
