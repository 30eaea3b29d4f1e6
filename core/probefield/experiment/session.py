"""Putting a run together: config, record, scene, robot, plugins, then the loop.

Everything that can be wrong with the input (unknown scene, mode or strategy, a robot
without a capability a mode needs, an output folder in use, an invalid `real.yaml`) is
found here, before the robot moves, and raised as one `SessionError` naming what to fix.

On the real Franka (`robot: franka`) the table and workspace come from the cell's
`real.yaml` instead of a scene file, the scan is planned here first so the operator can
see it (`plan_scan`: the dry run, and what the first-motion confirmation shows), and a
lost connection ends the run with its record closed and resumable (`RunStopped`).
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import yaml

from probefield.experiment.experimenter import (
    Experimenter,
    InteractionEvent,
    RunRefused,
    default_out_dir,
    torch_threads,
)
from probefield.experiment.run_config import (
    RunConfig,
    RunConfigError,
    dump_run_config,
    load_run_config,
)
from probefield.experiment.scan_plan import MotionPlan, plan_scan
from probefield.record.run_record import RunRecord, atomic_write
from probefield.robot.backend import RobotUnavailable
from probefield.robot.franka.config import RealConfigError, RealRobotConfig, parse_real_config
from probefield.robot.franka.config import load_real_config as _load_real_file
from probefield.scenes.loading import LoadedScene, SceneError, load_scene
from probefield.scenes.schema import RobotBase, Scene, Table
from probefield_sdk.mode_parts import ModeSettingsError
from probefield_sdk.registry import UnknownMode

log = logging.getLogger(__name__)

#: Fields a `--resume` may change; everything else must stay as recorded.
RESUMABLE = {"interactions", "device", "rerun", "threads"}


class SessionError(RuntimeError):
    """The run cannot start; the message says which input is wrong and how to fix it."""


class RunDeclined(SessionError):
    """The operator did not confirm the first motion; nothing moved."""


class RunStopped(RuntimeError):
    """The run ended early because the robot went away; the record is closed and resumable."""


#: Name of the scene a real-robot run reports (the record's folder name and metrics).
REAL_SCENE_NAME = "franka"


def load_cell(config: RunConfig) -> RealRobotConfig:
    """The real-robot cell of a `robot: franka` run: its `franka:` file or inline fields."""
    cell = config.franka
    if cell is None:
        raise SessionError("robot 'franka' needs the cell's real.yaml: pass --robot-config "
                           "real.yaml, or set `franka: real.yaml` (or the fields inline) in "
                           "the run config (docs/real-robot.md)")
    try:
        if isinstance(cell, str):
            return _load_real_file(cell)
        return parse_real_config(cell, "run config", Path.cwd(), prefix="franka.")
    except RealConfigError as exc:
        raise SessionError(str(exc)) from None


def real_scene(cell: RealRobotConfig) -> Scene:
    """The scene the loop plans in on the real robot: the cell's table and workspace.

    Objects are unknown on a real robot (that is what the scan is for) and so is their
    ground truth, which is why the loop scores nothing there. `Scene` validates a scene
    *file*, which must have objects to simulate, so the whole is built unvalidated from
    parts that each validate.
    """
    table = Table(size=cell.table_size, height=cell.table_height, center=cell.table_center)
    robot = RobotBase(workspace_low=cell.workspace.min, workspace_high=cell.workspace.max)
    return Scene.model_construct(name=REAL_SCENE_NAME, description="real robot cell",
                                 table=table, robot=robot, objects=[])


@contextlib.contextmanager
def _no_traceback_for(kind: type[BaseException]) -> Iterator[None]:
    """Log a `kind` error the loop reports as one line, not a traceback: a lost robot is an
    operating condition with a clear message, not a bug to debug."""

    def strip(record: logging.LogRecord) -> bool:
        if record.exc_info and isinstance(record.exc_info[1], kind):
            record.exc_info, record.exc_text = None, None
        return True

    logger = logging.getLogger("probefield.experiment.experimenter")
    logger.addFilter(strip)
    try:
        yield
    finally:
        logger.removeFilter(strip)


def _cell_given_as_config(config_file: str | Path | None, overrides: dict[str, Any],
                          ) -> tuple[str | Path | None, dict[str, Any]]:
    """`--robot franka --config real.yaml`: a file with a top-level `workspace` is the
    cell's setup, not a run config, so it becomes the run's `franka:` cell (the defaults
    stand for the run itself)."""
    if (config_file is None or overrides.get("robot") != "franka"
            or overrides.get("franka") is not None):
        return config_file, overrides
    try:
        data = yaml.safe_load(Path(config_file).read_text())
    except (OSError, yaml.YAMLError):
        return config_file, overrides  # load_run_config says what is wrong with it
    if isinstance(data, dict) and "workspace" in data:
        log.info("%s is a robot cell (it has `workspace`): using it as the run's franka cell",
                 config_file)
        return None, {**overrides, "franka": str(Path(config_file).resolve())}
    return config_file, overrides


class RunSession:
    def __init__(self, config: RunConfig, record: RunRecord | None, resume: bool) -> None:
        """`record` is None only for a session that plans and never runs (`for_dry_run`)."""
        self.config = config
        self.record = record
        self.resume = resume
        self._checked: tuple[LoadedScene, Any] | None = None

    @classmethod
    def prepare(cls, *, config_file: str | Path | None = None,
                overrides: dict[str, Any] | None = None, out: str | Path | None = None,
                resume: str | Path | None = None) -> RunSession:
        overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
        if resume is not None:
            record = RunRecord.open(resume)
            changed = sorted(set(overrides) - RESUMABLE)
            if changed or config_file is not None:
                what = changed + (["--config"] if config_file is not None else [])
                raise SessionError(f"--resume continues {resume} with its recorded config; "
                                   "only --interactions, --device, --threads and --rerun may "
                                   f"change (given: {', '.join(what)})")
            config = load_run_config(record.config_path, **overrides)
            atomic_write(record.config_path, dump_run_config(config).encode())
            return cls(config, record, resume=True)
        config_file, overrides = _cell_given_as_config(config_file, overrides)
        config = load_run_config(config_file, **overrides)
        # An unknown scene, mode or strategy (or a bad real.yaml) is refused before the
        # record exists, so a typo leaves no half-made folder behind to clean up.
        session = cls(config, None, resume=False)
        session._inputs()
        root = Path(out) if out is not None else default_out_dir(_named(config))
        session.record = RunRecord.create(root, dump_run_config(config))
        return session

    def describe(self) -> str:
        c = self.config
        where = f"scene {c.scene}"
        if c.robot == "franka":
            where = (f"real cell {c.franka}" if isinstance(c.franka, str)
                     else "real cell (inline franka:)")
        return (f"{where}, mode {'+'.join(c.modes)}, {c.interactions} interactions, "
                f"strategy {c.strategy}, preset {c.preset}, seed {c.seed}, robot {c.robot}, "
                f"device {c.device}")

    def run(self, on_event: Callable[[InteractionEvent], None] | None = None,
            on_phase: Callable[[str], None] | None = None,
            confirm: Callable[[MotionPlan], bool] | None = None) -> dict[str, Any]:
        """Run the loop. On the real robot, `confirm` (the CLI's prompt; None: --yes) is
        shown the planned scan and must return True before the first motion.

        Raises SessionError before anything moves, RunDeclined when `confirm` says no,
        RunStopped when the robot goes away mid-run (the record then says `robot_lost`).
        """
        c = self.config
        if self.record is None:
            raise SessionError("this session was prepared for a dry run only")
        torch_threads(c)
        loaded, registry = self._inputs()
        backend = self._backend(loaded, registry)
        sink = None
        try:
            if c.robot == "franka" and confirm is not None:
                plan = plan_scan(c, loaded.scene, backend)
                if not confirm(plan):
                    raise RunDeclined(f"the first motion was not confirmed; nothing moved "
                                      f"(start again, or --resume {self.record.root})")
            if c.rerun:
                from probefield.record.rerun_sink import RerunSink, RerunUnavailable

                try:
                    sink = RerunSink(self.record.root / "rerun.rrd", loaded.scene.name)
                except RerunUnavailable as exc:
                    raise SessionError(str(exc)) from None
            try:
                experimenter = Experimenter(c, self.record, backend, loaded.scene,
                                            registry=registry, on_event=on_event,
                                            on_phase=on_phase, sink=sink)
            except (RunRefused, RunConfigError, ModeSettingsError) as exc:
                raise SessionError(str(exc)) from None
            try:
                with _no_traceback_for(RobotUnavailable):
                    return experimenter.run(resume=self.resume)
            except RobotUnavailable as exc:
                metrics = self.record.metrics() or {}
                self.record.write_metrics({**metrics, "status": "robot_lost",
                                           "error": str(exc)})
                raise RunStopped(f"{exc}; the run stopped, the record holds every finished "
                                 f"interaction: continue with 'probefield run --resume "
                                 f"{self.record.root}' once the robot is back") from None
        finally:
            backend.close()

    def dry_run(self) -> MotionPlan:
        """The scan plan from the robot's current joints, moving nothing (`--dry-run`)."""
        loaded, registry = self._inputs()
        backend = self._backend(loaded, registry, sensing=False)
        try:
            return plan_scan(self.config, loaded.scene, backend)
        finally:
            backend.close()

    @classmethod
    def for_dry_run(cls, *, config_file: str | Path | None = None,
                    overrides: dict[str, Any] | None = None) -> RunSession:
        """A session that only plans: no record is created."""
        overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
        config_file, overrides = _cell_given_as_config(config_file, overrides)
        return cls(load_run_config(config_file, **overrides), None, resume=False)

    def _inputs(self) -> tuple[LoadedScene, Any]:
        """The scene (the real cell's, on the Franka) and the plugin registry, checked."""
        if self._checked is not None:
            return self._checked
        c = self.config
        if c.robot == "franka":
            source = Path(c.franka) if isinstance(c.franka, str) else Path.cwd()
            loaded = LoadedScene(real_scene(load_cell(c)), source)
        else:
            try:
                loaded = load_scene(c.scene)
            except SceneError as exc:
                raise SessionError(str(exc)) from None
        from probefield.plugin_host import shared_registry
        from probefield.selection.strategies import known_strategies

        registry = shared_registry()
        for mode_id in c.modes:
            try:
                registry.get(mode_id)
            except UnknownMode as exc:
                raise SessionError(str(exc)) from None
        if c.strategy not in known_strategies(registry):
            raise SessionError(f"unknown strategy {c.strategy!r}; known: "
                               f"{', '.join(known_strategies(registry))}")
        self._checked = (loaded, registry)
        return self._checked

    def _backend(self, loaded: Any, registry: Any, sensing: bool = True) -> Any:
        if self.config.robot == "franka":
            try:
                from probefield.robot.franka.backend import FrankaBackend

                return FrankaBackend(load_cell(self.config), open_camera=sensing)
            except ImportError as exc:
                raise SessionError(str(exc)) from None
            except RobotUnavailable as exc:
                raise SessionError(str(exc)) from None
        from probefield.sim.factory import make_sim_robot

        return make_sim_robot(loaded, seed=self.config.seed, registry=registry)


def _named(config: RunConfig) -> RunConfig:
    """The config as the record's folder name should read it (the real cell has no scene)."""
    if config.robot == "franka":
        return config.model_copy(update={"scene": REAL_SCENE_NAME})
    return config
