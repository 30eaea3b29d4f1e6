"""Simulator speed: RGB-D rendering, physics real-time factor, scene build time.

    python benchmarks/sim.py [--renders N]

Bars (issue 3, 2-core CPU): 640x480 RGB-D render <= 50 ms; physics >= 5x real time while
the arm moves; scene build (cloth from cache) <= 5 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from probefield.plugin_host import shared_registry
from probefield.scenes import builtin_scene_names
from probefield.sim.factory import make_sim_robot
from probefield.sim.scene_builder import TIMESTEP
from probefield_sdk import GuardedMove, Pose


def median_ms(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1000


def realtime_factor(robot, motion) -> float:
    steps, start = robot.steps, time.perf_counter()
    motion()
    return (robot.steps - steps) * TIMESTEP / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--renders", type=int, default=20)
    args = parser.parse_args()

    robot = make_sim_robot("material-objects", registry=shared_registry())
    camera = robot.world.view_cameras[0]
    robot.capture(camera)  # first render initialises the GL context
    cam = robot._cameras[camera]
    rgbd = median_ms(lambda: cam.capture(robot.data, robot.rng, segmentation=False), args.renders)
    full = median_ms(lambda: robot.capture(camera), args.renders)
    clean = median_ms(
        lambda: cam.capture(robot.data, robot.rng, noise=False, segmentation=False), args.renders
    )
    print(f"640x480 RGB-D capture (noise model on):        median {rgbd:6.1f} ms (bar <= 50 ms)")
    print(f"640x480 RGB-D, renders only (no noise):        median {clean:6.1f} ms")
    print(f"640x480 RGB-D + ground-truth segmentation:     median {full:6.1f} ms")
    robot.close()

    robot = make_sim_robot("tiny-test", registry=shared_registry())
    soft = robot.world.scene.objects[0]
    top = np.array(soft.pose.position) + [0, 0, soft.shape.size[2] / 2]
    above = Pose.approaching(top + [0, 0, 0.06], [0, 0, -1])
    transfer = realtime_factor(robot, lambda: robot.move_to(above, tool="poke_tip"))
    press = GuardedMove([0, 0, -1], 0.08, 0.01, 15.0, "poke_tip")
    guarded = realtime_factor(robot, lambda: robot.guarded_move(press))
    home = realtime_factor(robot, lambda: robot.move_joints(robot.world.home))
    print(f"physics, transfer to a pre-poke pose:          {transfer:5.1f}x real time (bar >= 5x)")
    print(f"physics, guarded press into a soft top:        {guarded:5.1f}x real time (bar >= 5x)")
    print(f"physics, joint move back home:                 {home:5.1f}x real time")
    robot.close()

    for name in builtin_scene_names():
        make_sim_robot(name, registry=shared_registry()).close()  # fills the cloth cache if needed
        start = time.perf_counter()
        make_sim_robot(name, registry=shared_registry()).close()
        print(f"build {name:<18} (cloth from cache): {time.perf_counter() - start:6.2f} s "
              "(bar <= 5 s)")


if __name__ == "__main__":
    main()
