"""The map as it grows, kept and shown: the record's snapshots and what observers are told.

Kept apart from the loop's steps so the loop reads as the paper's algorithm; everything
here is a copy taken on the loop's thread in milliseconds (weights, a few points), and
the work on it (meshing, drawing) belongs to the observer's own thread.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.field.trainer import FieldTrainer
from probefield.maps.mesh_box import mesh_box
from probefield.motion.planned_robot import PlannedRobot
from probefield.record.run_observer import RunObserver
from probefield.record.run_record import RunRecord
from probefield.scenes.schema import Scene
from probefield_sdk import InteractionFailed

log = logging.getLogger(__name__)

#: Feasible surface points sent to an observer that shows candidates: enough to see the
#: region the rules kept, few enough to cost nothing.
MAX_CANDIDATES = 1500
#: The scan's keyframe cameras in the record (camera-to-world, vertical fov, aspect).
VIEWS = "views.json"


class RunWatch:
    """Snapshots into the record, and the observer's view of the run."""

    def __init__(self, config: RunConfig, scene: Scene, record: RunRecord,
                 trainer: FieldTrainer, robot: PlannedRobot, observer: RunObserver) -> None:
        self.config, self.scene, self.record = config, scene, record
        self.trainer, self.robot, self.observer = trainer, robot, observer
        self.watched = type(observer) is not RunObserver
        self.bounds: tuple[np.ndarray, np.ndarray] | None = None

    def scanned(self, state: RunState, index: int) -> None:
        """After the scan (and fit): the cameras (`views.json`, for a replay), the arm, the
        first map."""
        cameras = []
        for view in state.views:
            intr = view.frame.intrinsics
            fov = 2.0 * math.atan(intr.height / (2.0 * intr.fy))
            cameras.append((np.asarray(view.frame.pose, float), fov, intr.width / intr.height))
        try:
            self.record.write_json(VIEWS, {"cameras": [
                {"pose": pose.tolist(), "fov_rad": fov, "aspect": aspect}
                for pose, fov, aspect in cameras]})
        except OSError as exc:
            log.warning("%s not written: %s", VIEWS, exc)
        if self.watched:
            self.bounds = None  # a new scan: its surface box is measured afresh
            self.observer.scanned(cameras, self.robot.backend.joint_positions())
        self.mapped(state, index)

    def mapped(self, state: RunState, index: int) -> None:
        """The field after interaction `index` (0: the scan): a snapshot if the run keeps
        them, and the observer's copy."""
        weights = None
        if self.config.snapshots:
            weights = self.trainer.weights_copy()
            try:
                self.record.save_snapshot(index, weights)
            except OSError as exc:  # the record's own files come first; a replay does without
                log.warning("snapshot %d not written: %s", index, exc)
        if not self.watched:
            return
        if self.bounds is None:  # once per scan: it reads every view's depth
            self.bounds = mesh_box(self.scene, state.views, self.trainer.config.sampling.near,
                                   above_table=False)
        # the weights are the snapshot's copy, or taken only while someone is looking
        if weights is None and self.observer.active:
            weights = self.trainer.weights_copy()
        if weights is not None:
            self.observer.mapped(weights, *self.bounds, index)
        self.observer.arm(self.robot.backend.joint_positions())

    def selected(self, mode: Any, selection: Any, view_maps: Any, index: int) -> None:
        """The chosen target, the tool's approach to it and the candidates the rules kept."""
        if not self.watched:
            return
        try:
            approach = np.asarray(mode.approach(selection.point, selection.normal)[0].position)
        except (InteractionFailed, ValueError):
            approach = None
        candidates = None
        if self.observer.wants_candidates and self.observer.active:
            surface = view_maps.surface
            mask, _ = mode.feasibility.evaluate(surface)
            points = surface.points[mask & surface.valid]
            if len(points) > MAX_CANDIDATES:
                keep = np.linspace(0, len(points) - 1, MAX_CANDIDATES).astype(int)
                points = points[keep]
            candidates = np.asarray(points, float)
        self.observer.selected(np.asarray(selection.point, float),
                               np.asarray(selection.normal, float), approach, candidates,
                               dict(selection.rejected), index)
        self.observer.arm(self.robot.backend.joint_positions())
