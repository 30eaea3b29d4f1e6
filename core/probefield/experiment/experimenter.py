"""The autonomous loop: scan, then choose, act, measure, label and keep mapping.

    scan -> field (`survey.py`)
    repeat: choose a target (`target_choice.py`: render, strategy, feasibility, IK/path)
            -> act (`acting.py`: the mode's primitive and converter, training in a thread)
            -> label (`label_placement.py`) -> scene update (`scene_changes.py`: a
            scene-changing mode's new keyframe, a disturbance's re-scan) -> record
            (`run_bookkeeping.py`)
    until N interactions, a confident map, nothing feasible left, or Ctrl-C.

A failed interaction (no IK, collision, sensor fault, no contact) is recorded with its
reason, its pixel is masked, and the loop goes on. Labels are kept as 3D points in the
record, so a re-scan (after a disturbance) and `--resume` put them back on whatever
keyframes then see them. The state the collaborators share is one `RunState`.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from probefield.camera.scan_view import measured_point
from probefield.evaluation.scoring import mean_uncertainty, truth_at
from probefield.experiment.acting import Outcome, act
from probefield.experiment.active_mode import ActiveMode, RunRefused, activate, label_name
from probefield.experiment.disturbance import DisturbanceDetector
from probefield.experiment.label_placement import place_measurement
from probefield.experiment.map_render import MapRenderer
from probefield.experiment.run_bookkeeping import RunBook
from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.experiment.run_watch import RunWatch
from probefield.experiment.scan import planning_models
from probefield.experiment.scene_changes import REFIT_S, SceneUpdate
from probefield.experiment.survey import Survey
from probefield.experiment.target_choice import TargetChooser
from probefield.experiment.training_budget import FitWhileMoving, TrainingBudget
from probefield.experiment.transfer_safety import TransferSafetyLog
from probefield.feasibility.unreadable import READING_FAILURES
from probefield.field.config import preset
from probefield.field.trainer import FieldTrainer
from probefield.maps.table_model import TableModel
from probefield.maps.view_maps import ViewMaps
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.planner import NO_CLEAR_PATH
from probefield.motion.transfer_check import TransferCheck
from probefield.record.interaction import Interaction, RecordedLabel
from probefield.record.run_observer import RunObserver
from probefield.record.run_record import RunRecord
from probefield.robot.backend import RobotBackend, contact_monitor_of, simulator_of
from probefield.scenes.schema import Scene
from probefield.selection.selection_step import Selection
from probefield_sdk import InteractionTarget, MotionFailed
from probefield_sdk.mode_parts import ModeParts

log = logging.getLogger(__name__)

__all__ = ["Experimenter", "InteractionEvent", "RunRefused"]

#: Disc (selection px) masked around a failed interaction's pixel.
FAILED_RADIUS_PX = 4
#: Consecutive failed interactions after which the run stops (something is wrong).
MAX_CONSECUTIVE_FAILURES = 8


@dataclass
class InteractionEvent:
    """What the loop reports after each interaction (the CLI's progress line)."""

    index: int
    total: int
    mode: str
    success: bool
    reason: str | None
    label: str | None
    confidence: float | None
    metrics: dict[str, float]
    uncertainty: float
    timings: dict[str, float]
    #: What the converter measured on the way (`Label.detail`), worth showing a person.
    detail: dict[str, Any] = field(default_factory=dict)


class Experimenter:
    """One run of the loop over a robot backend, writing to a `RunRecord`."""

    def __init__(self, config: RunConfig, record: RunRecord, backend: RobotBackend,
                 scene: Scene, *, registry: Any,
                 on_event: Callable[[InteractionEvent], None] | None = None,
                 on_phase: Callable[[str], None] | None = None,
                 observer: RunObserver | None = None,
                 parts: Mapping[str, ModeParts] | None = None) -> None:
        """`parts`: the modes' parts already built (the session builds them to check the
        run before it records anything), by mode id; the rest are built here."""
        _check_base_frame(scene)
        self.config, self.record, self.backend, self.scene = config, record, backend, scene
        self.on_event = on_event or (lambda event: None)
        self.observer = observer or RunObserver()
        print_phase = on_phase or (lambda text: None)

        def phase(text: str) -> None:
            print_phase(text)
            self.observer.phase(text, len(self.state.entries) + 1)
        built = parts or {}
        self.modes = [activate(mode_id, config, registry, backend, scene, built.get(mode_id))
                      for mode_id in config.modes]
        self.state = RunState(
            table=TableModel(scene.table.height),  # its colour is learned from the scan
            first_view_only=config.selection.views == "first"
            or any(m.strategy.single_view for m in self.modes))
        simulator = simulator_of(backend)  # what only a simulator gives, checked once
        self.state.motion_clock = simulator.sim_time if simulator is not None else None
        kinematics, world = planning_models(backend, scene)
        self.robot = PlannedRobot(backend, kinematics, world,
                                  workspace=(scene.robot.workspace_low,
                                             scene.robot.workspace_high))
        field_config = preset(config.preset, device=config.device, threads=config.threads)
        self.trainer = FieldTrainer(field_config, [m.head for m in self.modes],
                                    seed=config.seed)
        table_classes = {m.head.name: int(m.background) for m in self.modes
                         if m.head.kind == "categorical" and m.background is not None}
        disturbance = DisturbanceDetector(config.disturbance.surge)
        self.budget = TrainingBudget(self.trainer, config.training,
                                     simulator.sim_time if simulator is not None else None,
                                     self.state.phase_s, self.state.waited_s)
        renderer = MapRenderer(config, scene, self.trainer, table_classes)
        self.survey = Survey(config, scene, self.robot, self.trainer, self.budget, world,
                             self.modes, disturbance, phase, simulator)
        self.chooser = TargetChooser(config, renderer, self.robot, kinematics,
                                     TransferCheck(kinematics, world),
                                     np.random.default_rng(config.seed))
        self.scene_update = SceneUpdate(config, self.robot, self.trainer, world, self.modes,
                                        self.survey, disturbance, phase)
        self.watch = RunWatch(config, scene, record, self.trainer, self.robot, self.observer)
        self.book = RunBook(config, record, scene, self.trainer, self.modes, renderer,
                            simulator, TransferSafetyLog(contact_monitor_of(backend),
                                                         self.robot))

    # -- the run --------------------------------------------------------------------------

    def run(self, *, resume: bool = False) -> dict[str, Any]:
        state = self.state
        state.start_clocks()
        loaded_weights = False
        if resume:
            state.entries, loaded_weights = self.book.load_previous(state)
            state.failures = Counter(e.reason for e in state.entries if not e.success)
        try:
            self.survey.scan_and_fit(state, REFIT_S if resume and loaded_weights else None)
            if state.entries:
                self.scene_update.replay(state)
            self.watch.scanned(state, len(state.entries))
            if not state.curve:
                state.curve.append(self.book.curve_point(state, 0)[0])
            self.book.write_metrics(state)
            self._loop()
            if state.status == "running":
                state.status = "finished"
        except KeyboardInterrupt:
            state.status = "interrupted"
            log.warning("interrupted: the record holds every finished interaction; continue "
                        "with --resume %s", self.record.root)
        except Exception:
            # a bug or a backend failure: close the record as it stands, then let it surface
            state.status = "error"
            log.exception("the run failed; the record holds every finished interaction")
            self.trainer.stop_background()
            try:
                self.book.write_metrics(state)
            except OSError as exc:  # a full disk: the error that stopped the run comes first
                log.error("metrics.json not updated: %s", exc)
            raise
        finally:
            self.trainer.stop_background()
            self.observer.phase(state.status, len(state.entries))
        self.book.finish(state, self.chooser.query_maps,
                         lambda s: self.survey.extract_mesh(s, above_table=False))
        return self.book.metrics(state)

    def _loop(self) -> None:
        c, state = self.config, self.state
        consecutive = 0
        raising: dict[str, int] = {}  # per mode, interactions in a row whose part raised
        for index in itertools.count(len(state.entries)):
            if state.done(c.count_failed) >= c.interactions:
                return
            mode = self.modes[index % len(self.modes)]
            _step(index + 1, "selecting")
            selecting = time.perf_counter()
            self.observer.phase("select", index + 1)
            with state.timed("select"):
                maps = self.chooser.query_maps(state)
                if c.selection.confident_below is not None:
                    doubt = self.chooser.actionable_doubt(mode, maps)
                    if doubt < c.selection.confident_below:
                        log.info("map confident wherever %s can act (max uncertainty %.3f): "
                                 "stopping", mode.id, doubt)
                        state.status = "confident"
                        return
                selection = self.chooser.select(mode, maps, state)
            if selection is None:
                _, reasons = mode.feasibility.evaluate(maps[0].surface)
                log.warning("no feasible target left for mode %s: stopping (pixels: %s; "
                            "refused: %s)", mode.id, mode.feasibility.summary(reasons),
                            mode.queries[maps[0].view.keyframe].summary())
                state.status = "no_target"
                return
            self.watch.selected(mode, selection, maps[selection.view], index + 1)
            entry = self._interact(index, mode, selection, maps,
                                   time.perf_counter() - selecting)
            if state.status != "running":
                return
            consecutive = 0 if entry.success else consecutive + 1
            raising[mode.id] = raising.get(mode.id, 0) + 1 if entry.traceback else 0
            if raising[mode.id] >= c.max_mode_errors:
                log.error("mode %r: its parts raised in %d interactions in a row: stopping "
                          "(fix the mode, then --resume %s)", mode.id, raising[mode.id],
                          self.record.root)
                state.status = "mode_failing"
                state.failing_mode = mode.id
                return
            if consecutive >= MAX_CONSECUTIVE_FAILURES:
                log.error("%d interactions failed in a row: stopping", consecutive)
                state.status = "aborted"
                return

    def _interact(self, index: int, mode: ActiveMode, selection: Selection,
                  maps: list[ViewMaps], select_s: float) -> Interaction:
        """One interaction: act, label, get back (training on the label), look again, record."""
        state, train_s = self.state, self.config.training.per_interaction_s
        view_maps = maps[selection.view]
        view = view_maps.view
        target = InteractionTarget(selection.point, selection.normal, selection.pixel,
                                   view.keyframe)
        _step(index + 1, "acting")
        self.observer.phase("act", index + 1)
        outcome = act(mode, self.robot, target, self.budget)
        _step(index + 1, "returning")
        timings = {"select_s": select_s, "act_s": outcome.act_s}
        # the label goes in first, so that the field trains on it while the arm goes back
        # to the view (the scan's `FitWhileMoving`): the arm does not stand still for it
        # after; a scene-changing mode spends half of it there, before the old keyframe goes
        labelled = self._label(index + 1, mode, view_maps, selection, outcome)
        changes = mode.parts.manifest.changes_scene
        fit = FitWhileMoving(self.budget, train_s / 2 if changes else train_s)
        t0 = time.perf_counter()
        with fit.moving():
            self._return_to_view(changes)
        timings["return_s"] = time.perf_counter() - t0
        timings["train_s"] = self.budget.train(fit.remaining_s())
        t0 = time.perf_counter()
        entry = self._entry(index, mode, selection, view_maps, outcome, labelled)
        entry.views_ranked = len(maps)
        if state.status == "running":  # the entry first: a re-scan replays it
            entry.disturbance = self.scene_update.look_again(state, mode, entry)
        timings["return_s"] += time.perf_counter() - t0
        _step(index + 1, "training")
        self.observer.phase("train", index + 1)
        timings["train_s"] += self.budget.train(train_s / 2 if changes else 0.0)
        if state.mesh_stale:
            with state.timed("mesh"):
                self.survey.update_mesh(state)
            state.mesh_stale = False
        _step(index + 1, "recording")
        t0 = time.perf_counter()
        point = self._record(entry, outcome, timings, mode, view_maps, selection)
        timings["record_s"] = time.perf_counter() - t0
        state.phase_s["record"] += timings["record_s"]
        self.observer.interaction(entry, view_maps, mode.head.name, self.record.root)
        self.watch.mapped(self.state, entry.index)
        self._report(entry, outcome, point, view_maps, mode, timings)
        return entry

    # -- the steps of an interaction --------------------------------------------------------

    def _return_to_view(self, changed: bool) -> None:
        try:
            self.scene_update.return_to_view(self.state, changed)
        except MotionFailed as exc:
            log.error("no checked path back to the view (%s): the arm stays where it is and "
                      "the run stops as stuck; free the arm, then --resume %s", exc,
                      self.record.root)
            self.state.status = "stuck"
            self.state.stuck = str(exc)

    def _label(self, number: int, mode: ActiveMode, view_maps: ViewMaps,
               selection: Selection, outcome: Outcome) -> list[int]:
        """The label into the field, or the failed pixel masked; the keyframes labelled."""
        if outcome.failure is None and outcome.label is not None:
            return place_measurement(self.trainer, self.state.views, mode, view_maps.view,
                                     selection, float(outcome.label.value),
                                     float(outcome.label.confidence),
                                     self.config.selection.width,
                                     self.config.training.label_all_views)
        reason, message = outcome.failure or ("no_label", "the converter gave no label")
        self.state.failures[reason] += 1
        log.info("interaction %d failed (%s): %s", number, reason, message)
        r, col = selection.pixel
        query = mode.queries[view_maps.view.keyframe]
        query.mark(r, col, reason, FAILED_RADIUS_PX)
        if reason in READING_FAILURES:
            self.scene_update.mask_unreadable(self.state, mode, view_maps.view, query,
                                              self.state.entries, pixels=[(r, col)])
        return []

    def _entry(self, index: int, mode: ActiveMode, selection: Selection,
               view_maps: ViewMaps, outcome: Outcome, labelled: list[int]) -> Interaction:
        """The interaction as the record keeps it (its metrics come after the look again)."""
        view = view_maps.view
        native = view.native_pixel(*selection.pixel, self.config.selection.width)
        surface = measured_point(view.frame, *native)
        label = outcome.label
        failure = outcome.failure
        reason = None if failure is None else failure[0]
        message = None if failure is None else failure[1]
        if self.state.status == "stuck":
            # the reading is kept (a label stays a label, `success` as it was); the reason
            # says why the run could not go on after it
            reason = NO_CLEAR_PATH
            message = (f"{message}; then " if message else "") + (
                f"no checked path back to the view: {self.state.stuck}")
        truth, interior = truth_at(self.scene, mode.head.name, view.truth, *native)
        return Interaction(
            truth=truth, truth_interior=interior,
            index=index + 1, mode=mode.id, property=mode.head.name, view=selection.view,
            keyframe=view.keyframe, pixel=selection.pixel, pixel_native=native,
            point=selection.point, normal=selection.normal, surface_point=surface,
            joints=selection.q, score=selection.score, candidates=selection.candidates,
            rejected=selection.rejected, success=failure is None,
            reason=reason, message=message, traceback=outcome.traceback,
            label=None if label is None or failure is not None else RecordedLabel(
                value=label.value, name=label_name(mode.parts, label.value),
                confidence=label.confidence, detail=label.detail),
            labelled_keyframes=labelled,
            reading=outcome.trace.summary() if outcome.trace is not None else None)

    def _record(self, entry: Interaction, outcome: Outcome, timings: dict[str, float],
                mode: ActiveMode, view_maps: ViewMaps, selection: Selection) -> dict[str, Any]:
        """Trace, metrics, the JSONL line, images, checkpoint: the interaction is done; the
        metrics after it."""
        state = self.state
        if outcome.trace is not None:
            entry.trace_file = self.record.write_trace(entry.index, outcome.trace.channels)
        point, rendered = self.book.curve_point(state, entry.index, latest=entry)
        entry.metrics = {k: v for k, v in point.items() if k != "interactions"}
        state.curve.append(point)
        state.entries.append(entry)
        entry.timings = timings
        # the line is the commit: what it refers to (trace, images) is on disk before it, so
        # a kill leaves no recorded interaction without its files (a resume redoes one whose
        # files are there but whose line is not, and overwrites them)
        if self.config.images:
            self.book.write_images(state, entry.index, mode, view_maps, selection.pixel,
                                   rendered=rendered if rendered is not None
                                   and rendered.view is view_maps.view else None)
        self.record.append_interaction(entry)
        self.book.save_checkpoint(state)
        self.book.write_metrics(state)
        return point

    def _report(self, entry: Interaction, outcome: Outcome, point: dict[str, Any],
                view_maps: ViewMaps, mode: ActiveMode, timings: dict[str, float]) -> None:
        self.on_event(InteractionEvent(
            entry.index, self.config.interactions, mode.id, entry.success, entry.reason,
            entry.label.name if entry.label else None,
            entry.label.confidence if entry.label else None,
            {k: v for k, v in point.items() if k != "interactions"},
            mean_uncertainty(view_maps, mode.head.name), timings,
            entry.label.detail if entry.label else {}))


def _step(number: int, what: str) -> None:
    """A `-v` line as each step of an interaction starts: where a run stopped or hung can be
    read from its log (benchmarks/chaos.py aims its kills by these lines)."""
    log.debug("interaction %d: %s", number, what)


def _check_base_frame(scene: Scene) -> None:
    robot = scene.robot
    if any(abs(v) > 1e-9 for v in robot.position) or abs(robot.yaw_deg) > 1e-9:
        raise RunRefused(f"scene {scene.name!r}: the experiment loop plans in the robot "
                         "base frame and needs robot.position [0, 0, 0] and yaw_deg 0")


def default_out_dir(config: RunConfig) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    scene = Path(config.scene).stem
    return Path("runs") / f"{stamp}-{scene}-{'+'.join(config.modes)}-{config.strategy}"


def torch_threads(config: RunConfig) -> None:
    if config.threads is not None:
        torch.set_num_threads(config.threads)
