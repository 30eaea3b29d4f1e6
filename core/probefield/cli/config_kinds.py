"""Each kind of config file's model and full check, for `probefield config schema|validate`.

A kind is checked by its own loader, which does more than validate fields (a scene's meshes
must exist, a run config reads the cell it names), so `validate` finds everything a run
would. This sits with the CLI because it reads the models of scenes, robots and runs, which
all stand above the config package.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel

from probefield.config import KINDS, ConfigError, ConfigKind, detect_kind, read_yaml


def model_of(kind: ConfigKind) -> type[BaseModel]:
    """The pydantic model of a kind (imported on use: `probefield config` of one kind
    need not import the others' packages)."""
    if kind == "scene":
        from probefield.scenes.schema import Scene

        return Scene
    if kind == "cell":
        from probefield.robot.franka.config import RealRobotConfig

        return RealRobotConfig
    from probefield.experiment.run_config import RunConfig

    return RunConfig


def check_file(path: str | Path, kind: ConfigKind | None = None) -> tuple[ConfigKind, BaseModel]:
    """Load `path` as `kind` (detected when None) with that kind's loader; a scene may
    also be a built-in scene's name.

    Raises ConfigError listing every problem, naming the file and field.
    """
    if kind == "scene":  # a scene may also be named: a built-in's name
        from probefield.scenes.loading import load_scene

        return kind, load_scene(path).scene
    path = Path(path)
    if kind is None:
        kind = detect_kind(read_yaml(path, allow_empty=True))
        return check_file(path, kind)
    if kind == "cell":
        from probefield.robot.franka.config import load_real_config

        return kind, load_real_config(path)
    if kind == "run":
        from probefield.experiment.session import RunSession, SessionError

        session = RunSession.for_dry_run(config_file=path)
        try:  # what a run checks before it records anything: its scene, modes, settings
            session.check_inputs()
        except SessionError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        return kind, session.config
    raise ConfigError(f"{path}: unknown config kind {kind!r}; one of {', '.join(KINDS)}")
