"""Scan -> field: the scan's views, the table model, query masks, geometry, collision mesh.

Run at the start, after a disturbance (a re-scan) and on `--resume`; each time the views
are new, so the query masks and the table's labels are made afresh for them.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

from probefield.camera.rgbd import RGBDFrame
from probefield.camera.scan_view import ScanView
from probefield.experiment.active_mode import ActiveMode
from probefield.experiment.disturbance import DisturbanceDetector, depth_disagreement
from probefield.experiment.label_placement import label_table
from probefield.experiment.run_config import RunConfig
from probefield.experiment.run_state import RunState
from probefield.experiment.scan import interaction_view_first, look_from, scan, scan_sequence
from probefield.experiment.training_budget import FitWhileMoving, TrainingBudget
from probefield.feasibility.mask import QueryMask
from probefield.field.geometry import extract_mesh
from probefield.field.trainer import FieldTrainer
from probefield.maps.capture_obstacle import capture_obstacle
from probefield.maps.mesh_box import mesh_box
from probefield.maps.seen_free_space import seen_through
from probefield.maps.table_model import TableModel
from probefield.motion.collision_world import CollisionWorld
from probefield.motion.planned_robot import PlannedRobot
from probefield.robot.backend import SimulatorFacilities
from probefield.scenes.schema import Scene

log = logging.getLogger(__name__)

#: The planner's obstacle of the latest capture after the robot changed the scene.
CAPTURE = "capture"
#: The collision world's name of the field's mesh.
SCENE = "scene"


class Survey:
    """Scans the scene into the field and keeps the planner's mesh of it."""

    def __init__(self, config: RunConfig, scene: Scene, robot: PlannedRobot,
                 trainer: FieldTrainer, budget: TrainingBudget, world: CollisionWorld,
                 modes: Sequence[ActiveMode], disturbance: DisturbanceDetector,
                 on_phase: Callable[[str], None],
                 simulator: SimulatorFacilities | None = None) -> None:
        self.config, self.scene, self.robot, self.trainer = config, scene, robot, trainer
        self.simulator = simulator
        self.budget, self.world, self.modes = budget, world, list(modes)
        self.disturbance, self.on_phase = disturbance, on_phase
        #: The first scan's joint goals and interaction view: a re-scan (after a
        #: disturbance) visits the same poses, so it sees and scores what the first did.
        self.goals: list[Any] | None = None
        self.first_view: Any = None
        #: The overhead look's joint goal, visited after `goals` (None: none).
        self.overhead_q: Any = None

    def scan_and_fit(self, state: RunState, refit_s: float | None = None) -> None:
        """Scan, label the table, train (`refit_s` when the weights are already trained)."""
        c = self.config
        self.on_phase("scanning")
        with state.timed("scan"):
            if self.goals is None:  # the poses of the first scan; a re-scan visits them again
                self.goals, self.overhead_q = scan_sequence(
                    self.robot.kinematics, self.robot.world, self.scene, c.scan, c.seed)
            fit = FitWhileMoving(self.budget, min(refit_s, c.scan.geometry_s)
                                 if refit_s is not None else c.scan.geometry_s)
            views = scan(self.robot, self.trainer, self.goals, self.simulator, fit.moving)
            state.views = (views if self.first_view is None
                           else interaction_view_first(views, self.first_view))
            state.overhead = (None if self.overhead_q is None
                              else look_from(self.robot, self.overhead_q, fit.moving()))
            if self.first_view is None:
                self.first_view = state.views[0].q
            state.table = TableModel.fit([v.frame for v in state.views],
                                         self.scene.table.height)
            for mode in self.modes:
                mode.queries = {v.keyframe: self.new_query(state, v)
                                for v in state.query_views()}
            self.label_table(state)
        seconds = fit.remaining_s()  # the rest of the budget the moves did not train
        rate = c.training.steps_per_second
        self.on_phase(f"fitting geometry ({seconds:.0f} s)" if rate is None
                      else f"fitting geometry ({round(seconds * rate)} steps)")
        self.budget.train(seconds)
        with state.timed("mesh"):
            # what the capture where the arm waits shows: sharper than the field's mesh at
            # edges, where marching cubes on a young field round a box's top by a cell; the
            # mesh then leaves out what this capture sees through
            self.keep_clear_of(state, state.waiting_view().frame)
            self.update_mesh(state)
        self.disturbance.calibrate(self.disagreement(state, state.waiting_view().frame))

    def new_query(self, state: RunState, view: ScanView) -> QueryMask:
        """A query mask of `view` with the table (and what is too low to tell from it) out."""
        width = self.config.selection.width
        query = QueryMask(view.small_shape(width))
        query.mark_mask(state.table.frame_masks(view.frame, view.step(width)).not_actionable,
                        "table")
        return query

    def label_table(self, state: RunState) -> None:
        label_table(self.trainer, state.views, state.table, self.modes,
                    self.config.training.table_confidence)

    def update_mesh(self, state: RunState) -> None:
        """The field's surface above the table, as the planner's obstacle."""
        mesh = self.extract_mesh(state, above_table=True)
        if mesh is None:  # nothing above the table: only the table box remains
            return
        state.mesh = mesh
        self.world.add_mesh(SCENE, mesh)
        log.info("collision mesh: %d faces", len(mesh.faces))

    def keep_clear_of(self, state: RunState, frame: RGBDFrame) -> None:
        """The planner also avoids what `frame`, a capture of the interaction view just
        taken, shows above the table, until the next one replaces it. The field's mesh is
        a cell coarse (about 1.5 cm at the default resolution): it rounds the edge of a
        box by more than the planner's 1 cm margin (a spectrometer reading a mug's side
        met the box beside it at 7.9 N), and lags a scene the robot itself changed (a
        pushed object). The capture is sharp to its 5 mm cells and current."""
        low, high = mesh_box(self.scene, state.views, self.trainer.config.sampling.near, True)
        mesh = capture_obstacle(frame, low, high)
        if mesh is None:
            self.world.remove(CAPTURE)
        else:
            self.world.add_mesh(CAPTURE, mesh)
            log.info("capture obstacle: %d faces", len(mesh.faces))
        state.capture = frame

    def extract_mesh(self, state: RunState, above_table: bool) -> Any:
        """The field's surface in the box `mesh_box` gives, or None (logged) if it is empty.
        The collision mesh (`above_table`) leaves out what the interaction view's latest
        capture sees through (`seen_through`: a pushed object's old place, which the field
        remembers for a while)."""
        low, high = mesh_box(self.scene, state.views, self.trainer.config.sampling.near,
                             above_table)
        latest = state.capture if state.capture is not None else state.views[0].frame
        try:
            return extract_mesh(self.trainer.field, low, high, self.config.scan.mesh_resolution,
                                seen_free=seen_through(latest) if above_table else None)
        except ValueError as exc:
            log.warning("no %s mesh: %s", "collision" if above_table else "record", exc)
            return None

    def disagreement(self, state: RunState, frame: RGBDFrame) -> float:
        """How far `frame`, a capture where the arm waits, disagrees with the field's depth
        there (the overhead view, else the interaction view)."""
        with self.trainer.lock:
            return depth_disagreement(self.trainer.field, state.waiting_view(), frame,
                                      self.config.selection.width)
