"""Generating a new mode package that installs, registers and passes its own tests."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from probefield_sdk.naming import mode_names

# template path -> output path, relative to the package directory
_FILES = {
    "pyproject.toml.tmpl": "pyproject.toml",
    "README.md.tmpl": "README.md",
    "package/__init__.py.tmpl": "{package}/__init__.py",
    "package/parts.py.tmpl": "{package}/parts.py",
    "tests/test_mode.py.tmpl": "tests/test_{package}.py",
}


class ScaffoldError(ValueError):
    """The mode name or target directory cannot be used; the message says why."""


def scaffold_mode(name: str, parent: Path) -> Path:
    """Write the distribution of mode `name` under `parent`; returns its directory.

    Every name in it (folder and distribution `probefield-NAME`, package, property, entry
    point) comes from `probefield_sdk.naming.mode_names`, the rule docs/sdk.md states.
    """
    try:
        names = mode_names(name)
    except ValueError as exc:
        raise ScaffoldError(str(exc)) from None
    package = names.package
    target = Path(parent) / names.distribution
    if target.exists():
        raise ScaffoldError(f"{target} already exists; choose another --dir or remove it")
    values = {
        "name": names.mode_id,
        "distribution": names.distribution,
        "package": package,
        "property": names.property,
        "title": names.title,
    }
    templates = resources.files("probefield.scaffold") / "templates"
    for source, destination in _FILES.items():
        text = (templates / source).read_text()
        for key, value in values.items():
            text = text.replace("{{" + key + "}}", value)
        out = target / destination.format(package=package)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    return target
