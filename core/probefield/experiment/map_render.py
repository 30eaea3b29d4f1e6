"""The field rendered as the run's maps of a view: selection, scoring and images share it."""

from __future__ import annotations

import numpy as np

from probefield.camera.scan_view import ScanView
from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.field.trainer import FieldTrainer
from probefield.maps.view_maps import ViewMaps, render_view_maps, scheduled_weight
from probefield.scenes.schema import Scene


class MapRenderer:
    """Renders a view's maps with the run's table model and selection settings."""

    def __init__(self, config: RunConfig, scene: Scene, trainer: FieldTrainer,
                 table_classes: dict[str, int]) -> None:
        self.config, self.scene, self.trainer = config, scene, trainer
        self.table_classes = table_classes

    def render(self, state: RunState, view: ScanView,
               measured: dict[str, np.ndarray] | None = None,
               measured_normals: dict[str, np.ndarray] | None = None) -> ViewMaps:
        """`view`'s maps now (and, given `measured` and their normals, the selection's
        coverage terms)."""
        s = self.config.selection
        with self.trainer.lock:
            return render_view_maps(self.trainer.field, view, s.width, self.scene.table.height,
                                    self.table_classes, measured, s.coverage_m,
                                    self.categorical_coverage(state), table=state.table,
                                    refine_iterations=s.refine_iterations,
                                    coverage_surfaces=s.coverage_surfaces,
                                    measured_normals=measured_normals,
                                    coverage_normal_deg=s.coverage_normal_deg)

    def categorical_coverage(self, state: RunState) -> float:
        """The coverage weight for the next interaction (`categorical_coverage_end`)."""
        s = self.config.selection
        return scheduled_weight(s.categorical_coverage, s.categorical_coverage_end,
                                len(state.entries), self.config.interactions)
