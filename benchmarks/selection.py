"""One selection step on a trained field: render, mask, rank, IK + path check.

    python benchmarks/selection.py [--scene rigidity-mix] [--train-s 10] [--steps 5]
                                   [--strategy reach|entropy]

Bar (issue 5, 2-core CPU): one selection step (render 160x120, sharpen the map at the
capture's breaks as the loop does, mask, pick a feasible target with IK + path check) <= 1 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from probefield.experiment.run_config import SelectionConfig
from probefield.feasibility.mask import FeasibilityMask, QueryMask
from probefield.feasibility.rules import OffBoundaries, OffTablePlane, ReachRule
from probefield.field.config import preset
from probefield.field.geometry import surface_maps
from probefield.field.heads import HeadSpec
from probefield.field.trainer import FieldTrainer
from probefield.field.views import render_view
from probefield.maps.edge_aware_map import diffuse_within, fill_breaks
from probefield.maps.table_model import above_table
from probefield.maps.uncertainty import normalised_entropy
from probefield.maps.view_maps import view_breaks
from probefield.motion.collision_world import CollisionWorld
from probefield.motion.kinematics import ArmKinematics
from probefield.plugin_host import load_plugins, shared_registry
from probefield.selection.reach import ReachStrategy
from probefield.selection.selection_step import select_target
from probefield.selection.strategies import EntropyStrategy
from probefield.sim.factory import make_sim_robot
from probefield_sdk import Pose
from probefield_sdk.mode_parts import build_mode

W, H = 160, 120
REFINE_ITERATIONS = SelectionConfig().refine_iterations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="rigidity-mix")
    parser.add_argument("--train-s", type=float, default=10.0)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--strategy", choices=("reach", "entropy"), default="reach",
                        help="reach (the run's default) or the paper's entropy rule")
    args = parser.parse_args()
    torch.set_num_threads(2)

    robot = make_sim_robot(args.scene, registry=shared_registry())
    frames = [robot.capture(c) for c in robot.world.view_cameras]
    prop = robot.world.scene.properties["rigidity"]
    trainer = FieldTrainer(preset("default"), [HeadSpec("rigidity", "categorical",
                                                        tuple(prop.classes))])
    k = frames[0].intrinsics
    for frame in frames:
        trainer.add_frame(frame.rgb, frame.depth, frame.pose, (k.fx, k.fy, k.cx, k.cy),
                          force_keyframe=True)
    trainer.train(seconds=args.train_s)
    kinematics = ArmKinematics()
    world = CollisionWorld(kinematics)
    poke = build_mode(load_plugins(), "poke")
    feasibility = FeasibilityMask([poke.feasibility, OffTablePlane(), OffBoundaries(),
                                   ReachRule((0.0, 0.0), 0.8)])
    strategy = ReachStrategy() if args.strategy == "reach" else EntropyStrategy()
    query = QueryMask((H, W))
    s = W / k.width
    small = (k.fx * s, k.fy * s, k.cx * s, k.cy * s)
    q_now = robot.joint_positions()
    table = robot.world.scene.table.height

    def pre_contact(point: np.ndarray, normal: np.ndarray) -> np.ndarray:
        return Pose.approaching(point + 0.05 * normal, -normal).matrix

    times, picks = [], []
    for _ in range(args.steps):
        start = time.perf_counter()
        view = render_view(trainer.field, frames[0].pose, W, H, small,
                           depth=frames[0].depth[::4, ::4])
        maps = surface_maps(np.where(view.valid, view.depth, 0.0), frames[0].pose, small, table)
        breaks = view_breaks(frames[0], 4)
        probs = diffuse_within(view.probabilities["rigidity"], breaks, view.valid,
                               REFINE_ITERATIONS)
        probs = fill_breaks(probs, breaks, view.valid, frames[0].depth[::4, ::4],
                            above_table(maps.height))
        # what reach reads besides entropy: the surface's points, the field's where the
        # capture has holes, and the table (here by height, the loop's table model aside)
        points = np.where(maps.valid[..., None], maps.points, np.nan)
        chosen = select_target(maps, {"entropy": normalised_entropy(probs),
                                      "rgb": view.colour, "depth": view.depth,
                                      "points": points, "field_points": points,
                                      "table": maps.valid & ~above_table(maps.height),
                                      "measured": np.zeros((0, 3)),
                                      "tool_point": np.array([0.4, 0.0, 0.4])},
                               strategy, feasibility, query, kinematics, world, q_now,
                               pre_contact, tool="poke_tip")
        times.append(time.perf_counter() - start)
        picks.append(None if chosen is None else (chosen.pixel, chosen.candidates))
    print(f"selection step on {args.scene} (160x120, {args.strategy} on the sharpened map, "
          f"poke rule + reach/table/boundary, IK + path check): "
          f"median {statistics.median(times) * 1000:.0f} ms, "
          f"max {max(times) * 1000:.0f} ms over {args.steps} steps (bar <= 1000 ms)")
    print(f"picks (pixel, candidates ranked): {picks}")
    print(f"query mask: {query.summary()}")


if __name__ == "__main__":
    main()
