"""Choosing the next target: the query views' maps, the strategy's pick among feasible
pixels, checked for IK and a collision-free path.

A mixin of `Experimenter` (`experimenter.py`), which owns the state named below.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from probefield.camera.scan_view import ScanView
from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.run_config import RunConfig
from probefield.field.trainer import FieldTrainer
from probefield.maps.table_model import TableModel
from probefield.maps.view_maps import ViewMaps, render_view_maps, scheduled_weight
from probefield.motion.planned_robot import PlannedRobot
from probefield.motion.planner import TransferCheck
from probefield.scenes.schema import Scene
from probefield.selection.selection_step import Selection, select_from_views
from probefield_sdk import InteractionFailed, Pose

#: Selection attempts per interaction: the candidates of a failed attempt are masked, so
#: the next one ranks the rest (low, pitched push poses fail IK or collide often).
SELECTION_ROUNDS = 6


class TargetChoice:
    """Renders the maps selection ranks and picks the next (view, pixel, pose)."""

    config: RunConfig
    backend: Any
    scene: Scene
    trainer: FieldTrainer
    robot: PlannedRobot
    kinematics: Any
    transfer_check: TransferCheck
    rng: np.random.Generator
    table: TableModel
    table_classes: dict[str, int]
    entries: list[dict[str, Any]]

    def _render_query_views(self) -> list[ViewMaps]:
        """The query views as selection ranks them (coverage of the measurements included)."""
        measured = self._measured_points()
        return [self._render(v, measured) for v in self._query_views()]

    def _render(self, view: ScanView, measured: dict[str, np.ndarray] | None = None,
                ) -> ViewMaps:
        """`view`'s maps now, with the run's table model (and, given `measured`, the
        selection's coverage terms)."""
        s = self.config.selection
        with self.trainer.lock:
            return render_view_maps(self.trainer.field, view, s.width, self.scene.table.height,
                                    self.table_classes, measured, s.coverage_m,
                                    self._categorical_coverage(), table=self.table,
                                    refine_iterations=s.refine_iterations,
                                    coverage_surfaces=s.coverage_surfaces)

    def _categorical_coverage(self) -> float:
        """The coverage weight for the next interaction (`categorical_coverage_end`)."""
        s = self.config.selection
        return scheduled_weight(s.categorical_coverage, s.categorical_coverage_end,
                                len(self.entries), self.config.interactions)

    def _measured_points(self) -> dict[str, np.ndarray]:
        """Per head, the 3D points of successful measurements so far."""
        out: dict[str, list] = {}
        for entry in self.entries:
            if entry["success"]:
                out.setdefault(entry["property"], []).append(entry["point"])
        return {head: np.asarray(points) for head, points in out.items()}

    def _actionable_doubt(self, mode: ActiveMode, maps: list[ViewMaps],
                          any_left: bool = False) -> float:
        """The highest uncertainty over pixels the mode could still act on (-1 with
        `any_left` when there are none)."""
        best = -1.0 if any_left else 0.0
        for m in maps:
            feasible, _ = mode.feasibility.evaluate(m.surface)
            allowed = feasible & mode.queries[m.view.keyframe].allowed
            if allowed.any():
                best = max(best, float(m.heads[mode.head.name].score[allowed].max()))
        return best

    def _select(self, mode: ActiveMode, maps: list[ViewMaps]) -> Selection | None:
        tool = mode.approach(np.array([0.5, 0.0, 0.05]), np.array([-1.0, 0.0, 0.0]))[1]

        def pose_for_target(point: np.ndarray, normal: np.ndarray) -> np.ndarray:
            try:
                return mode.approach(point, normal)[0].matrix
            except (InteractionFailed, ValueError):
                return Pose([10.0, 0.0, 0.0]).matrix  # unreachable: the IK check rejects it

        queries = [(m.surface, m.strategy_maps(mode.head.name), mode.queries[m.view.keyframe])
                   for m in maps]
        chosen = None
        for _ in range(SELECTION_ROUNDS):  # each round masks the candidates that failed
            chosen = select_from_views(queries, mode.strategy, mode.feasibility,
                                       self.kinematics, self.transfer_check,
                                       self.backend.joint_positions(), pose_for_target,
                                       tool=tool, candidates=self.config.selection.candidates,
                                       rng=self.rng)
            if chosen is not None or self._actionable_doubt(mode, maps, any_left=True) < 0:
                break
        if chosen is not None:
            self.robot.hint(tool, pose_for_target(chosen.point, chosen.normal), chosen.q)
        return chosen
