"""Shared fixtures: fake installed plugin distributions and a probefield subprocess runner."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

# a test module that imports mujoco before probefield would otherwise get the GLFW backend,
# which needs a display; probefield sets the same default when it is imported first
os.environ.setdefault("MUJOCO_GL", "egl")

GOOD_MANIFEST = """
import numpy as np

from probefield_sdk import (
    GuardedMove, Label, NoContact, Pose, ReadingSpec, Trace, hookimpl,
)


class Sensor:
    spec = ReadingSpec("wrench", (6,), "N")

    def __init__(self, settings):
        self.settings = settings

    def read(self, robot):
        return robot.read_wrench()


class Press:
    def __init__(self, settings):
        self.settings = settings

    def execute(self, robot, target, sensor):
        robot.move_to(Pose.approaching(target.point + 0.02 * target.normal, -target.normal),
                      tool="poke_tip")
        motion = robot.guarded_move(GuardedMove(-target.normal, 0.03, 0.01, 5.0, "poke_tip"))
        trace = Trace(mode={mode_id!r})
        trace.add("force", motion.force_against(-target.normal), "N")
        return trace


class Tops:
    def __init__(self, settings):
        self.settings = settings

    def __call__(self, maps):
        return maps.usable() & (maps.normals[..., 2] > 0.9) & (maps.height > 0.01)


class PeakForce:
    def __init__(self, settings):
        self.settings = settings

    def convert(self, trace):
        peak = float(np.max(trace.channels["force"]))
        if peak <= 0:
            raise NoContact("never touched")
        return Label(min(peak, 10.0), 1.0)


MANIFEST = dict(
    api_version={api!r},
    id={mode_id!r},
    title="Test mode {mode_id}",
    property="hardness",
    label_space=dict(kind="continuous", unit="N", minimum=0.0, maximum=10.0),
    loss="l1",
    needs=["wrench"],
    sensor="{module}:Sensor",
    primitive="{module}:Press",
    feasibility="{module}:Tops",
    converter="{module}:PeakForce",
)


@hookimpl
def register_modes(register):
    register(MANIFEST)
"""


@dataclass
class SitePackages:
    """A directory that looks like site-packages to importlib.metadata."""

    path: Path

    def add_plugin(
        self, dist: str, module: str, source: str, *, entry_name: str | None = None,
        entry_value: str | None = None,
    ) -> None:
        """Install module `module` with `source`, declared by distribution `dist`."""
        (self.path / f"{module}.py").write_text(textwrap.dedent(source))
        info = self.path / f"{dist.replace('-', '_')}-0.1.0.dist-info"
        info.mkdir(parents=True, exist_ok=True)
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1.0\n")
        (info / "entry_points.txt").write_text(
            f"[probefield.modes]\n{entry_name or module} = {entry_value or module}\n"
        )

    def add_mode(self, dist: str, module: str, mode_id: str, api: str = "1.0") -> None:
        self.add_plugin(dist, module, GOOD_MANIFEST.format(mode_id=mode_id, api=api, module=module))


@pytest.fixture
def site(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> SitePackages:
    """Fake plugin distributions, visible in-process and to `run_cli` subprocesses."""
    path = tmp_path / "site"
    path.mkdir()
    monkeypatch.syspath_prepend(str(path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(path), os.environ.get("PYTHONPATH", "")]))
    return SitePackages(path)


@pytest.fixture(autouse=True)
def isolated_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Keep the user's persisted plugin choices out of every test."""
    config = tmp_path / "config"
    monkeypatch.setenv("PROBEFIELD_CONFIG_DIR", str(config))
    monkeypatch.delenv("PROBEFIELD_PLUGINS", raising=False)
    monkeypatch.delenv("PROBEFIELD_STRICT_PLUGINS", raising=False)
    from probefield.plugin_host import reset_shared_registry

    reset_shared_registry()
    return config


@dataclass
class CliResult:
    code: int
    stdout: str
    stderr: str

    def json(self) -> object:
        return json.loads(self.stdout)


@pytest.fixture
def run_cli() -> Callable[..., CliResult]:
    """Run `python -m probefield ARGS` in a fresh process with the test's environment."""

    def run(*args: str, env: dict[str, str] | None = None, timeout: float = 120) -> CliResult:
        full_env = {**os.environ, **(env or {})}
        proc = subprocess.run(
            [sys.executable, "-m", "probefield", *args],
            capture_output=True, text=True, env=full_env, timeout=timeout,
        )
        return CliResult(proc.returncode, proc.stdout, proc.stderr)

    return run
