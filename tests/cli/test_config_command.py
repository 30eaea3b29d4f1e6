"""`probefield config schema|validate`: one command for scenes, run configs and robot cells."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from probefield.cli.main import main

CELL = {"robot_host": "172.16.0.2", "table_height": 0.0,
        "workspace": {"min": [-0.1, -0.6, -0.01], "max": [1.0, 0.6, 1.0]}}
SCENE = {"name": "demo", "objects": [{
    "name": "a", "shape": {"kind": "box", "size": [0.1, 0.1, 0.1]},
    "pose": {"position": [0.5, 0.0, 0.05]}, "physics": {"mass_kg": 0.2}}]}


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize(("kind", "field"), [("scene", "objects"), ("run", "robot"),
                                             ("cell", "workspace")])
def test_the_schema_of_each_kind_is_printed_as_json(capsys, kind, field):
    assert main(["config", "schema", kind]) == 0
    assert field in json.loads(capsys.readouterr().out)["properties"]


def test_the_run_schema_offers_each_robot_and_a_cell_file_or_fields(capsys):
    main(["config", "schema", "run"])
    schema = json.loads(capsys.readouterr().out)
    franka = schema["$defs"]["FrankaRobotConfig"]["properties"]
    assert {"type": "string", "description": "path to a real.yaml"} in franka["cell"]["anyOf"]
    assert len(schema["properties"]["robot"]["oneOf"]) == 3


def test_validate_tells_the_kind_from_the_fields(tmp_path, capsys):
    files = {"scene": _write(tmp_path / "scene.yaml", SCENE),
             "cell": _write(tmp_path / "real.yaml", CELL),
             "run": _write(tmp_path / "run.yaml", {"robot": {"kind": "franka",
                                                             "cell": "real.yaml"}})}
    for kind, path in files.items():
        assert main(["config", "validate", str(path)]) == 0
        assert capsys.readouterr().out.strip() == f"{path}: ok ({kind})"
    assert main(["config", "validate", "tiny-test", "--kind", "scene"]) == 0  # a built-in


def test_validate_lists_every_problem_one_a_line_and_exits_2(tmp_path, capsys):
    run = _write(tmp_path / "run.yaml", {"interactions": -3, "scan": {"views": 4, "speed": 2},
                                         "robot": {"kind": "sim", "cell": "real.yaml"}})
    assert main(["config", "validate", str(run)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == [
        f"{run}: interactions: Input should be greater than or equal to 0",
        f"{run}: robot.cell: Extra inputs are not permitted",
        f"{run}: scan.speed: Extra inputs are not permitted",
    ]


def test_validate_of_a_run_config_checks_the_cell_it_names(tmp_path, capsys):
    cell = _write(tmp_path / "real.yaml", {**CELL, "limits": {"max_contact_force": -1},
                                           "robot_ip": "1.2.3.4"})
    run = _write(tmp_path / "run.yaml", {"robot": {"kind": "franka", "cell": "real.yaml"}})
    assert main(["config", "validate", str(run)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"{cell}: limits.max_contact_force: Input should be greater than 0",
        f"{cell}: robot_ip: Extra inputs are not permitted",
    ]


def test_validate_of_a_run_config_checks_what_a_run_would_before_recording(tmp_path, capsys):
    """A typo in a mode's settings is found by validate, not only by the run."""
    run = _write(tmp_path / "run.yaml", {"scene": "tiny-test", "modes": ["poke"],
                                         "mode_settings": {"poke": {"standof_m": 0.05}}})
    assert main(["config", "validate", str(run)]) == 2
    err = capsys.readouterr().err
    assert f"{run}: settings of mode 'poke': standof_m" in err


def test_the_kind_can_be_given_when_the_fields_would_mislead(tmp_path, capsys):
    cell = _write(tmp_path / "real.yaml", CELL)
    assert main(["config", "validate", str(cell), "--kind", "scene"]) == 2
    assert f"{cell}: objects: Field required" in capsys.readouterr().err


def test_scenes_schema_is_the_config_schema_of_a_scene(capsys):
    main(["scenes", "schema"])
    aliased = capsys.readouterr().out
    main(["config", "schema", "scene"])
    assert capsys.readouterr().out == aliased
