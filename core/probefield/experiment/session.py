"""Putting a run together: config, record, scene, robot, plugins, then the loop.

Everything that can be wrong with the input (unknown scene, mode or strategy, a robot
without a capability a mode needs, an output folder in use, an invalid `real.yaml`) is
found here, before the robot moves, and raised as one `SessionError` naming what to fix.

What differs between robots is the run config's `robot:` variant's to say (the scene the
loop plans in, the record's name, whether the first motion waits for the operator) and
the backend is built by `probefield.backends` from it, so nothing here asks which robot
it is. Where the first motion needs confirming (the real Franka) the scan is planned here
first so the operator can see it (`plan_scan`: the dry run, and what the confirmation
shows), and a lost connection ends the run with its record closed and resumable
(`RunStopped`).
"""

from __future__ import annotations

import contextlib
import errno
import logging
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from probefield.backends import BackendInputs, UnknownBackend, build_backend, factory_for
from probefield.config.errors import ConfigError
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
from probefield.record.run_observer import Observers, RunObserver
from probefield.record.run_record import STORAGE_ERRNOS, RunRecord, atomic_write
from probefield.robot.backend import RobotUnavailable
from probefield.scenes.loading import LoadedScene
from probefield.scenes.schema import Scene
from probefield_sdk.mode_parts import ModeParts, ModeSettingsError, build_mode
from probefield_sdk.registry import UnknownMode

#: Fields a `--resume` may change; everything else must stay as recorded.
RESUMABLE = {"interactions", "device", "rerun", "threads"}


class SessionError(RuntimeError):
    """The run cannot start; the message says which input is wrong and how to fix it."""


class RunDeclined(SessionError):
    """The operator did not confirm the first motion; nothing moved."""


class RunStopped(RuntimeError):
    """The run ended early because the robot went away; the record is closed and resumable."""


@contextlib.contextmanager
def _no_traceback_for(kind: type[BaseException],
                      only: Callable[[BaseException], bool] = lambda exc: True
                      ) -> Iterator[None]:
    """Log a `kind` error the loop reports as one line, not a traceback: a lost robot or
    a full disk is an operating condition with a clear message, not a bug to debug."""

    def strip(record: logging.LogRecord) -> bool:
        if (record.exc_info and isinstance(record.exc_info[1], kind)
                and only(record.exc_info[1])):
            record.exc_info, record.exc_text = None, None
        return True

    logger = logging.getLogger("probefield.experiment.experimenter")
    logger.addFilter(strip)
    try:
        yield
    finally:
        logger.removeFilter(strip)


