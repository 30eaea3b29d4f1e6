"""The autonomous loop: scan, then choose, act, measure, label and keep mapping.

    scan (views -> keyframes -> geometry -> collision mesh)
    repeat: render the query view(s) -> strategy + feasibility + IK/path check -> the
            mode's primitive (training continues in a thread) -> label converter -> labels
            on the keyframes that see the point -> look again (scene change, disturbance)
            -> train -> score (simulation) -> write the record
    until N interactions, a confident map, nothing feasible left, or Ctrl-C.

A failed interaction (no IK, collision, sensor fault, no contact) is recorded with its
reason, its pixel is masked, and the loop goes on. Labels are kept as 3D points in the
record, so a re-scan (after a disturbance) and `--resume` put them back on whatever
keyframes then see them.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from probefield.camera.scan_view import ScanView, measured_point
from probefield.evaluation.scoring import mean_uncertainty
from probefield.experiment.active_mode import (
    ActiveMode,
    RunRefused,
    activate,
    label_name,
)
from probefield.experiment.disturbance import DisturbanceDetector
from probefield.experiment.label_placement import (
    label_table,
    place_measurement,
)
from probefield.experiment.run_bookkeeping import RunBookkeeping
from probefield.experiment.run_config import RunConfig
from probefield.experiment.scan import planning_models, scan
from probefield.experiment.scene_changes import REFIT_S, SceneChanges
from probefield.experiment.target_choice import TargetChoice
from probefield.feasibility.mask import QueryMask
from probefield.field.config import preset
from probefield.field.geometry import extract_mesh
from probefield.field.trainer import FieldTrainer
from probefield.maps.mesh_box import mesh_box
from probefield.maps.table_model import TableModel
from probefield.maps.view_maps import ViewMaps
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.planner import TransferCheck
from probefield.record.run_outputs import ImageStrips
from probefield.record.run_record import RunRecord
from probefield.scenes.schema import Scene
from probefield.selection.selection_step import Selection
from probefield.selection.strategies import SegmentStrategy
from probefield_sdk import (
    InteractionFailed,
    InteractionTarget,
    MotionFailed,
    check_label,
)

log = logging.getLogger(__name__)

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


class Experimenter(TargetChoice, SceneChanges, RunBookkeeping):
    """One run of the loop over a robot backend, writing to a `RunRecord`.

    Choosing targets (`target_choice.py`), keeping up with a changed scene
    (`scene_changes.py`) and keeping the record (`run_bookkeeping.py`) are its mixins;
    the state they share is set up here.
    """

    def __init__(self, config: RunConfig, record: RunRecord, backend: Any, scene: Scene, *,
                 registry: Any, on_event: Callable[[InteractionEvent], None] | None = None,
                 on_phase: Callable[[str], None] | None = None, sink: Any = None) -> None:
        self.config = config
        self.record = record
        self.backend = backend
        self.scene = scene
        self.registry = registry
        self.on_event = on_event or (lambda event: None)
        self.on_phase = on_phase or (lambda text: None)
        self.sink = sink
        self.rng = np.random.default_rng(config.seed)
        self.phase_s: Counter[str] = Counter()
        self.failures: Counter[str] = Counter()
        self.rescans = 0
        self.curve: list[dict[str, Any]] = []
        self.entries: list[dict[str, Any]] = []
        self.strips = ImageStrips(record, scene, config.selection.width)
        self.previous_wall_s = 0.0
        self.status = "running"
        self._check_setup()
        self.modes = [activate(mode_id, config, registry, backend, scene)
                      for mode_id in config.modes]
        self.kinematics, self.world = planning_models(backend, scene)
        robot = scene.robot
        self.robot = PlannedRobot(backend, self.kinematics, self.world,
                                  workspace=(robot.workspace_low, robot.workspace_high))
        self.transfer_check = TransferCheck(self.kinematics, self.world)
        heads = [m.head for m in self.modes]
        field_config = preset(config.preset, device=config.device, threads=config.threads)
        self.trainer = FieldTrainer(field_config, heads, seed=config.seed)
        self.disturbance = DisturbanceDetector(config.disturbance.surge)
        self.views: list[ScanView] = []
        self.table = TableModel(scene.table.height)  # its colour is learned from the scan
        self.mesh: Any = None
        self._mesh_stale = False
        self.table_classes = {m.head.name: int(m.background) for m in self.modes
                              if m.head.kind == "categorical" and m.background is not None}

    # -- set-up ---------------------------------------------------------------------------

    def _check_setup(self) -> None:
        robot = self.scene.robot
        if any(abs(v) > 1e-9 for v in robot.position) or abs(robot.yaw_deg) > 1e-9:
            raise RunRefused(f"scene {self.scene.name!r}: the experiment loop plans in the robot "
                             "base frame and needs robot.position [0, 0, 0] and yaw_deg 0")

    # -- the run --------------------------------------------------------------------------

    def run(self, *, resume: bool = False) -> dict[str, Any]:
        start = time.perf_counter()
        self._start = start
        done_before: list[dict[str, Any]] = []
        if resume:
            done_before = self._load_previous()
        try:
            self._scan_and_fit(REFIT_S if resume and self._loaded_weights else None)
            if done_before:
                self._replay(done_before)
            if not self.curve:
                self.curve.append(self._curve_point(0)[0])
            self._write_metrics()
            self._loop(len(self.entries))
            if self.status == "running":
                self.status = "finished"
        except KeyboardInterrupt:
            self.status = "interrupted"
            log.warning("interrupted: the record holds every finished interaction; continue "
                        "with --resume %s", self.record.root)
        except Exception:
            # a bug or a backend failure: close the record as it stands, then let it surface
            self.status = "error"
            log.exception("the run failed; the record holds every finished interaction")
            self.trainer.stop_background()
            self._write_metrics()
            raise
        finally:
            self.trainer.stop_background()
        self._finish()
        return self._metrics()

    def _timed(self, phase: str) -> _PhaseTimer:
        return _PhaseTimer(self.phase_s, phase)

    def _scan_and_fit(self, refit_s: float | None = None) -> None:
        """Scan, label the table, train (`refit_s` when the weights are already trained)."""
        c = self.config
        self.on_phase("scanning")
        with self._timed("scan"):
            self.views = scan(self.robot, self.trainer, self.scene, c.scan.views,
                              c.scan.radius_m, c.scan.height_m, c.seed)
            self.table = TableModel.fit([v.frame for v in self.views], self.scene.table.height)
            for mode in self.modes:
                mode.queries = {v.keyframe: self._new_query(v) for v in self._query_views()}
            self._label_table()
        seconds = min(refit_s, c.scan.geometry_s) if refit_s is not None else c.scan.geometry_s
        rate = c.training.steps_per_second
        self.on_phase(f"fitting geometry ({seconds:.0f} s)" if rate is None
                      else f"fitting geometry ({round(seconds * rate)} steps)")
        self._train(seconds)
        with self._timed("mesh"):
            self._update_mesh()
        self.disturbance.calibrate(self._disagreement(self.views[0].frame))

    def _query_views(self) -> list[ScanView]:
        """The views targets are chosen in; the segment baseline segments the first only."""
        segment = any(isinstance(m.strategy, SegmentStrategy) for m in self.modes)
        if self.config.selection.views == "first" or segment:
            return self.views[:1]
        return list(self.views)

    def _new_query(self, view: ScanView) -> QueryMask:
        """A query mask of `view` with the table (and what is too low to tell from it) out."""
        width = self.config.selection.width
        query = QueryMask(view.small_shape(width))
        query.mark_mask(self.table.frame_masks(view.frame, view.step(width)).not_actionable,
                        "table")
        return query

    def _label_table(self) -> None:
        label_table(self.trainer, self.views, self.table, self.modes,
                    self.config.training.table_confidence)

    def _update_mesh(self) -> None:
        """The field's surface above the table, as the planner's obstacle."""
        mesh = self._extract_mesh(above_table=True)
        if mesh is None:  # nothing above the table: only the table box remains
            return
        self.mesh = mesh
        self.world.add_mesh("scene", mesh)
        log.info("collision mesh: %d faces", len(mesh.faces))

    def _extract_mesh(self, above_table: bool) -> Any:
        """The field's surface in the box `mesh_box` gives, or None (logged) if it is empty."""
        low, high = mesh_box(self.scene, self.views, self.trainer.config.sampling.near,
                             above_table)
        try:
            return extract_mesh(self.trainer.field, low, high, self.config.scan.mesh_resolution)
        except ValueError as exc:
            log.warning("no %s mesh: %s", "collision" if above_table else "record", exc)
            return None

    # -- one interaction ------------------------------------------------------------------

    def _loop(self, start_index: int) -> None:
        c = self.config
        consecutive = 0
        for index in itertools.count(start_index):
            done = len(self.entries) if c.count_failed else sum(
                1 for e in self.entries if e["success"])
            if done >= c.interactions:
                return
            mode = self.modes[index % len(self.modes)]
            selecting = time.perf_counter()
            with self._timed("select"):
                maps = self._render_query_views()
                if c.selection.confident_below is not None:
                    doubt = self._actionable_doubt(mode, maps)
                    if doubt < c.selection.confident_below:
                        log.info("map confident wherever %s can act (max uncertainty %.3f): "
                                 "stopping", mode.id, doubt)
                        self.status = "confident"
                        return
                selection = self._select(mode, maps)
            if selection is None:
                _, reasons = mode.feasibility.evaluate(maps[0].surface)
                log.warning("no feasible target left for mode %s: stopping (pixels: %s; "
                            "refused: %s)", mode.id, mode.feasibility.summary(reasons),
                            mode.queries[maps[0].view.keyframe].summary())
                self.status = "no_target"
                return
            entry = self._interact(index, mode, selection, maps,
                                   time.perf_counter() - selecting)
            if self.status != "running":
                return
            consecutive = 0 if entry["success"] else consecutive + 1
            if consecutive >= MAX_CONSECUTIVE_FAILURES:
                log.error("%d interactions failed in a row: stopping", consecutive)
                self.status = "aborted"
                return

    def _interact(self, index: int, mode: ActiveMode, selection: Selection,
                  maps: list[ViewMaps], select_s: float) -> dict[str, Any]:
        c = self.config
        view_maps = maps[selection.view]
        view = view_maps.view
        target = InteractionTarget(selection.point, selection.normal, selection.pixel,
                                   view.keyframe)
        timings: dict[str, float] = {"select_s": select_s}
        trace, label, failure = None, None, None
        started = time.perf_counter()
        budget = self._motion_budget()
        if c.training.background:
            self.trainer.start_background(budget)
        try:
            trace = mode.parts.primitive.execute(self.robot, target, mode.parts.sensor)
            label = mode.parts.converter.convert(trace)
            check_label(mode.parts.manifest.label_space, label)
        except InteractionFailed as exc:
            failure = (exc.reason, str(exc))
        except ValueError as exc:
            failure = ("invalid_label", str(exc))
        finally:
            done = self.trainer.stop_background()
        timings["act_s"] = time.perf_counter() - started
        self.phase_s["act"] += timings["act_s"]
        if c.training.background and budget is not None:
            owed = budget()
            log.debug("training while the arm moved: %d of %d steps", done, owed)
            if owed > done:
                with self._timed("train"):
                    self.trainer.train(iterations=owed - done)

        t0 = time.perf_counter()
        try:
            self._return_to_view()
        except MotionFailed as exc:
            log.error("the robot cannot get back to its view (%s): stopping; the record is "
                      "complete up to here", exc)
            self.status = "aborted"
        labelled: list[int] = []
        if failure is None and label is not None:
            labelled = self._add_labels(mode, view, selection, float(label.value),
                                        float(label.confidence))
        else:
            self.failures[failure[0]] += 1
            log.info("interaction %d failed (%s): %s", index + 1, *failure)
            r, col = selection.pixel
            mode.queries[view.keyframe].mark(r, col, failure[0], FAILED_RADIUS_PX)
        timings["return_s"] = time.perf_counter() - t0
        changes = mode.parts.manifest.changes_scene
        train_s = c.training.per_interaction_s
        # a scene-changing mode trains on its label before the old keyframe goes
        timings["train_s"] = self._train(train_s / 2 if changes else 0.0)
        t0 = time.perf_counter()
        native = view.native_pixel(*selection.pixel, c.selection.width)
        surface = measured_point(view.frame, *native)
        # the entry before the look again, which replays it after a re-scan; the trace,
        # the disturbance and the metrics are filled in as they come
        entry = {
            "index": index + 1, "mode": mode.id, "property": mode.head.name,
            "view": selection.view, "keyframe": view.keyframe,
            "pixel": list(selection.pixel),
            "pixel_native": list(native),
            "point": selection.point.tolist(), "normal": selection.normal.tolist(),
            "surface_point": None if surface is None else surface.tolist(),
            "score": selection.score, "candidates": selection.candidates,
            "rejected": selection.rejected, "success": failure is None,
            "reason": None if failure is None else failure[0],
            "message": None if failure is None else failure[1],
            "label": None if label is None or failure is not None else {
                "value": label.value, "name": label_name(mode.parts, label.value),
                "confidence": label.confidence, "detail": label.detail},
            "labelled_keyframes": labelled, "disturbance": False,
            "reading": trace.summary() if trace is not None else None, "trace_file": None,
        }
        if self.status == "running":
            entry["disturbance"] = self._look_again(mode, index, entry)
        timings["return_s"] += time.perf_counter() - t0
        timings["train_s"] += self._train(train_s / 2 if changes else train_s)
        if self._mesh_stale:
            with self._timed("mesh"):
                self._update_mesh()
            self._mesh_stale = False

        t0 = time.perf_counter()
        if trace is not None:
            entry["trace_file"] = self.record.write_trace(index + 1, trace.channels)
        point, rendered = self._curve_point(index + 1, latest=entry)
        entry["metrics"] = {k: v for k, v in point.items() if k not in ("interactions",)}
        self.curve.append(point)
        self.entries.append(entry)
        self.record.append_interaction({**entry, "timings": timings})
        if c.images:
            self._write_images(index + 1, mode, view_maps, selection.pixel,
                               rendered=rendered if rendered is not None
                               and rendered.view is view_maps.view else None)
        self._save_checkpoint()
        self._write_metrics()
        timings["record_s"] = time.perf_counter() - t0
        self.phase_s["record"] += timings["record_s"]
        if self.sink is not None:
            self.sink.log_interaction(entry, view_maps, mode.head.name)
        uncertainty = mean_uncertainty(view_maps, mode.head.name)
        self.on_event(InteractionEvent(
            index + 1, c.interactions, mode.id, failure is None,
            None if failure is None else failure[0],
            entry["label"]["name"] if entry["label"] else None,
            label.confidence if label is not None and failure is None else None,
            {k: v for k, v in point.items() if k != "interactions"}, uncertainty, timings))
        return entry

    def _motion_budget(self) -> Callable[[], int] | None:
        """With `training.steps_per_second` on a simulator, the steps the training while
        the arm moves is worth so far: `motion_steps_per_second` per simulated second since
        now. Counted by the simulator's clock, not the wall's, it comes out the same on a
        loaded machine (`probefield bench --workers 2`); None: time-bound, as on a real
        arm."""
        t = self.config.training
        clock = getattr(self.backend, "sim_time", None)
        if t.steps_per_second is None or clock is None:
            return None
        rate, start = t.motion_steps_per_second, clock()
        return lambda: round(rate * (clock() - start))

    def _train(self, seconds: float) -> float:
        """Train for a budget given in seconds: wall time, or with
        `training.steps_per_second` that many steps per second (load-independent)."""
        start = time.perf_counter()
        rate = self.config.training.steps_per_second
        if seconds > 0 and rate is None:
            self.trainer.train(seconds=seconds)
        elif seconds > 0 and round(seconds * rate) > 0:
            self.trainer.train(iterations=round(seconds * rate))
        elapsed = time.perf_counter() - start
        self.phase_s["train"] += elapsed
        return elapsed

    def _add_labels(self, mode: ActiveMode, view: ScanView, selection: Selection,
                    value: float, confidence: float) -> list[int]:
        return place_measurement(self.trainer, self.views, mode, view, selection, value,
                                 confidence, self.config.selection.width,
                                 self.config.training.label_all_views)


class _PhaseTimer:
    def __init__(self, totals: Counter[str], phase: str) -> None:
        self.totals, self.phase = totals, phase

    def __enter__(self) -> None:
        self.start = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        self.totals[self.phase] += time.perf_counter() - self.start


def default_out_dir(config: RunConfig) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    scene = Path(config.scene).stem
    return Path("runs") / f"{stamp}-{scene}-{'+'.join(config.modes)}-{config.strategy}"


def torch_threads(config: RunConfig) -> None:
    if config.threads is not None:
        torch.set_num_threads(config.threads)
