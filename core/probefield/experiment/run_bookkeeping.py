"""The run record as the loop keeps it: resuming from it, the metrics after each
interaction, the checkpoint, the images and the final files."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from probefield.evaluation.first_label import first_labels, object_iou
from probefield.evaluation.scoring import score_heldout, score_view
from probefield.evaluation.segment_baseline import propagated_scores
from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.map_render import MapRenderer
from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.experiment.transfer_safety import TransferSafetyLog
from probefield.field.trainer import FieldTrainer
from probefield.maps.view_maps import ViewMaps
from probefield.record.interaction import Interaction, readings
from probefield.record.run_outputs import ImageStrips, alias, run_metrics, write_meshes
from probefield.record.run_record import RunRecord
from probefield.robot.backend import SimulatorFacilities
from probefield.scenes.schema import Scene

log = logging.getLogger(__name__)


def reading_scores(entries: Sequence[Interaction]) -> dict[str, dict[str, Any]]:
    """Per property, how the labels compare with the truth at the read spot: for classes
    the share right, over all readings and over those away from any boundary (where one
    spot can cover two surfaces); for values the median relative error. Empty without
    ground truth."""
    out: dict[str, dict[str, Any]] = {}
    for head in sorted({e.property for e in entries}):
        scored = [e for e in entries if e.property == head and e.success
                  and e.label is not None and e.truth is not None]
        if not scored:
            continue
        if isinstance(scored[0].truth, str):
            right = [e.label.name == e.truth for e in scored]
            inner = [e.label.name == e.truth for e in scored if e.truth_interior]
            out[head] = {"n": len(right), "accuracy": sum(right) / len(right),
                         "interior_n": len(inner),
                         "interior_accuracy": sum(inner) / len(inner) if inner else None}
        else:
            errors = [abs(float(e.label.value) - float(e.truth)) / max(abs(float(e.truth)),
                                                                       1e-9) for e in scored]
            out[head] = {"n": len(errors), "median_relative_error": float(np.median(errors))}
    return out


class RunBook:
    """What the loop writes, and reads back on `--resume`."""

    def __init__(self, config: RunConfig, record: RunRecord, scene: Scene,
                 trainer: FieldTrainer, modes: Sequence[ActiveMode], renderer: MapRenderer,
                 simulator: SimulatorFacilities | None, safety: TransferSafetyLog) -> None:
        self.config, self.record, self.scene, self.trainer = config, record, scene, trainer
        self.modes, self.renderer, self.simulator = list(modes), renderer, simulator
        self.safety = safety
        self.strips = ImageStrips(record, scene, config.selection.width)

    def load_previous(self, state: RunState) -> tuple[list[Interaction], bool]:
        """The record's interactions and whether saved weights were loaded; the state's
        curve, times and re-scans continue from the record."""
        entries = self.record.interactions(repair=True)
        self.record.remove_temporaries()
        if self.config.images:  # the montage at the end shows the earlier sessions' too
            self.strips.reload(len(entries))
        checkpoint = self.record.load_checkpoint()
        loaded = checkpoint is not None
        if checkpoint is not None:
            self.trainer.field.load_state_dict(checkpoint["field"])
            self.trainer.optimiser.load_state_dict(checkpoint["optimiser"])
        previous = self.record.metrics() or {}
        state.continue_clocks(previous)
        # the JSONL is the truth: each line carries the metrics after its interaction
        state.curve = [p for p in previous.get("curve", []) if p["interactions"] == 0]
        state.curve += [{"interactions": e.index, **e.metrics} for e in entries]
        state.rescans = int(previous.get("rescans", 0))
        self.safety.resume(previous)
        log.info("resuming %s after %d interaction(s)%s", self.record.root, len(entries),
                 " with the saved field" if loaded else "")
        return entries, loaded

    def curve_point(self, state: RunState, interactions: int,
                    latest: Interaction | None = None
                    ) -> tuple[dict[str, Any], ViewMaps | None]:
        """The metrics now, and the interaction view's maps they were scored on (None
        without ground truth), which the interaction's images reuse. `latest`: the
        interaction not yet in `state.entries` whose reading a propagating strategy counts."""
        point: dict[str, Any] = {"interactions": interactions, "wall_s": state.wall_s(),
                                 "robot_s": state.robot_s()}
        view = state.views[0]
        if view.truth is None:
            return point, None
        maps = self.renderer.render(state, view)
        width = self.config.selection.width
        scores = score_view(maps, self.scene, self.trainer.heads, width)
        every = [*state.entries, *([latest] if latest else [])]
        for mode in self.modes:  # a strategy's own map too (the segment baseline as the
            if mode.strategy.propagates and mode.head.name in scores:  # paper scored it)
                scores[mode.head.name].update(propagated_scores(
                    mode.strategy, view, readings(every, mode.id), mode.head, self.scene,
                    width, state.table.frame_masks(view.frame, view.step(width)),
                    self.renderer.table_classes.get(mode.head.name)))
        alias(point, scores)
        # a class first labelled by the interaction before: does the map show it there?
        for label in first_labels(state.entries, self.trainer.heads,
                                  self.renderer.table_classes):
            if label.index == interactions - 1:
                iou = object_iou(maps, self.scene, self.trainer.heads[label.head], width,
                                 label)
                if iou is not None:
                    point[f"{label.head}.first_label_iou"] = iou
        return point, maps

    def save_checkpoint(self, state: RunState) -> None:
        with self.trainer.lock:
            checkpoint = {"field": self.trainer.field.state_dict(),
                          "optimiser": self.trainer.optimiser.state_dict(),
                          "iteration": self.trainer.iteration,
                          "interactions": len(state.entries)}
        self.record.save_checkpoint(checkpoint)

    def metrics(self, state: RunState) -> dict[str, Any]:
        c = self.config
        run = {
            "status": state.status, "scene": self.scene.name, "modes": c.modes,
            "strategy": c.strategy, "preset": c.preset, "seed": c.seed,
            "interactions": len(state.entries),
            "successes": sum(1 for e in state.entries if e.success),
            "failures": dict(state.failures), "rescans": state.rescans,
            "wall_s": state.wall_s(), "phase_s": dict(state.phase_s),
            "waited_s": dict(state.waited_s),
            "robot_s": state.robot_s(),
        }
        if state.motion_s() is not None:
            run["motion_s"] = state.motion_s()
        if state.failing_mode is not None:
            run["failing_mode"] = state.failing_mode
        if state.stuck is not None:
            run["stuck"] = state.stuck
        run.update(self.safety.metrics())
        scored = reading_scores(state.entries)
        if scored:
            run["readings"] = scored
        return run_metrics(run, state.curve, self.trainer.heads, state.heldout)

    def write_metrics(self, state: RunState) -> None:
        """metrics.json now; the backend's transfer contacts since the last write belong
        to the latest interaction (or to the scan, before the first)."""
        self.safety.note(len(state.entries))
        self.record.write_metrics(self.metrics(state))

    def write_images(self, state: RunState, index: int, mode: ActiveMode, maps: ViewMaps,
                     pixel: tuple[int, int] | None, name: str | None = None,
                     rendered: ViewMaps | None = None) -> Any:
        """The strip of `maps` (as chosen on) with the prediction after the interaction:
        `rendered`, that view rendered after training, or a render now."""
        after = rendered if rendered is not None else self.renderer.render(state, maps.view)
        return self.strips.write(name or f"{index:04d}",
                                 f"#{index} {mode.id}" if name is None else name,
                                 mode.head, maps, after, pixel)

    def finish(self, state: RunState, query_maps: Callable[[RunState], list[ViewMaps]],
               record_mesh: Callable[[RunState], Any]) -> None:
        """Held-out scores, meshes, montage and the final metrics (also after Ctrl-C)."""
        self.trainer.stop_background()
        log.debug("finishing: held-out scores, meshes, final images and metrics")
        if not state.views:
            self.write_metrics(state)
            return
        try:
            if self.config.heldout and self.simulator is not None:
                s = self.config.selection
                with self.trainer.lock:
                    state.heldout = score_heldout(self.simulator, self.trainer.field,
                                                  self.scene, s.width,
                                                  self.renderer.table_classes, state.table,
                                                  s.refine_iterations)
            self.save_checkpoint(state)
            mesh = record_mesh(state)
            if mesh is not None:
                write_meshes(self.record, mesh, self.trainer.field, self.trainer.heads)
            if self.config.images:
                mode = self.modes[0]
                maps = query_maps(state)[0]
                final = self.write_images(state, len(state.entries), mode, maps, None,
                                          name="final")
                self.strips.write_montage(final)
        except KeyboardInterrupt:
            log.warning("interrupted while writing the final files; metrics.json is kept")
        self.write_metrics(state)
