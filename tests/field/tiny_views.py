"""The field tests' scene: two posed RGB-D views of tiny-test (a soft and a rigid box) from its
fixed cameras, with their rigidity truth and pixel owners."""

from __future__ import annotations

from typing import Any

from probefield.plugin_host import shared_registry
from probefield.sim.factory import make_sim_robot
from probefield.sim.ground_truth import pixel_owners


def capture_tiny_test() -> tuple[list[Any], list[Any], list[Any]]:
    """(frames, rigidity truth per frame, pixel owners per frame)."""
    robot = make_sim_robot("tiny-test", seed=0, registry=shared_registry())
    frames = [robot.capture(c) for c in robot.world.view_cameras[:2]]
    truth = [robot.ground_truth(f)["rigidity"] for f in frames]
    owner = [pixel_owners(f.segmentation, robot.world.geom_owner) for f in frames]
    robot.close()
    return frames, truth, owner


def intrinsics(frame: Any) -> tuple[float, float, float, float]:
    k = frame.intrinsics
    return (k.fx, k.fy, k.cx, k.cy)
