"""What a bench cell's result depends on, as one hash: reuse a record only when it matches.

A bench reads back a cell whose record already finished instead of running it again. That
is only honest when the record was made by the same thing the bench would run now: the
same resolved run config (every default filled in, so a changed default counts), the same
scene content (not only its name), and the same code, meaning the installed probefield
and plugin versions and, where the code is a git checkout, its commit and any uncommitted
change. The key of each cell is written beside its record before the cell starts
(`OUT/keys/NAME.json`, so a cell killed with the bench is continued only by the same
thing); a record whose key differs, or that has none, is moved aside to `OUT/stale/`,
never overwritten or deleted, and the cell runs afresh.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import subprocess
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

#: Config fields that do not change what a cell measures up to its interaction count: the
#: count itself (a longer bench continues the record), the output folder.
NOT_IN_KEY = ("interactions",)


#: The `probefield run` flags a bench cell is run with, and the run-config field of each
#: (the bench does not import the CLI; a test checks these against `run`'s own parser).
RUN_FLAGS = {"--scene": "scene", "--mode": "modes", "--strategy": "strategy",
             "--seed": "seed", "--interactions": "interactions", "--threads": "threads",
             "--geometry-s": "scan.geometry_s", "--train-s": "training.per_interaction_s",
             "--steps-per-second": "training.steps_per_second"}


def run_overrides(command_args: list[str]) -> dict[str, Any]:
    """The run-config overrides of a cell's `probefield run` arguments (`RUN_FLAGS` and
    `--set KEY=VALUE`), as `run` applies them."""
    from probefield.experiment.run_config import parse_setting

    overrides: dict[str, Any] = {}
    settings: dict[str, Any] = {}
    pairs = iter(command_args)
    for flag in pairs:
        value = next(pairs)
        if flag == "--set":
            key, parsed = parse_setting(value)
            settings[key] = parsed
        elif flag == "--mode":
            overrides.setdefault("modes", []).append(value)
        elif flag in RUN_FLAGS:
            overrides[RUN_FLAGS[flag]] = value
        else:
            raise ValueError(f"a bench cell cannot be run with {flag!r}")
    return {**overrides, **settings}


def cell_inputs(command_args: list[str], code: dict[str, Any]) -> dict[str, Any]:
    """Everything the cell's record depends on, from the `probefield run` arguments it is
    run with: the resolved config, the scene's content, and `code` (`code_identity()`)."""
    from probefield.experiment.run_config import load_run_config
    from probefield.scenes.loading import load_scene

    config = load_run_config(**run_overrides(command_args)).model_dump(mode="json")
    for name in NOT_IN_KEY:
        config.pop(name, None)
    scene = load_scene(config["scene"]).scene.model_dump(mode="json")
    return {"config": config, "scene": scene, "code": code}


def key_of(inputs: dict[str, Any]) -> str:
    text = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@cache
def code_identity() -> dict[str, Any]:
    """The installed probefield distributions with their versions, and the git commit
    (with a hash of uncommitted changes) of each one installed from a checkout."""
    found: dict[str, Any] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"] or ""
        if not name.lower().startswith("probefield"):
            continue
        entry: dict[str, Any] = {"version": dist.version}
        source = _module_dir(name.lower().replace("-", "_"))
        if source is not None:
            entry.update(_git_state(source))
        found[name.lower()] = entry
    return dict(sorted(found.items()))


def _module_dir(module: str) -> Path | None:
    """Where the package a cell will import is (an editable install, a checkout on the
    path, site-packages), without importing it."""
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or spec.origin is None:
        return None
    return Path(spec.origin).parent


def _git_state(folder: Path) -> dict[str, str]:
    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(folder), *args], capture_output=True,
                                  text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {}
    changes = (git("diff", "HEAD", "--", ".") or "") + (
        git("status", "--porcelain", "--untracked-files=no", "--", ".") or "")
    state = {"commit": commit.strip()}
    if changes:
        state["uncommitted"] = hashlib.sha256(changes.encode()).hexdigest()[:16]
    return state


def key_path(out: Path, cell_name: str) -> Path:
    return out / "keys" / f"{cell_name}.json"


def recorded_key(out: Path, cell_name: str) -> str | None:
    """The key the cell's record was made with; None for a record from before keys."""
    try:
        return json.loads(key_path(out, cell_name).read_text()).get("key")
    except (OSError, ValueError, AttributeError):
        return None


def write_key(out: Path, cell_name: str, key: str, inputs: dict[str, Any]) -> None:
    from probefield.record.run_record import atomic_write

    path = key_path(out, cell_name)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, json.dumps({"key": key, "inputs": inputs}, indent=1,
                                  default=str).encode())
