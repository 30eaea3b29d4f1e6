"""A freshly scaffolded mode installs, is discovered and passes its own conformance test."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def pip_install_target(package: Path, target: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(package)],
        check=True, capture_output=True, text=True,
    )


def test_scaffolded_mode_installs_lists_and_passes_its_tests(tmp_path, run_cli):
    created = run_cli("new-mode", "hardness", "--dir", str(tmp_path))
    assert created.code == 0, created.stderr
    package = tmp_path / "probefield-hardness"
    assert (package / "probefield_hardness" / "__init__.py").exists()

    target = tmp_path / "installed"
    pip_install_target(package, target)
    env = {"PYTHONPATH": os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")])}
    modes = {m["id"]: m for m in run_cli("modes", "--json", env=env).json()}
    assert modes["hardness"]["distribution"] == "probefield-hardness"
    assert modes["hardness"]["status"] == "ok"

    tests = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(package / "tests")],
        capture_output=True, text=True, env={**os.environ, **env}, cwd=tmp_path,
    )
    assert tests.returncode == 0, tests.stdout + tests.stderr
    assert "6 passed" in tests.stdout


@pytest.mark.parametrize(
    ("bad", "hint"),
    [("Hardness", "try 'hardness'"), ("1st", ""), ("hardness_tap", "try 'hardness-tap'"),
     ("tap--twice", "try 'tap-twice'"), ("trailing-", "try 'trailing'"), ("x" * 41, "")],
)
def test_bad_mode_names_are_refused_with_the_rule_and_a_suggestion(tmp_path, run_cli, bad, hint):
    result = run_cli("new-mode", bad, "--dir", str(tmp_path))
    assert result.code == 2 and "mode name" in result.stderr
    assert "joined by single hyphens" in result.stderr and hint in result.stderr
    assert not any(tmp_path.iterdir())


def test_existing_directory_is_not_overwritten(tmp_path, run_cli):
    (tmp_path / "probefield-hardness").mkdir()
    result = run_cli("new-mode", "hardness", "--dir", str(tmp_path))
    assert result.code == 2 and "already exists" in result.stderr


def test_temperature_example_is_discovered_once_installed(tmp_path, run_cli):
    target = tmp_path / "installed"
    pip_install_target(REPO / "examples" / "temperature", target)
    env = {"PYTHONPATH": os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")])}
    modes = {m["id"]: m for m in run_cli("modes", "--json", env=env).json()}
    assert modes["temperature"]["distribution"] == "probefield-temperature"
    assert modes["temperature"]["needs"] == ["thermometer"]
