"""When the scene changes under the loop: a mode that moves things, a disturbance
(re-scan, labels replayed by their 3D points) and getting back to the view after acting.

A mixin of `Experimenter` (`experimenter.py`), which owns the state named below.
"""

from __future__ import annotations

import logging
from collections import Counter
from typing import Any

import numpy as np

from probefield.camera.scan_view import ScanView
from probefield.evaluation.segment_baseline import segment_images
from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.disturbance import DisturbanceDetector, depth_disagreement
from probefield.experiment.label_placement import anchor, reading_point, replay_labels
from probefield.experiment.run_config import RunConfig
from probefield.experiment.scan import capture_view, self_filtered
from probefield.feasibility.mask import QueryMask
from probefield.field.trainer import FieldTrainer
from probefield.motion.planned_robot import PlannedRobot
from probefield.selection.strategies import SegmentStrategy
from probefield_sdk import MotionFailed, Pose

log = logging.getLogger(__name__)

#: Training (s) on a fresh scan when weights come from a checkpoint or a re-scan.
REFIT_S = 5.0


class SceneChanges:
    """Keeps the views, labels and query masks true to the scene as it now is."""

    config: RunConfig
    backend: Any
    trainer: FieldTrainer
    robot: PlannedRobot
    world: Any
    mesh: Any
    modes: list[ActiveMode]
    views: list[ScanView]
    entries: list[dict[str, Any]]
    failures: Counter[str]
    disturbance: DisturbanceDetector
    rescans: int
    _mesh_stale: bool

    def _return_to_view(self) -> None:
        """Back to the interaction view; if the planner refuses, lift the tool and go back
        checking against the table only.

        The view is a configuration the scan reached before the mesh existed; a refusal
        there comes from a spurious blob of the field's mesh near the arm, and aborting the
        run for it would lose more than the backend's own contact stop risks.
        """
        goal = self.views[0].q
        try:
            self.robot.move_joints(goal)
            return
        except MotionFailed as exc:
            log.warning("return to the view refused (%s); planning against the table only",
                        exc)
        self.world.remove("scene")
        try:
            try:
                self.robot.move_joints(goal)
            except MotionFailed as exc:
                log.warning("still refused (%s); lifting the tool first", exc)
                here = self.backend.tool_pose("poke_tip")
                self.backend.move_to(Pose(here.position + [0.0, 0.0, 0.1], here.rotation),
                                     tool="poke_tip")
                self.robot.move_joints(goal)
        finally:
            if self.mesh is not None:
                self.world.add_mesh("scene", self.mesh)

    def _look_again(self, mode: ActiveMode, index: int, latest: dict[str, Any]) -> bool:
        """Capture the interaction view again: a new keyframe after a scene change, else
        the disturbance test (and a re-scan when it fires). `latest`: the entry of the
        interaction just done, not yet in `entries`, put back with them."""
        view = self.views[0]
        if mode.parts.manifest.changes_scene:
            with self._timed("scan"):
                fresh = capture_view(self.robot, view.q, self.trainer)
                self.trainer.single_frame()
                self.views = [fresh]
                for m in self.modes:
                    m.queries = {fresh.keyframe: self._replayed_queries(fresh)}
                self._label_table()
                if self.config.training.keep_labels_after_change:
                    replay_labels(self.trainer, self.views, self.modes, self.entries)
                    if latest["labelled_keyframes"]:
                        value = latest["label"]["value"]
                        target = int(value) if mode.head.kind == "categorical" else float(value)
                        anchor(self.trainer, self.views, np.asarray(latest["point"]),
                               mode.head.name, target, float(latest["label"]["confidence"]))
            self._mesh_stale = True  # rebuilt once the field has trained on the new frame
            return False
        if not self.config.disturbance.enabled:
            return False
        if not self.disturbance.check(self._disagreement(self_filtered(self.robot,
                                                                       self.backend.capture()))):
            return False
        if self.rescans >= self.config.disturbance.max_rescans:
            log.warning("disturbance after interaction %d, but the re-scan budget (%d) is spent",
                        index + 1, self.config.disturbance.max_rescans)
            return True
        self.rescans += 1
        self.on_phase(f"disturbance after interaction {index + 1}: re-scanning")
        self._rescan(latest)
        return True

    def _disagreement(self, frame: Any) -> float:
        with self.trainer.lock:
            return depth_disagreement(self.trainer.field, self.views[0], frame,
                                      self.config.selection.width)

    def _rescan(self, latest: dict[str, Any] | None = None) -> None:
        """Forget the keyframes (keep the weights), scan again, put the labels back (those
        of `entries` and of `latest`)."""
        with self.trainer.lock:
            self.trainer.keyframes.frames.clear()
        # the scene changed: more than a resume's refit, the weights know the old scene
        self._scan_and_fit(max(REFIT_S, self.config.scan.geometry_s / 3))
        self._replay(self.entries, latest)

    def _replay(self, entries: list[dict[str, Any]], latest: dict[str, Any] | None = None
                ) -> None:
        """Labels back by their 3D points, and the tried points masked, on the new views;
        `latest` (an interaction not yet in `entries`) with them."""
        every = [*entries, *([latest] if latest is not None else [])]
        replay_labels(self.trainer, self.views, self.modes, every)
        for mode in self.modes:
            mode.queries = {v.keyframe: self._replayed_queries(v, every, mode.id)
                            for v in self._query_views()}
            if isinstance(mode.strategy, SegmentStrategy):
                self._segments_read(mode, every)
        if not self.entries:
            self.entries = list(entries)
            self.failures = Counter(e["reason"] for e in entries if not e["success"])

    def _segments_read(self, mode: ActiveMode, entries: list[dict[str, Any]]) -> None:
        """The segment baseline's bookkeeping after a resume or a re-scan: the segments
        holding the mode's earlier interactions (tried or read) are done."""
        view, width = self._query_views()[0], self.config.selection.width
        pixels = [view.selection_pixel(reading_point(e), width, visible=False)
                  for e in entries if e["mode"] == mode.id]
        mode.strategy.mark_read(segment_images(view, width), [p for p in pixels if p is not None])

    def _replayed_queries(self, view: ScanView, entries: list[dict[str, Any]] | None = None,
                          mode_id: str | None = None) -> QueryMask:
        """A fresh query mask of `view` with the points already tried masked."""
        query = self._new_query(view)
        for entry in entries if entries is not None else self.entries:
            if mode_id is not None and entry["mode"] != mode_id:
                continue
            pixel = view.selection_pixel(reading_point(entry), self.config.selection.width)
            if pixel is not None:
                query.mark(*pixel, entry["reason"] or "tried", 2)
        return query
