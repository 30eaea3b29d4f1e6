"""The run record as the loop keeps it: resuming from it, the metrics after each
interaction, the checkpoint, the images and the final files.

A mixin of `Experimenter` (`experimenter.py`), which owns the state named below.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from typing import Any

import numpy as np

from probefield.camera.scan_view import ScanView
from probefield.evaluation.scoring import score_heldout, score_view
from probefield.evaluation.segment_baseline import propagated_scores
from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.label_placement import reading_point
from probefield.experiment.run_config import RunConfig
from probefield.field.trainer import FieldTrainer
from probefield.maps.table_model import TableModel
from probefield.maps.view_maps import ViewMaps
from probefield.record.run_outputs import ImageStrips, alias, run_metrics, write_meshes
from probefield.record.run_record import RunRecord
from probefield.scenes.schema import Scene
from probefield.selection.strategies import SegmentStrategy

log = logging.getLogger(__name__)


class RunBookkeeping:
    """What the loop writes, and reads back on `--resume`."""

    config: RunConfig
    record: RunRecord
    backend: Any
    scene: Scene
    trainer: FieldTrainer
    modes: list[ActiveMode]
    views: list[ScanView]
    table: TableModel
    table_classes: dict[str, int]
    strips: ImageStrips
    status: str
    entries: list[dict[str, Any]]
    curve: list[dict[str, Any]]
    failures: Counter[str]
    phase_s: Counter[str]
    rescans: int
    previous_wall_s: float
    _start: float
    heldout: dict[str, Any] | None = None
    _loaded_weights = False

    def _load_previous(self) -> list[dict[str, Any]]:
        entries = self.record.interactions(repair=True)
        checkpoint = self.record.load_checkpoint()
        self._loaded_weights = False
        if checkpoint is not None:
            self.trainer.field.load_state_dict(checkpoint["field"])
            self.trainer.optimiser.load_state_dict(checkpoint["optimiser"])
            self._loaded_weights = True
        previous = self.record.metrics() or {}
        self.previous_wall_s = float(previous.get("wall_s") or 0.0)
        # phase times add up over the sessions of a run, like wall_s
        self.phase_s.update({k: float(v) for k, v in previous.get("phase_s", {}).items()})
        # the JSONL is the truth: each line carries the metrics after its interaction
        self.curve = [p for p in previous.get("curve", []) if p["interactions"] == 0]
        self.curve += [{"interactions": e["index"], **e.get("metrics", {})} for e in entries]
        self.rescans = int(previous.get("rescans", 0))
        log.info("resuming %s after %d interaction(s)%s", self.record.root, len(entries),
                 " with the saved field" if self._loaded_weights else "")
        return entries

    def _curve_point(self, interactions: int, latest: dict[str, Any] | None = None
                     ) -> tuple[dict[str, Any], ViewMaps | None]:
        """The metrics now, and the interaction view's maps they were scored on (None
        without ground truth), which the interaction's images reuse. `latest`: the
        interaction not yet in `entries` whose reading the segment baseline counts."""
        point: dict[str, Any] = {"interactions": interactions,
                                 "wall_s": self.previous_wall_s + time.perf_counter()
                                 - self._start}
        view = self.views[0]
        if view.truth is None:
            return point, None
        maps = self._render(view)
        width = self.config.selection.width
        scores = score_view(maps, self.scene, self.trainer.heads, width)
        for mode in self.modes:  # the segment baseline also as the paper scored it
            if isinstance(mode.strategy, SegmentStrategy) and mode.head.name in scores:
                readings = [(reading_point(e), e["label"]["value"])
                            for e in [*self.entries, *([latest] if latest else [])]
                            if e["mode"] == mode.id and e["success"] and e.get("label")]
                scores[mode.head.name].update(propagated_scores(
                    mode.strategy, view, readings, mode.head, self.scene, width,
                    self.table.frame_masks(view.frame, view.step(width)),
                    self.table_classes.get(mode.head.name)))
        alias(point, scores)
        return point, maps

    def _save_checkpoint(self) -> None:
        with self.trainer.lock:
            state = {"field": self.trainer.field.state_dict(),
                     "optimiser": self.trainer.optimiser.state_dict(),
                     "iteration": self.trainer.iteration, "interactions": len(self.entries)}
        self.record.save_checkpoint(state)

    def _metrics(self) -> dict[str, Any]:
        run = {
            "status": self.status, "scene": self.scene.name, "modes": self.config.modes,
            "strategy": self.config.strategy, "preset": self.config.preset,
            "seed": self.config.seed, "interactions": len(self.entries),
            "successes": sum(1 for e in self.entries if e["success"]),
            "failures": dict(self.failures), "rescans": self.rescans,
            "wall_s": self.previous_wall_s + time.perf_counter() - self._start,
            "phase_s": dict(self.phase_s),
        }
        return run_metrics(run, self.curve, self.trainer.heads, self.heldout)

    def _write_metrics(self) -> None:
        self.record.write_metrics(self._metrics())

    def _write_images(self, index: int, mode: ActiveMode, maps: ViewMaps,
                      pixel: tuple[int, int] | None, name: str | None = None,
                      rendered: ViewMaps | None = None) -> np.ndarray:
        """The strip of `maps` (as chosen on) with the prediction after the interaction:
        `rendered`, that view rendered after training, or a render now."""
        after = rendered if rendered is not None else self._render(maps.view)
        return self.strips.write(name or f"{index:04d}",
                                 f"#{index} {mode.id}" if name is None else name,
                                 mode.head, maps, after, pixel)

    def _finish(self) -> None:
        """Held-out scores, meshes, montage and the final metrics (also after Ctrl-C)."""
        self.trainer.stop_background()
        if not self.views:
            self._write_metrics()
            return
        try:
            if self.config.heldout and hasattr(self.backend, "ground_truth"):
                with self.trainer.lock:
                    self.heldout = score_heldout(self.backend, self.trainer.field, self.scene,
                                                 self.config.selection.width,
                                                 self.table_classes, self.table,
                                                 self.config.selection.refine_iterations)
            self._save_checkpoint()
            self._write_meshes()
            if self.config.images:
                mode = self.modes[0]
                maps = self._render_query_views()[0]
                final = self._write_images(len(self.entries), mode, maps, None, name="final")
                self.strips.write_montage(final)
        except KeyboardInterrupt:
            log.warning("interrupted while writing the final files; metrics.json is kept")
        self._write_metrics()


    def _write_meshes(self) -> None:
        mesh = self._extract_mesh(above_table=False)
        if mesh is not None:
            write_meshes(self.record, mesh, self.trainer.field, self.trainer.heads)

