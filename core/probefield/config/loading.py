"""Reading a YAML file into a pydantic model: one reader, one error format, for every config.

Scenes, run configs and robot cells all come through `load_yaml_model` (or, for data already
read and then changed, such as a run config with command-line overrides, `validate_model`).
Every problem of a file is reported at once, one line each, as `FILE: yaml.path: message`,
where the path is the one a user sees in the file, not pydantic's internal location.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError, ValidationInfo

from probefield.config.errors import ConfigError
from probefield.config.paths import base_dir_of, resolve_path

M = TypeVar("M", bound=BaseModel)


class ReferencedFileError(Exception):
    """A config file named inside another one (a run config's cell) is invalid.

    Deliberately not a ValueError: pydantic turns those into one error line of the outer
    file, which would bury the inner file's own `FILE: field: message` lines. This carries
    the inner `ConfigError` out of validation; `validate_model` raises that error itself.
    """

    def __init__(self, error: ConfigError) -> None:
        super().__init__(str(error))
        self.error = error


def read_yaml(path: str | Path, *, allow_empty: bool = False,
              error: type[ConfigError] = ConfigError) -> dict[str, Any]:
    """The top-level mapping of a YAML file; an empty file is `{}` when `allow_empty`.

    `error` is the ConfigError subclass to raise, so a caller that catches its own kind
    (`SceneError`, `RunConfigError`, `RealConfigError`) keeps catching every problem.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise error(f"{path}: cannot read: no such file") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None
    if data is None and allow_empty:
        return {}
    if not isinstance(data, dict):
        raise error(f"{path}: the top level must be a mapping of fields, got "
                    f"{type(data).__name__}")
    return data


def validate_model(model: type[M], data: Mapping[str, Any], *, source: str | Path,
                   base_dir: Path | None = None, error: type[ConfigError] = ConfigError) -> M:
    """`data` as a `model`, every problem named by `source` and its YAML path.

    `base_dir` is where relative paths in the data are meant from (the file's folder);
    None: the working directory, as for values typed on the command line.
    """
    try:
        return model.model_validate(data, context={"base_dir": base_dir, "source": source})
    except ValidationError as exc:
        raise error(format_errors(source, data, exc)) from None
    except ReferencedFileError as exc:
        raise exc.error from None


def load_yaml_model(path: str | Path, model: type[M], *, allow_empty: bool = False,
                    error: type[ConfigError] = ConfigError) -> M:
    """Read and validate one config file; raises `error` naming the file and fields."""
    path = Path(path)
    data = read_yaml(path, allow_empty=allow_empty, error=error)
    return validate_model(model, data, source=path, base_dir=path.resolve().parent,
                          error=error)


def load_referenced(value: str | Path, model: type[M], info: ValidationInfo,
                    error: type[ConfigError] = ConfigError) -> M:
    """Inside a validator: the file `value` names (relative to the file being validated),
    loaded once as a `model`; its problems are reported with that file's own name."""
    try:
        return load_yaml_model(resolve_path(value, base_dir_of(info)), model, error=error)
    except ConfigError as exc:
        raise ReferencedFileError(exc) from None


def format_errors(source: str | Path, data: object, exc: ValidationError) -> str:
    """One line per distinct problem: `source: yaml.path: message`."""
    lines: list[str] = []
    for err in exc.errors():
        loc = yaml_path(data, tuple(p for p in err["loc"] if not str(p).startswith("function-")))
        message = err["msg"].removeprefix("Value error, ")
        for part in message.splitlines():  # a model's check may find several problems
            line = f"{source}: {loc}: {part}" if loc else f"{source}: {part}"
            if line not in lines:
                lines.append(line)
    return "\n".join(lines)


def yaml_path(data: object, loc: tuple[int | str, ...]) -> str:
    """The error location as a path in the file: pydantic's union tags are not keys there.

    A discriminated union adds its tag (`objects.0.shape.box.size`, `robot.franka.cell`)
    and a plain union the member type (`color.str`); both are dropped by walking the loaded
    YAML alongside `loc`. A tag that is not the node's `kind` (a catch-all member) is
    recognised by the key after it being in the node.
    """
    parts: list[str] = []
    node, lost = data, False
    for index, part in enumerate(loc):
        if lost:  # past a key the file lacks: keep the rest of pydantic's path as it is
            parts.append(str(part))
            continue
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(part, str) and (not isinstance(node, dict) or node.get("kind") == part
                                        or _next_is_key(node, loc[index + 1:])):
            continue
        else:
            lost = True
        parts.append(str(part))
    return ".".join(parts)


def _next_is_key(node: dict[Any, Any], rest: tuple[int | str, ...]) -> bool:
    return bool(rest) and rest[0] in node
