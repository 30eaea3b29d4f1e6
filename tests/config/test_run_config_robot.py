"""`robot:` in a run config: a typed choice, read once, old spellings and records still load,
and a third party's backend is one more kind built through the same registry."""

from __future__ import annotations

import shutil
import textwrap
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest
import yaml

from probefield import backends
from probefield.config import ConfigError
from probefield.experiment.robot_config import (
    FrankaRobotConfig,
    PluginRobotConfig,
    SimRobotConfig,
)
from probefield.experiment.run_config import RunConfigError, dump_run_config, load_run_config
from probefield.experiment.session import RunSession, SessionError
from probefield.robot_model.franka_parameters import READY_Q

OLD_RECORD = Path(__file__).parent / "data" / "record_config_a746286.yaml"
CELL = {"robot_host": "172.16.0.2", "table_height": 0.0,
        "workspace": {"min": [-0.1, -0.6, -0.01], "max": [1.0, 0.6, 1.0]}}


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_an_old_records_config_loads_and_resume_rewrites_it_in_todays_form(tmp_path):
    old = load_run_config(OLD_RECORD)
    assert isinstance(old.robot, SimRobotConfig) and old.seed == 3
    # it wrote the scan ring out (0.45 m, 0.5 m), which today defaults to the scene's ring,
    # its strategy, entropy, and its 2 s of training a label, the defaults then: the record
    # keeps the ring it was scanned from, the strategy it chose with and how it trained
    assert old == load_run_config(None, scene="tiny-test", interactions=2, seed=3,
                                  strategy="entropy",
                                  **{"scan.radius_m": 0.45, "scan.height_m": 0.5,
                                     "training.per_interaction_s": 2.0})
    record = tmp_path / "record"
    record.mkdir()
    shutil.copy(OLD_RECORD, record / "config.yaml")
    session = RunSession.prepare(resume=record)
    rewritten = yaml.safe_load((record / "config.yaml").read_text())
    assert rewritten["robot"] == {"kind": "sim", "ideal": False} and "franka" not in rewritten
    assert session.config == old


def test_a_dumped_config_loads_back_identically_for_every_robot(tmp_path):
    cell = _write(tmp_path / "real.yaml", {**CELL, "urdf": "arm.urdf"})
    configs = [
        load_run_config(None),
        load_run_config(None, robot="franka", franka=str(cell)),
        load_run_config(_write(tmp_path / "inline.yaml",
                               {"robot": {"kind": "franka", "cell": {**CELL, "urdf": "a.urdf"}}})),
        load_run_config(None, **{"robot": {"kind": "my-arm", "options": {"port": 3}}}),
    ]
    for config in configs:
        dumped = yaml.safe_load(dump_run_config(config))
        assert load_run_config(None, **dumped) == config, dumped
    # a cell read from a file is recorded as that file; its urdf is meant from its folder
    assert yaml.safe_load(dump_run_config(configs[1]))["robot"]["cell"] == str(cell.resolve())
    assert configs[1].robot.cell.urdf == (tmp_path / "arm.urdf").resolve()
    assert configs[2].robot.cell.urdf == (tmp_path / "a.urdf").resolve()


def test_the_robot_flag_picks_the_kind_and_another_kind_drops_the_cell(tmp_path):
    run = _write(tmp_path / "run.yaml", {"robot": {"kind": "franka", "cell": CELL}})
    assert isinstance(load_run_config(run).robot, FrankaRobotConfig)
    assert isinstance(load_run_config(run, robot="franka").robot, FrankaRobotConfig)
    assert isinstance(load_run_config(run, **{"robot.kind": "sim"}).robot, SimRobotConfig)
    # the older spelling, a sim run whose file also names a cell: ignored, as it was
    old = _write(tmp_path / "old.yaml", {"robot": "sim", "franka": "real.yaml"})
    assert isinstance(load_run_config(old).robot, SimRobotConfig)


def test_a_scene_or_cell_given_as_the_run_config_says_how_to_pass_it(tmp_path):
    scene = _write(tmp_path / "scene.yaml", {"name": "s", "objects": []})
    with pytest.raises(RunConfigError, match=r"scene\.yaml: a scene file .* --scene"):
        load_run_config(scene)
    cell = _write(tmp_path / "real.yaml", CELL)
    with pytest.raises(RunConfigError, match=r"real\.yaml: a robot cell .* --robot franka"):
        load_run_config(cell)
    assert load_run_config(cell, robot="franka").robot.cell.robot_host == "172.16.0.2"


def test_the_cell_is_read_once_when_the_run_config_is_loaded(tmp_path):
    cell = _write(tmp_path / "real.yaml", CELL)
    config = load_run_config(_write(tmp_path / "run.yaml",
                                    {"robot": {"kind": "franka", "cell": "real.yaml"}}))
    cell.unlink()  # describing it, planning in it and naming the record need no file
    session = RunSession(config, None, resume=False)
    assert session.describe().startswith(f"real cell {cell.resolve()}, ")
    assert session.confirms_first_motion
    scene = config.robot.planning_scene(config.scene).scene
    assert scene.name == "franka" and scene.objects == []
    assert scene.robot.workspace_high == (1.0, 0.6, 1.0)
    with pytest.raises(ConfigError, match=r"real\.yaml: cannot read"):
        load_run_config(tmp_path / "run.yaml")


