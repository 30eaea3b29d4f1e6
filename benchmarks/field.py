"""Neural-field benchmark: speed, reconstruction and label propagation, default vs paper.

    python benchmarks/field.py [--scenes a,b] [--presets default,paper] [--geometry-s 30]
                               [--label-s 1.5] [--labels 20] [--json OUT]

Each preset runs in its own process (so peak RSS is its own). Per scene: posed RGB-D views
from the simulator become keyframes; the field trains `--geometry-s` seconds on geometry,
then receives oracle labels one by one, placed by the paper's entropy rule (clip at 0.7 of
the maximum) on keyframe 0 and read from the simulator's ground truth, like iLabel's
automatic queries, with `--label-s` seconds of training after each. The table plane is
labelled automatically from geometry. mIoU is measured on keyframe 0 at 160x120.

Bars (issue 4, 2-core CPU): >= 20 it/s at >= 1000 rays/it; 160x120 semantic+entropy render
<= 150 ms; depth MAE <= 1.5 cm after 30 s; mIoU >= 0.9 with <= 20 labels on
material-objects and rigidity-mix; default >= 10x faster than paper to the same mIoU;
peak RSS < 2 GB.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np
import torch

PROPERTY = {"material-objects": "material", "rigidity-mix": "rigidity",
            "laundry-pile": "material"}
EVAL_W, EVAL_H = 160, 120
CHECKPOINTS = (5, 10, 20)
#: The automatic table label is weak: it must not teach "table" to unlabelled objects.
TABLE_CONFIDENCE = 0.3


def miou(pred: np.ndarray, truth: np.ndarray) -> float:
    ious = []
    for c in np.unique(truth[truth >= 0]):
        union = ((pred == c) | (truth == c)) & (truth >= 0)
        ious.append(((pred == c) & (truth == c)).sum() / max(union.sum(), 1))
    return float(np.mean(ious))


def run_scene(scene: str, preset_name: str, geometry_s: float, label_s: float,
              labels: int, rule: str = "clip") -> dict:
    from probefield.field.config import preset
    from probefield.field.heads import HeadSpec
    from probefield.field.trainer import FieldTrainer
    from probefield.field.views import render_view
    from probefield.maps.table_model import restrict_table_class
    from probefield.plugin_host import shared_registry
    from probefield.selection.entropy_selector import clip_high, gaussian_smooth, pick_best
    from probefield.sim.factory import make_sim_robot

    robot = make_sim_robot(scene, seed=0, registry=shared_registry())
    frames = [robot.capture(c) for c in robot.world.view_cameras]
    prop_name = PROPERTY[scene]
    prop = robot.world.scene.properties[prop_name]
    trainer = FieldTrainer(preset(preset_name, threads=2),
                           [HeadSpec(prop_name, "categorical", tuple(prop.classes))])
    k = frames[0].intrinsics
    intr = (k.fx, k.fy, k.cx, k.cy)
    for frame in frames:
        trainer.add_frame(frame.rgb, frame.depth, frame.pose, intr, force_keyframe=True)
    truth = robot.ground_truth(frames[0])[prop_name]
    s = EVAL_W / k.width
    small = (k.fx * s, k.fy * s, k.cx * s, k.cy * s)
    depth_small = frames[0].depth[::4, ::4]
    truth_small = truth[::4, ::4]

    start = time.perf_counter()
    iterations = trainer.train(seconds=geometry_s)
    train_s = time.perf_counter() - start
    rays = iterations * trainer.config.training.rays_per_iteration

    errors, psnrs = [], []
    for frame in frames:  # reconstruction on every keyframe, at its own pose
        view = render_view(trainer.field, frame.pose, EVAL_W, EVAL_H, small,
                           depth=frame.depth[::4, ::4])
        true_depth = frame.true_depth[::4, ::4]
        ok = view.valid & (true_depth > 0)
        errors.append(float(np.abs(view.depth - true_depth)[ok].mean()))
        rgb = frame.rgb[::4, ::4].astype(float) / 255
        mse = float(((view.colour - rgb) ** 2)[ok].mean())
        psnrs.append(10 * np.log10(1.0 / max(mse, 1e-10)))

    points_z = _heights(frames[0], robot.world.scene.table.height)
    table_mask = (frames[0].depth > 0) & (points_z < 0.01)
    heights_small = np.where(frames[0].depth > 0, points_z, np.nan)[::4, ::4]
    table_class = prop.classes.index(robot.world.scene.table.material)
    trainer.add_mask_label(0, table_mask, prop_name, table_class, confidence=TABLE_CONFIDENCE)
    interior = _interior(truth_small)  # the feasibility rule's "away from boundaries"
    tried = np.zeros((EVAL_H, EVAL_W), bool)
    rng = np.random.default_rng(0)
    curve, render_ms = [], []
    label_wall = time.perf_counter()
    for n in range(1, labels + 1):
        t0 = time.perf_counter()
        view = render_view(trainer.field, frames[0].pose, EVAL_W, EVAL_H, small,
                           depth=depth_small)
        render_ms.append((time.perf_counter() - t0) * 1000)
        _, entropy_map = restrict_table_class(view.probabilities[prop_name], heights_small,
                                              table_class)
        score = {"clip": clip_high, "gaussian": gaussian_smooth, "max": np.asarray}[rule](
            entropy_map)
        while True:
            allowed = view.valid & ~tried & interior & ~table_mask[::4, ::4]
            pick = pick_best(score, allowed, rng)
            if pick is None:
                break
            r, c = pick
            tried[max(0, r - 2) : r + 3, max(0, c - 2) : c + 3] = True
            try:
                trainer.add_label(0, (c + 0.5) / s, (r + 0.5) / s, prop_name,
                                  int(truth_small[r, c]))
                break
            except ValueError:  # no valid depth there at training resolution: next best
                continue
        if pick is None:
            break
        trainer.train(seconds=label_s)
        if n in CHECKPOINTS or n == labels:
            view = render_view(trainer.field, frames[0].pose, EVAL_W, EVAL_H, small,
                               depth=depth_small)
            probs, _ = restrict_table_class(view.probabilities[prop_name], heights_small,
                                            table_class)
            predicted = np.where(view.valid, probs.argmax(-1), -1)
            curve.append({"labels": n, "miou": miou(predicted, truth_small),
                          "wall_s": time.perf_counter() - label_wall + train_s})
    robot.close()
    return {
        "scene": scene, "iterations_per_s": iterations / train_s, "rays_per_s": rays / train_s,
        "rays_per_iteration": trainer.config.training.rays_per_iteration,
        "depth_mae_cm": 100 * float(np.mean(errors)), "psnr_db": float(np.mean(psnrs)),
        "render_160x120_ms": float(np.median(render_ms)), "curve": curve,
    }


def _interior(labels: np.ndarray, radius: int = 2) -> np.ndarray:
    """Pixels whose whole (2r+1)^2 neighbourhood has their label (no boundary nearby)."""
    import cv2

    kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    out = np.zeros(labels.shape, bool)
    for c in np.unique(labels[labels >= 0]):
        out |= cv2.erode((labels == c).astype(np.uint8), kernel).astype(bool)
    return out


def _heights(frame, table_height: float) -> np.ndarray:
    from probefield.sim.ground_truth import point_map

    return point_map(frame)[..., 2] - table_height


def child(args: argparse.Namespace) -> None:
    torch.set_num_threads(2)
    out = {"preset": args.preset, "scenes": []}
    for scene in args.scenes.split(","):
        out["scenes"].append(run_scene(scene, args.preset, args.geometry_s, args.label_s,
                                       args.labels, args.rule))
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(out))


def report(results: list[dict]) -> None:
    print(f"{'preset':<8} {'scene':<17} {'it/s':>6} {'rays/s':>8} {'MAE cm':>7} {'PSNR':>6} "
          f"{'render ms':>9}  mIoU@5/10/20 (wall s)")
    for result in results:
        for s in result["scenes"]:
            curve = "  ".join(f"{p['miou']:.3f}({p['wall_s']:.0f}s)" for p in s["curve"])
            print(f"{result['preset']:<8} {s['scene']:<17} {s['iterations_per_s']:6.1f} "
                  f"{s['rays_per_s']:8.0f} {s['depth_mae_cm']:7.2f} {s['psnr_db']:6.1f} "
                  f"{s['render_160x120_ms']:9.1f}  {curve}")
        print(f"{result['preset']:<8} peak RSS {result['peak_rss_mb']:.0f} MB")
    if len(results) == 2:
        by = {r["preset"]: {s["scene"]: s for s in r["scenes"]} for r in results}
        for scene in by.get("default", {}):
            d, p = by["default"][scene], by["paper"][scene]
            best_paper = max(p["curve"], key=lambda x: x["miou"])
            reach = next((x for x in d["curve"] if x["miou"] >= best_paper["miou"]), None)
            its = d["iterations_per_s"] / p["iterations_per_s"]
            where = f"{reach['wall_s']:.0f} s" if reach else "not reached"
            print(f"{scene}: paper's best mIoU {best_paper['miou']:.3f} took it "
                  f"{best_paper['wall_s']:.0f} s; default: {where} (first checkpoint at or "
                  f"above it); iterations/s ratio {its:.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="material-objects,rigidity-mix,laundry-pile")
    parser.add_argument("--presets", default="default,paper")
    parser.add_argument("--preset", help=argparse.SUPPRESS)
    parser.add_argument("--geometry-s", type=float, default=30.0)
    parser.add_argument("--label-s", type=float, default=1.5)
    parser.add_argument("--labels", type=int, default=20)
    parser.add_argument("--rule", choices=("clip", "gaussian", "max"), default="clip",
                        help="oracle query rule on the entropy map")
    parser.add_argument("--json", help="also write the raw results here")
    args = parser.parse_args()
    if args.preset:
        child(args)
        return
    results = []
    for name in args.presets.split(","):
        cmd = [sys.executable, __file__, "--preset", name, "--scenes", args.scenes,
               "--geometry-s", str(args.geometry_s), "--label-s", str(args.label_s),
               "--labels", str(args.labels), "--rule", args.rule]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    report(results)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
