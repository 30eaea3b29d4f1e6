"""The three kinds of config file, told apart by their fields, and each one's full check.

`probefield config validate FILE` and `probefield run --config FILE` both need to know what
a file is before reading it as one: a scene has `objects`, a robot cell (`real.yaml`) has
`workspace`, anything else is a run config. Each kind is then checked by its own loader,
which does more than validate fields (a scene's meshes must exist, a run config reads the
cell it names), so `validate` finds everything a run would.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel

from probefield.config.errors import ConfigError
from probefield.config.loading import read_yaml

ConfigKind = Literal["scene", "run", "cell"]
KINDS: tuple[ConfigKind, ...] = ("scene", "run", "cell")


def detect_kind(data: Mapping[str, Any]) -> ConfigKind:
    """What a file's top-level fields say it is (no field is shared between the kinds)."""
    if "objects" in data:
        return "scene"
    if "workspace" in data:
        return "cell"
    return "run"


def model_of(kind: ConfigKind) -> type[BaseModel]:
    """The pydantic model of a kind (imported here so the config package stays below the
    packages whose models it reads)."""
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
        from probefield.experiment.run_config import load_run_config

        return kind, load_run_config(path)
    raise ConfigError(f"{path}: unknown config kind {kind!r}; one of {', '.join(KINDS)}")