class _Arm:
    """Enough of a backend for planning the scan (joints, tools, the packaged URDF)."""

    tool_frames = ("poke_tip",)
    urdf = None

    def joint_positions(self) -> np.ndarray:
        return np.asarray(READY_Q, float)

    def close(self) -> None:
        self.closed = True


def test_a_registered_backend_kind_is_built_from_its_robot_section():
    built: list[tuple[object, backends.BackendInputs]] = []

    def make_arm(robot: object, inputs: backends.BackendInputs) -> _Arm:
        built.append((robot, inputs))
        return _Arm()

    backends.register_backend("test-arm", make_arm)
    try:
        session = RunSession.for_dry_run(overrides={
            "scene": "tiny-test", "robot": {"kind": "test-arm", "options": {"port": 7}},
            "scan.views": 2})
        assert isinstance(session.config.robot, PluginRobotConfig)
        assert session.confirms_first_motion  # unknown hardware asks by default
        plan = session.dry_run()
        robot, inputs = built[0]
        assert robot.options == {"port": 7} and inputs.sensing is False
        assert inputs.scene.scene.name == "tiny-test" and plan.robot == "test-arm"
        with pytest.raises(ValueError, match="already registered"):
            backends.register_backend("test-arm", lambda robot, inputs: _Arm())
    finally:
        backends.unregister_backend("test-arm")
    with pytest.raises(SessionError, match=r"unknown robot kind 'test-arm'; known: .*franka"):
        session.dry_run()


def test_an_entry_point_adds_a_backend_kind_without_an_import(tmp_path, monkeypatch):
    (tmp_path / "their_arm.py").write_text(textwrap.dedent("""
        def make(robot, inputs):
            return ("their arm", robot.options)
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    found = [EntryPoint("their-arm", "their_arm:make", backends.ENTRY_POINT_GROUP),
             EntryPoint("broken-arm", "no_such_module:make", backends.ENTRY_POINT_GROUP)]
    monkeypatch.setattr(backends, "entry_points", lambda group: [
        ep for ep in found if ep.group == group])
    try:
        assert {"their-arm", "broken-arm", "sim", "franka"} <= set(backends.backend_kinds())
        robot = PluginRobotConfig(kind="their-arm", options={"a": 1})
        assert backends.build_backend(robot, None) == ("their arm", {"a": 1})
        with pytest.raises(backends.UnknownBackend, match=r"no_such_module:make failed"):
            backends.factory_for("broken-arm")
    finally:
        backends.unregister_backend("their-arm")


def test_set_overrides_any_field_with_a_yaml_value_and_null_clears_it(tmp_path) -> None:
    """`probefield run --set KEY=VALUE`: any dotted field, after the other options."""
    from probefield.cli.main import build_parser
    from probefield.cli.run_cmd import _overrides

    file = tmp_path / "run.yaml"
    file.write_text("selection: {confident_below: 0.2}\n")
    args = build_parser().parse_args(
        ["run", "--config", str(file), "--train-s", "1.0", "--set", "selection.views=all",
         "--set", "training.per_interaction_s=2.5", "--set", "selection.confident_below=null"])
    config = load_run_config(args.config, **_overrides(args))
    assert config.selection.views == "all"
    assert config.training.per_interaction_s == 2.5  # --set wins over --train-s
    assert config.selection.confident_below is None  # null clears the file's 0.2
    assert load_run_config(file).selection.confident_below == 0.2


def test_a_bad_set_names_the_field_or_the_form(run_cli) -> None:
    bad = run_cli("run", "--set", "selection.nope=1", "--dry-run")
    assert bad.code == 2 and "selection.nope" in bad.stderr
    bad = run_cli("run", "--set", "interactions", "--dry-run")
    assert bad.code == 2 and "KEY=VALUE" in bad.stderr


def test_sim_ideal_on_the_command_line_builds_the_ideal_simulator(tmp_path):
    """`--sim-ideal` (robot.ideal) reaches the backend: its sensors see their axis alone;
    a plain run gets the honest models; a real arm has no such field."""
    from probefield.cli.main import build_parser
    from probefield.cli.run_cmd import _overrides

    args = build_parser().parse_args(["run", "--scene", "tiny-test", "--sim-ideal"])
    ideal = load_run_config(None, **_overrides(args))
    assert ideal.robot == SimRobotConfig(ideal=True)
    plain = load_run_config(None, **_overrides(build_parser().parse_args(["run"])))
    assert plain.robot.ideal is False
    assert "ideal: true" in dump_run_config(ideal)
    with pytest.raises(RunConfigError, match="ideal"):
        load_run_config(None, **{"robot.kind": "franka", "robot.cell": CELL,
                                 "robot.ideal": True})
