"""Relative paths in a config file mean "next to this file": resolved here, once.

A run config names its robot cell, a cell its URDF, a scene its meshes; each is written
relative to the file that names it, so a folder of configs can move as a whole. The loader
hands the file's folder to validation (`base_dir` in the pydantic context), and `ConfigPath`
fields resolve against it; values built in code without a file resolve against the working
directory, which is what a path typed on the command line means.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import AfterValidator, ValidationInfo


def resolve_path(value: str | Path, base_dir: Path | None) -> Path:
    """`value` as an absolute path, a relative one taken from `base_dir` (else the cwd)."""
    path = Path(value).expanduser()
    if not path.is_absolute():
        path = (base_dir if base_dir is not None else Path.cwd()) / path
    return path.resolve()


def base_dir_of(info: ValidationInfo) -> Path | None:
    """The folder of the file being validated, when validation came from a file."""
    context = info.context if isinstance(info.context, dict) else {}
    base = context.get("base_dir")
    return Path(base) if base is not None else None


def _resolved(value: Path, info: ValidationInfo) -> Path:
    return resolve_path(value, base_dir_of(info))


#: A path field of a config model: absolute once validated, so a recorded config and
#: `--resume` find the file from any working directory.
ConfigPath = Annotated[Path, AfterValidator(_resolved)]
