"""The initial scan: reachable wrist-camera views, each captured as a keyframe.

The views come from `motion.scan_views` (a ring aimed at the table centre); the arm moves
between them with checked transfers, and each capture is posed by the arm state at capture.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import Any

import cv2
import numpy as np

from probefield.camera.rgbd import RGBDFrame, back_project
from probefield.camera.scan_view import ScanView
from probefield.experiment.run_config import ScanConfig
from probefield.field.trainer import FieldTrainer
from probefield.motion.collision_world import CollisionWorld, TableBox
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.scan_views import overhead_view, scan_views
from probefield.robot.backend import OwnRobotModel, SimulatorFacilities
from probefield.scenes.schema import Scene
from probefield_sdk import MotionFailed

log = logging.getLogger(__name__)


#: Pixels (at 320 px across; scaled with the image) around the arm's own pixels whose depth
#: is dropped with them: a pixel straddling the arm's silhouette reads between the arm and
#: what lies behind it (a flying pixel), a point in mid-air beyond the filter's 2 cm.
SILHOUETTE_PX_AT_320 = 2


class ScanFailed(RuntimeError):
    """No view of the scan could be reached: the scene or the robot set-up is wrong."""


def self_filtered(robot: PlannedRobot, frame: RGBDFrame) -> RGBDFrame:
    """The frame with depth removed where it sees the arm itself (robot self-filter)."""
    return _self_filter(robot, frame)[0]


def _self_filter(robot: PlannedRobot, frame: RGBDFrame) -> tuple[RGBDFrame, float]:
    """(the filtered frame, the fraction of its pixels that saw the arm)."""
    k = frame.intrinsics
    points = back_project(frame.depth, frame.pose, (k.fx, k.fy, k.cx, k.cy))
    on_robot = (frame.depth > 0) & robot.world.robot_points(points,
                                                            robot.backend.joint_positions())
    if on_robot.any():
        # the rim of the arm's silhouette too: left in, its flying pixels became a column
        # of the capture's obstacle in mid-air, and a poke pressed the hand into it
        # (gen:rigidity:9: "the arm is in contact", the run stopped stuck)
        r = max(1, round(SILHOUETTE_PX_AT_320 * frame.depth.shape[1] / 320))
        rim = cv2.dilate(on_robot.astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8))
        on_robot = rim.astype(bool) & (frame.depth > 0)
        log.debug("self-filter: %d robot pixels removed", int(on_robot.sum()))
        frame = dataclasses.replace(frame, depth=np.where(on_robot, 0.0, frame.depth).astype(
            frame.depth.dtype))
    return frame, float(on_robot.mean())


def capture_view(robot: PlannedRobot, q: np.ndarray, trainer: FieldTrainer,
                 simulator: SimulatorFacilities | None = None,
                 moving: AbstractContextManager[Any] | None = None) -> ScanView:
    """Move to `q` (inside `moving`, the training while the arm moves), capture, add the
    frame as a keyframe; with a `simulator`, the truth of the capture too."""
    with moving if moving is not None else nullcontext():
        robot.move_joints(q)
    frame, robot_fraction = _self_filter(robot, robot.backend.capture())
    k = frame.intrinsics
    kf = trainer.add_frame(frame.rgb, frame.depth, frame.pose, (k.fx, k.fy, k.cx, k.cy),
                           force_keyframe=True)
    assert kf is not None
    truth = simulator.ground_truth(frame) if simulator is not None else None
    return ScanView(np.asarray(q, float).copy(), frame, kf.index, truth, robot_fraction)


def planning_models(backend: Any, scene: Scene) -> tuple[ArmKinematics, CollisionWorld]:
    """The kinematics (the backend's own `urdf` when it has one, a real cell's) and the
    collision world (the scene's table) a run plans with; the dry run uses the same."""
    kinematics = ArmKinematics(backend.urdf if isinstance(backend, OwnRobotModel) else None)
    return kinematics, CollisionWorld(kinematics, TableBox.of(scene.table))


def scan_goals(kinematics: ArmKinematics, world: CollisionWorld, scene: Scene,
               scan_config: ScanConfig, seed: int) -> list[np.ndarray]:
    """The joint goals of the scan's ring around the table centre, in the order visited;
    the dry run plans these same goals (`scan_plan`). The ring is the run config's where it
    sets one, else the scene's (a generated scene draws its own)."""
    centre = np.array([*scene.table.center, scene.table.height])
    radius, height, phase = scan_ring(scene, scan_config)
    return list(scan_views(kinematics, world, centre, n=scan_config.views, radius=radius,
                           height=height, seed=seed, phase_rad=np.radians(phase)))


def scan_sequence(kinematics: ArmKinematics, world: CollisionWorld, scene: Scene,
                  scan_config: ScanConfig, seed: int
                  ) -> tuple[list[np.ndarray], np.ndarray | None]:
    """The scan's joint goals: the ring's, in the order visited (`scan_goals`), and the
    overhead view's, visited last (None: `scan.overhead_view` off, or out of reach). The
    run and its dry run both scan these."""
    goals = scan_goals(kinematics, world, scene, scan_config, seed)
    if not scan_config.overhead_view:
        return goals, None
    centre = np.array([*scene.table.center, scene.table.height])
    return goals, overhead_view(kinematics, world, centre, scan_config.overhead_height_m, seed)


def look_from(robot: PlannedRobot, q: np.ndarray,
              moving: AbstractContextManager[Any] | None = None) -> ScanView | None:
    """Move to `q` (inside `moving`) and capture, not as a keyframe (`keyframe` -1): the
    overhead view, where the arm waits and looks for disturbances. Kept out of the field's
    training, its light straight from above (the arm's shadow over the scene, a brighter
    exposure) would teach the colour head colours no other view shows. None: not reached."""
    try:
        with moving if moving is not None else nullcontext():
            robot.move_joints(q)
    except MotionFailed as exc:
        log.warning("overhead view not reached (%s): the arm waits at the interaction view",
                    exc)
        return None
    frame, robot_fraction = _self_filter(robot, robot.backend.capture())
    return ScanView(np.asarray(q, float).copy(), frame, -1, None, robot_fraction)


def scan_ring(scene: Scene, scan_config: ScanConfig) -> tuple[float, float, float]:
    """(radius m, height m, phase deg) of the scan ring: each field the run config's where
    it is set, else the scene's."""
    ring = scene.scan
    return (scan_config.radius_m if scan_config.radius_m is not None else ring.radius_m,
            scan_config.height_m if scan_config.height_m is not None else ring.height_m,
            scan_config.phase_deg if scan_config.phase_deg is not None else ring.phase_deg)


def scan(robot: PlannedRobot, trainer: FieldTrainer, goals: list[np.ndarray],
         simulator: SimulatorFacilities | None = None,
         moving: Callable[[], AbstractContextManager[Any]] | None = None) -> list[ScanView]:
    """Capture the views at joint `goals` (`scan_goals`), in order; one that cannot be
    reached is skipped. `moving`: what the moves to the second view on run inside, the
    field training on the keyframes so far while the arm moves (`FitWhileMoving`)."""
    views: list[ScanView] = []
    for q in goals:
        try:
            during = moving() if moving is not None and views else None
            views.append(capture_view(robot, q, trainer, simulator, during))
        except MotionFailed as exc:  # a view that cannot be reached is skipped, not fatal
            log.warning("scan view skipped: %s", exc)
    if not views:
        raise ScanFailed(f"none of the {len(goals)} scan views could be reached and "
                         "captured; check the scene's table centre and the scan "
                         "radius/height")
    log.info("scan: %d keyframes", len(views))
    return views


def interaction_view_first(views: list[ScanView], first_q: np.ndarray | None
                           ) -> list[ScanView]:
    """The views with the interaction view first: the one at `first_q` (the first scan's
    interaction view: a re-scan then sees, and scores, what the first scan did), else the
    view that sees least of the arm and most of the scene."""
    if first_q is not None:
        for i, view in enumerate(views):
            if np.allclose(view.q, first_q, atol=1e-6):
                return [view, *views[:i], *views[i + 1:]]
        log.warning("the first interaction view cannot be reached now; choosing targets "
                    "in (and scoring) the scan view that sees least of the arm")
    best = min(range(len(views)), key=lambda i: (round(views[i].robot_fraction, 2),
                                                 -float((views[i].frame.depth > 0).mean())))
    return [views[best], *views[:best], *views[best + 1:]]
