"""What one run knows as it goes: its views, table model, interactions, curve and status.

The loop's collaborators (`survey.py`, `target_choice.py`, `scene_changes.py`,
`run_bookkeeping.py`) read and update this one object, handed to them explicitly, instead
of sharing attributes of one `self`.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

from probefield.camera.scan_view import ScanView
from probefield.maps.table_model import TableModel
from probefield.record.interaction import Interaction

#: How a run ended: `finished` (its interactions done), `confident` (the map is sure
#: wherever a mode can act), `no_target` (nothing feasible left), `aborted` (too many
#: failures in a row), `stuck` (no checked path back to the view: the arm stopped where
#: it was; resumable), `mode_failing` (a mode's part kept raising), `interrupted`
#: (Ctrl-C), `error`.
RunStatus = Literal["running", "finished", "confident", "no_target", "aborted", "stuck",
                    "mode_failing", "interrupted", "error"]


#: A curve point's clocks: they hold wall seconds, so no two runs share them (comparisons
#: of records leave them out).
CURVE_CLOCKS = ("wall_s", "robot_s")
#: The phases (`RunState.phase_s`) of computing a real arm would stand still for.
WAITED_ON = ("train", "select", "mesh")


@dataclass
class RunState:
    """The run's changing state; `entries` are the interactions the record holds."""

    table: TableModel
    #: True: targets are chosen in the first view only (the paper; or a strategy that
    #: needs one image, like the segment baseline); False: in every scan view.
    first_view_only: bool
    status: RunStatus = "running"
    views: list[ScanView] = field(default_factory=list)
    entries: list[Interaction] = field(default_factory=list)
    curve: list[dict[str, Any]] = field(default_factory=list)
    failures: Counter[str] = field(default_factory=Counter)
    phase_s: Counter[str] = field(default_factory=Counter)
    #: The computing the arm waits on, by phase (`WAITED_ON`): training by its budget when
    #: that is a step count (`TrainingBudget`: the load beside the run does not inflate
    #: it), selecting and meshing by the wall clock. Robot time in the simulator adds these.
    waited_s: Counter[str] = field(default_factory=Counter)
    rescans: int = 0
    #: The scan's overhead look (`scan.overhead_view`, not a keyframe): the arm waits
    #: there between interactions and looks there for a disturbance. None (off, out of
    #: reach, or stale after the robot changed the scene): the interaction view,
    #: `views[0]`, serves. Targets are chosen and the map is scored in `views[0]` either way.
    overhead: ScanView | None = None
    #: The collision mesh the planner has now (None: the table box only).
    mesh: Any = None
    #: The interaction view's latest capture: the planner keeps clear of what it shows and
    #: the field's mesh loses what it sees through (`Survey.keep_clear_of`).
    capture: Any = None
    #: The field trained on a new keyframe whose mesh is not extracted yet.
    mesh_stale: bool = False
    #: Wall seconds of earlier sessions of this run (`--resume`), and this one's start.
    previous_wall_s: float = 0.0
    started: float = field(default_factory=time.perf_counter)
    #: The simulator's clock (None on a real arm), where it stood when this session
    #: started, and the simulated seconds of earlier sessions: the arm's motion time.
    motion_clock: Callable[[], float] | None = None
    motion_started: float = 0.0
    previous_motion_s: float = 0.0
    heldout: dict[str, Any] | None = None
    #: With status `mode_failing`: the mode whose parts kept raising.
    failing_mode: str | None = None
    #: With status `stuck`: why the arm found no checked way back to its view.
    stuck: str | None = None

    def waiting_view(self) -> ScanView:
        """Where the arm returns to after an interaction that leaves the scene as it was."""
        return self.overhead if self.overhead is not None else self.views[0]

    def query_views(self) -> list[ScanView]:
        """The views targets are chosen in."""
        return self.views[:1] if self.first_view_only else list(self.views)

    def wall_s(self) -> float:
        return self.previous_wall_s + time.perf_counter() - self.started

    def start_clocks(self) -> None:
        self.started = time.perf_counter()
        if self.motion_clock is not None:
            self.motion_started = self.motion_clock()

    def continue_clocks(self, previous: dict[str, Any]) -> None:
        """Go on from the clocks of a record's `metrics.json`: a run's times add up over its
        sessions."""
        self.previous_wall_s = float(previous.get("wall_s") or 0.0)
        self.previous_motion_s = float(previous.get("motion_s") or 0.0)
        self.phase_s.update({k: float(v) for k, v in previous.get("phase_s", {}).items()})
        # a record from before `waited_s` was kept counted the wall seconds of those phases
        waited = previous.get("waited_s") or {p: self.phase_s[p] for p in WAITED_ON
                                              if p in self.phase_s}
        self.waited_s.update({k: float(v) for k, v in waited.items()})

    def motion_s(self) -> float | None:
        """Simulated seconds the arm has spent moving (None on a real arm)."""
        if self.motion_clock is None:
            return None
        return self.previous_motion_s + self.motion_clock() - self.motion_started

    def robot_s(self) -> float:
        """What the run has cost a real arm so far. On one, its wall time. In the simulator,
        which steps faster or slower than real time, the motion by the simulator's clock
        plus the computing the arm waits on (`waited_s`: fitting and training, selecting,
        meshing); the training that runs while the arm moves is free, as on the arm."""
        motion = self.motion_s()
        if motion is None:
            return self.wall_s()
        return motion + sum(self.waited_s[p] for p in WAITED_ON)

    def done(self, count_failed: bool) -> int:
        """Interactions that count towards the run's budget."""
        return len(self.entries) if count_failed else sum(1 for e in self.entries
                                                          if e.success)

    @contextmanager
    def timed(self, phase: str) -> Iterator[None]:
        """Add the block's wall time to `phase_s[phase]`, and to `waited_s[phase]` for a
        phase the arm waits on."""
        start = time.perf_counter()
        try:
            yield
        finally:
            wall = time.perf_counter() - start
            self.phase_s[phase] += wall
            if phase in WAITED_ON:
                self.waited_s[phase] += wall
