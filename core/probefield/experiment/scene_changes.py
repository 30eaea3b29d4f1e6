"""When the scene changes under the loop: a mode that moves things, a disturbance
(re-scan, labels replayed by their 3D points) and getting back to the view after acting.

`replay` is the one way recorded interactions go back into a fresh set of views: after a
scene-changing mode, a disturbance's re-scan and `--resume`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np

from probefield.camera.scan_view import ScanView
from probefield.evaluation.segment_baseline import segment_images
from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.disturbance import DisturbanceDetector
from probefield.experiment.label_placement import anchor, replay_labels
from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.experiment.scan import capture_view, self_filtered
from probefield.experiment.survey import Survey
from probefield.feasibility.mask import QueryMask
from probefield.feasibility.unreadable import READING_FAILURES, mask_unreadable
from probefield.field.trainer import FieldTrainer
from probefield.motion.collision_world import CollisionWorld
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.planner import PlanningFailed
from probefield.record.interaction import Interaction
from probefield_sdk import MotionFailed

log = logging.getLogger(__name__)

#: Training (s) on a fresh scan when weights come from a checkpoint or a re-scan.
REFIT_S = 5.0


class SceneUpdate:
    """Keeps the views, labels and query masks true to the scene as it now is."""

    def __init__(self, config: RunConfig, robot: PlannedRobot, trainer: FieldTrainer,
                 world: CollisionWorld, modes: Sequence[ActiveMode], survey: Survey,
                 disturbance: DisturbanceDetector, on_phase: Callable[[str], None]) -> None:
        self.config, self.robot, self.trainer, self.world = config, robot, trainer, world
        self.modes, self.survey, self.disturbance = list(modes), survey, disturbance
        self.on_phase = on_phase

    def return_to_view(self, state: RunState, changed: bool = False) -> None:
        """Back to the view the arm waits at (`RunState.waiting_view`: the overhead view
        when the scan has one), or to the interaction view after a scene-changing
        interaction (`changed`: its capture there becomes the new keyframe), by a checked
        transfer against the table and the field's mesh; from a contact the tool first
        retracts along its axis (the planner).

        When the planner finds no transfer from here, the other scan views, poses the arm
        reached clear of everything, serve as vias: a checked transfer to one, then from
        it to the view. They are tried after a `no_clear_path` refusal too: the planner
        gives that reason whenever the transfer that follows a retract fails, and the arm
        that reached a side face with its base turned far round often has a checked way to
        a scan view on that side when it has none straight to the interaction view. There
        is no unchecked fallback: when nothing is found the arm stays where it is, and the
        loop ends the run as `stuck`. A backend that stops a planned motion on an
        unexpected contact leaves the arm in that contact: one more planned try starts
        from there, retracting first.
        """
        view = state.views[0] if changed else state.waiting_view()
        goal = view.q
        try:
            self.robot.move_joints(goal)
            return
        except PlanningFailed as exc:
            refused = exc
        except MotionFailed as exc:
            log.warning("return to the view stopped (%s); planning again from here", exc)
            self.robot.move_joints(goal)
            return
        for via in (v for v in state.views if v is not view):
            try:
                self.robot.move_joints(via.q)
                self.robot.move_joints(goal)
            except PlanningFailed:
                continue
            log.info("back to the view by way of scan view %d (%s)", via.keyframe, refused)
            return
        raise refused

    def look_again(self, state: RunState, mode: ActiveMode, latest: Interaction) -> bool:
        """Capture the interaction view again: a new keyframe after a scene change, else
        the disturbance test (and a re-scan when it fires); True: disturbed. `latest`: the
        interaction just done, not yet in `state.entries`."""
        if mode.parts.manifest.changes_scene:
            with state.timed("scan"):
                self._recapture(state, mode, latest)
            state.mesh_stale = True  # rebuilt once the field has trained on the new frame
            return False
        if not self.config.disturbance.enabled:
            return False
        frame = self_filtered(self.robot, self.robot.backend.capture())
        self.survey.keep_clear_of(state, frame)  # the scene as the view sees it now
        unexplained = self.survey.disagreement(state, frame)
        if not self.disturbance.check(unexplained):
            return False
        if state.rescans >= self.config.disturbance.max_rescans:
            log.warning("disturbance after interaction %d, but the re-scan budget (%d) is spent",
                        latest.index, self.config.disturbance.max_rescans)
            # the changed scene is the one to compare with from now on: without a re-scan
            # the map stays as it was, and every later look would report this one change
            self.disturbance.calibrate(unexplained)
            return True
        state.rescans += 1
        self.on_phase(f"disturbance after interaction {latest.index}: re-scanning")
        self.rescan(state, latest)
        return True

    def _recapture(self, state: RunState, mode: ActiveMode, latest: Interaction) -> None:
        """After a scene-changing interaction: the view's new capture is the only keyframe
        (single-frame optimisation), with the earlier labels put back where they show."""
        fresh = capture_view(self.robot, state.views[0].q, self.trainer,
                             self.survey.simulator)
        self.trainer.single_frame()
        # the overhead look's depth shows the scene before the change: the arm waits
        # here from now on, where each new capture replaces the keyframe
        state.views, state.overhead = [fresh], None
        self.survey.keep_clear_of(state, fresh.frame)
        for m in self.modes:
            m.queries = {fresh.keyframe: self.replayed_query(state, fresh, state.entries)}
        self.survey.label_table(state)
        if self.config.training.keep_labels_after_change:
            replay_labels(self.trainer, state.views, self.modes, state.entries)
            if latest.labelled_keyframes and latest.label is not None:
                value = latest.label.value
                target = int(value) if mode.head.kind == "categorical" else float(value)
                anchor(self.trainer, state.views, np.asarray(latest.point), mode.head.name,
                       target, float(latest.label.confidence))

    def rescan(self, state: RunState, latest: Interaction | None = None) -> None:
        """Forget the keyframes (keep the weights), scan again, put the labels back (those
        of `state.entries` and of `latest`)."""
        with self.trainer.lock:
            self.trainer.keyframes.frames.clear()
        # the scene changed: more than a resume's refit, the weights know the old scene
        self.survey.scan_and_fit(state, max(REFIT_S, self.config.scan.geometry_s / 3))
        self.replay(state, latest)

    def replay(self, state: RunState, latest: Interaction | None = None) -> None:
        """The run's interactions (and `latest`, one not yet in `state.entries`) back on
        the current views: labels by their 3D points, the tried points masked."""
        every = [*state.entries, *([latest] if latest is not None else [])]
        replay_labels(self.trainer, state.views, self.modes, every)
        for mode in self.modes:
            mode.queries = {v.keyframe: self.replayed_query(state, v, every, mode.id)
                            for v in state.query_views()}
            if mode.strategy.observes_views:
                self._views_changed(state, mode, every)

    def _views_changed(self, state: RunState, mode: ActiveMode,
                       entries: Sequence[Interaction]) -> None:
        """Tell the mode's strategy the views are new, and which of its pixels there were
        tried already (the segment baseline then counts their segments as read)."""
        view, width = state.query_views()[0], self.config.selection.width
        pixels = [view.selection_pixel(e.reading_point(), width, visible=False)
                  for e in entries if e.mode == mode.id]
        mode.strategy.views_changed(segment_images(view, width),
                                    [p for p in pixels if p is not None])

    def replayed_query(self, state: RunState, view: ScanView, entries: Sequence[Interaction],
                       mode_id: str | None = None) -> QueryMask:
        """A fresh query mask of `view` with the points already tried masked."""
        query = self.survey.new_query(state, view)
        for entry in entries:
            if mode_id is not None and entry.mode != mode_id:
                continue
            pixel = view.selection_pixel(entry.reading_point(), self.config.selection.width)
            if pixel is not None:
                query.mark(*pixel, entry.reason or "tried", 2)
        for mode in self.modes:
            if mode_id is None or mode.id == mode_id:
                self.mask_unreadable(state, mode, view, query, entries)
        return query

    def mask_unreadable(self, state: RunState, mode: ActiveMode, view: ScanView,
                        query: QueryMask, entries: Sequence[Interaction],
                        pixels: Sequence[tuple[int, int]] = ()) -> None:
        """Mask the surfaces of `view` on which `mode` failed to read too often
        (`selection.unreadable_after`; `pixels`: failures not yet in `entries`)."""
        after = self.config.selection.unreadable_after
        if after is None:
            return
        width = self.config.selection.width
        failed = [e.reading_point() for e in entries
                  if e.mode == mode.id and e.reason in READING_FAILURES]
        table = state.table.frame_masks(view.frame, view.step(width)).table
        mask_unreadable(query, view, width, failed, after, table, pixels)