class RunSession:
    def __init__(self, config: RunConfig, record: RunRecord | None, resume: bool) -> None:
        """`record` is None only for a session that plans and never runs (`for_dry_run`)."""
        self.config = config
        self.record = record
        self.resume = resume
        self._checked: tuple[LoadedScene, Any] | None = None
        #: The modes' parts, built once by the checks and handed to the loop.
        self._parts: dict[str, ModeParts] = {}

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
            record.check_free_space(config.interactions, new=False)
            try:
                atomic_write(record.config_path, dump_run_config(config).encode())
            except OSError as exc:
                raise record.storage_error(exc, "cannot be written", new=False) from None
            return cls(config, record, resume=True)
        config = load_run_config(config_file, **overrides)
        # An unknown scene, mode or strategy (or a bad real.yaml) is refused before the
        # record exists, so a typo leaves no half-made folder behind to clean up.
        session = cls(config, None, resume=False)
        session._inputs()
        root = Path(out) if out is not None else default_out_dir(_named(config))
        session.record = RunRecord.create(root, dump_run_config(config), config.interactions)
        return session

    def describe(self) -> str:
        c = self.config
        return (f"{c.robot.describe(c.scene)}, mode {'+'.join(c.modes)}, {c.interactions} "
                f"interactions, strategy {c.strategy}, preset {c.preset}, seed {c.seed}, "
                f"robot {c.robot.kind}, device {c.device}")

    @property
    def confirms_first_motion(self) -> bool:
        """Whether `run` shows the planned scan to `confirm` before anything moves."""
        return self.config.robot.confirm_first_motion

    def run(self, on_event: Callable[[InteractionEvent], None] | None = None,
            on_phase: Callable[[str], None] | None = None,
            confirm: Callable[[MotionPlan], bool] | None = None,
            observers: Sequence[RunObserver] = ()) -> dict[str, Any]:
        """Run the loop. Where the robot confirms its first motion (the real arm),
        `confirm` (the CLI's prompt; None: --yes) is shown the planned scan and must
        return True before anything moves. `observers` (the live viewer) watch it; each
        is closed when the run ends.

        Raises SessionError before anything moves, RunDeclined when `confirm` says no,
        RunStopped when the robot goes away mid-run (the record then says `robot_lost`).
        """
        c = self.config
        if self.record is None:
            raise SessionError("this session was prepared for a dry run only")
        torch_threads(c)
        loaded, registry = self._inputs()
        backend = self._backend(loaded, registry)
        watching = list(observers)
        try:
            if c.robot.confirm_first_motion and confirm is not None:
                plan = plan_scan(c, loaded.scene, backend)
                if not confirm(plan):
                    raise RunDeclined(f"the first motion was not confirmed; nothing moved "
                                      f"(start again, or --resume {self.record.root})")
            if c.rerun:
                from probefield.record.rerun_sink import RerunSink, RerunUnavailable

                try:
                    watching.append(RerunSink(self.record.root / "rerun.rrd",
                                              loaded.scene.name))
                except RerunUnavailable as exc:
                    raise SessionError(str(exc)) from None
            try:
                experimenter = Experimenter(c, self.record, backend, loaded.scene,
                                            registry=registry, on_event=on_event,
                                            on_phase=on_phase,
                                            observer=Observers(watching) if watching else None,
                                            parts=self._parts)
            except (RunRefused, RunConfigError, ModeSettingsError) as exc:
                raise SessionError(str(exc)) from None
            try:
                root = self.record.root
                with _no_traceback_for(RobotUnavailable), _no_traceback_for(
                        OSError, lambda exc: _record_write_failed(exc, root)):
                    return experimenter.run(resume=self.resume)
            except RobotUnavailable as exc:
                metrics = self.record.metrics() or {}
                self.record.write_metrics({**metrics, "status": "robot_lost",
                                           "error": str(exc)})
                raise RunStopped(f"{exc}; the run stopped, the record holds every finished "
                                 f"interaction: continue with 'probefield run --resume "
                                 f"{self.record.root}' once the robot is back") from None
            except OSError as exc:
                if not _record_write_failed(exc, self.record.root):
                    raise
                message = str(self.record.storage_error(exc, "could not be written", new=False))
                with contextlib.suppress(OSError):  # a full disk may refuse this too
                    metrics = self.record.metrics() or {}
                    self.record.write_metrics({**metrics, "status": "write_failed",
                                               "error": message})
                raise RunStopped(f"{message}; the run stopped, the record holds every "
                                 "finished interaction: continue with 'probefield run "
                                 f"--resume {self.record.root}' once it can be written") from None
        finally:
            Observers(watching).close()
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
        return cls(load_run_config(config_file, **overrides), None, resume=False)

    def wrap_parts(self, wrap: Callable[[ModeParts], ModeParts]) -> None:
        """Run each mode with `wrap(parts)` in place of its built parts: how tests and
        `benchmarks/fault_matrix.py` inject a fault into a real run."""
        self._inputs()
        self._parts = {mode_id: wrap(parts) for mode_id, parts in self._parts.items()}

    def check_inputs(self) -> None:
        """Every check a run makes before it records anything (`probefield config
        validate`); raises SessionError naming the first problem. Touches no hardware."""
        self._inputs()

    def _inputs(self) -> tuple[LoadedScene, Any]:
        """The scene the loop plans in and the plugin registry, checked, with the robot's
        backend known (its hardware is not touched yet)."""
        if self._checked is not None:
            return self._checked
        c = self.config
        try:
            factory_for(c.robot.kind)
            loaded = c.robot.planning_scene(c.scene)
        except (UnknownBackend, ConfigError) as exc:
            raise SessionError(str(exc)) from None
        from probefield.plugin_host import shared_registry
        from probefield.selection.strategies import known_strategies

        registry = shared_registry()
        for mode_id in c.modes:
            self._parts[mode_id] = _check_mode(registry, mode_id,
                                               c.mode_settings.get(mode_id), loaded.scene)
        unused = sorted(set(c.mode_settings) - set(c.modes))
        if unused and not self.resume:  # a record may predate this check: let it go on
            raise SessionError(f"mode_settings names {', '.join(map(repr, unused))}, which "
                               f"this run does not run (modes: {', '.join(c.modes)}); fix "
                               "the mode id or add it to modes")
        if c.strategy not in known_strategies(registry):
            raise SessionError(f"unknown strategy {c.strategy!r}; known: "
                               f"{', '.join(known_strategies(registry))}")
        self._checked = (loaded, registry)
        return self._checked

    def _backend(self, loaded: LoadedScene, registry: Any, sensing: bool = True) -> Any:
        inputs = BackendInputs(scene=loaded, seed=self.config.seed, registry=registry,
                               sensing=sensing)
        try:
            return build_backend(self.config.robot, inputs)
        except (ImportError, RobotUnavailable, UnknownBackend) as exc:
            raise SessionError(str(exc)) from None


def _check_mode(registry: Any, mode_id: str, settings: dict[str, Any] | None,
                scene: Scene) -> ModeParts:
    """Refuse, before anything is recorded, a mode that is unknown, whose settings or parts
    do not build, or whose property a simulated scene has no truth of (it would run
    unscored without a word)."""
    try:
        entry = registry.get(mode_id)
    except UnknownMode as exc:
        raise SessionError(str(exc)) from None
    try:
        parts = build_mode(registry, mode_id, settings)
    except ModeSettingsError as exc:
        raise SessionError(str(exc)) from None
    except Exception as exc:  # a part reference or a part's constructor: the plugin's bug
        raise SessionError(f"mode {mode_id!r} (plugin {entry.plugin!r}): its parts do not "
                           f"build: {type(exc).__name__}: {exc}; fix the mode's manifest "
                           f"or part, then check it with 'probefield doctor "
                           f"{entry.plugin}'") from None
    prop = entry.manifest.property
    if scene.objects and prop not in scene.properties:
        known = ", ".join(scene.properties) or "none"
        raise SessionError(f"scene {scene.name!r} has no ground truth of property {prop!r}, "
                           f"which mode {mode_id!r} maps (it has: {known}); add "
                           f"`properties: {{{prop}: ...}}` to the scene (docs/scenes.md) or "
                           "choose a mode of a property it has")
    return parts


def _record_write_failed(exc: OSError, root: Path) -> bool:
    """Whether `exc` is the record's disk refusing a write (full, read-only, no longer
    ours), not a plugin's or the robot's I/O."""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS):
        return True
    if exc.errno not in STORAGE_ERRNOS or not exc.filename:
        return False
    return Path(exc.filename).absolute().is_relative_to(root.absolute())


def _named(config: RunConfig) -> RunConfig:
    """The config as the record's folder name should read it (the real cell has no scene)."""
    return config.model_copy(update={"scene": config.robot.record_scene(config.scene)})
