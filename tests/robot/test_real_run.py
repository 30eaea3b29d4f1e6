"""`probefield run --robot franka`: the wiring (always) and a real run against franky-sim (slow).

The slow test drives the whole loop (scan, two pokes, record) through the real
`FrankaBackend` over the libfranka protocol, against `franky_sim_server.py --cell`: a MuJoCo
FR3 carrying probefield's probe tool, a block on the table, and a wrist camera rendered from
the server's own model (`franky_sim_camera.py`, the RealSense's stand-in). It skips where
franky or franky-sim is not installed.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from probefield.cli import run_cmd
from probefield.cli.main import main
from probefield.experiment.session import RunSession

HERE = Path(__file__).parent
SERVER = HERE / "franky_sim_server.py"

CELL = {
    "robot_host": "172.16.0.2",
    "table_height": 0.0,
    "table_center": [0.5, 0.0],
    "workspace": {"min": [-0.1, -0.6, -0.01], "max": [1.0, 0.6, 1.0]},
}


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# -- the wiring, without a robot ------------------------------------------------------------


def test_franka_without_a_cell_is_refused_with_how_to_give_one(tmp_path, capsys) -> None:
    assert main(["run", "--robot", "franka", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "--robot-config real.yaml" in err and "robot: {kind: franka, cell: real.yaml}" in err
    assert not (tmp_path / "r").exists()


def test_a_bad_cell_names_its_file_and_field_and_exits_2(tmp_path, capsys) -> None:
    bad = _write(tmp_path / "real.yaml", {**CELL, "limits": {"max_contact_force": -1}})
    code = main(["run", "--robot", "franka", "--robot-config", str(bad),
                 "--out", str(tmp_path / "r1")])
    assert code == 2
    assert f"{bad}: limits.max_contact_force: Input should be greater than 0" in (
        capsys.readouterr().err)
    # the same cell inline in a run config: the run config file and the YAML path in it
    run = _write(tmp_path / "run.yaml", {"robot": {"kind": "franka",
                                                   "cell": {**CELL, "robot_ip": "1.2.3.4"}}})
    assert main(["run", "--config", str(run), "--out", str(tmp_path / "r2")]) == 2
    assert f"{run}: robot.cell.robot_ip: Extra inputs are not permitted" in (
        capsys.readouterr().err)
    # and in the older spelling (top-level `franka:`), named in today's (`robot.cell`)
    old = _write(tmp_path / "old.yaml", {"robot": "franka",
                                         "franka": {**CELL, "robot_ip": "1.2.3.4"}})
    assert main(["run", "--config", str(old), "--out", str(tmp_path / "r3")]) == 2
    assert f"{old}: robot.cell.robot_ip: Extra inputs are not permitted" in (
        capsys.readouterr().err)
    assert not any((tmp_path / r).exists() for r in ("r1", "r2", "r3"))


def test_the_cell_file_itself_may_be_given_as_the_config(tmp_path, capsys) -> None:
    """`probefield run --robot franka --config real.yaml`, the issue's form."""
    bad = _write(tmp_path / "real.yaml", {**CELL, "limits": {"max_contact_force": -1}})
    code = main(["run", "--robot", "franka", "--config", str(bad),
                 "--out", str(tmp_path / "r")])
    assert code == 2  # read as the cell: its own file and field are named
    assert f"{bad}: limits.max_contact_force: Input should be greater than 0" in (
        capsys.readouterr().err)
    good = _write(tmp_path / "good.yaml", CELL)
    session = RunSession.prepare(config_file=good, overrides={"robot": "franka"},
                                 out=tmp_path / "r2")
    assert session.config.robot.cell_file == good.resolve()
    assert session.config.robot.kind == "franka" and session.config.modes == ["poke"]
    assert session.config.robot.cell.workspace.max == (1.0, 0.6, 1.0)


def test_a_relative_cell_path_is_taken_from_the_run_config_and_recorded_absolute(
        tmp_path) -> None:
    from probefield.experiment.run_config import dump_run_config, load_run_config

    (tmp_path / "lab").mkdir()
    cell_file = _write(tmp_path / "lab" / "real.yaml", {**CELL, "table_size": [0.8, 0.6]})
    for spelling in ({"robot": {"kind": "franka", "cell": "real.yaml"}},
                     {"robot": "franka", "franka": "real.yaml"}):  # today's and the older
        run = _write(tmp_path / "lab" / "run.yaml", spelling)
        config = load_run_config(run)
        assert config.robot.cell_file == cell_file.resolve()
        recorded = yaml.safe_load(dump_run_config(config))
        assert recorded["robot"] == {"kind": "franka", "cell": str(cell_file.resolve())}
        assert load_run_config(None, **recorded) == config
        scene = config.robot.planning_scene(config.scene).scene
        assert scene.objects == [] and scene.table.size == (0.8, 0.6)
        assert scene.robot.workspace_low == (-0.1, -0.6, -0.01)


def test_the_first_motion_is_not_confirmed_without_a_terminal(monkeypatch, capsys) -> None:
    from probefield.experiment.scan_plan import MotionPlan, PlannedTransfer

    q = np.zeros(7)
    plan = MotionPlan("franka", q, [PlannedTransfer(0, q, np.array([0.5, 0.0, 0.5]), [q])],
                      ("poke_tip",), 1)
    monkeypatch.setattr(sys, "stdin", io.StringIO("y\n"))  # piped: not a terminal
    assert run_cmd.ask_before_moving(plan) is False
    out = capsys.readouterr()
    assert "view 0" in out.out and "--yes" in out.err

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(sys, "stdin", Terminal("y\n"))
    assert run_cmd.ask_before_moving(plan) is True
    monkeypatch.setattr(sys, "stdin", Terminal("\n"))  # the default is no
    assert run_cmd.ask_before_moving(plan) is False


def test_the_plan_names_the_overhead_view_apart_from_the_ring() -> None:
    from probefield.experiment.scan_plan import MotionPlan, PlannedTransfer

    q = np.zeros(7)
    ring = [PlannedTransfer(i, q, np.array([0.5, 0.0, 0.5]), [q]) for i in range(2)]
    above = PlannedTransfer(2, q, np.array([0.5, 0.0, 0.65]), [], "joint limits")
    text = run_cmd.format_plan(MotionPlan("franka", q, [*ring, above], ("poke_tip",), 4,
                                          overhead=True))
    assert "2 of 4 ring views and the overhead view" in text
    assert "view 1:" in text and "overhead view:" in text and "view 2:" not in text
    assert "REFUSED, skipped: joint limits" in text


# -- a real run against franky-sim -----------------------------------------------------------


def _start_cell() -> tuple[subprocess.Popen[str], str, int, str]:
    proc = subprocess.Popen([sys.executable, str(SERVER), "--cell"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout is not None
    deadline = time.monotonic() + 90.0
    port, key = 0, ""
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith("CAMERA "):
            _, port_text, key = line.split()
            port = int(port_text)
        elif line.startswith("READY "):
            return proc, line.split()[1], port, key
        elif not line and proc.poll() is not None:
            break
    proc.kill()
    raise RuntimeError("franky-sim cell server did not start")


def _hand_eye() -> list[list[float]]:
    """camera -> flange of the URDF: where the server mounts its camera on the hand."""
    from probefield.motion.kinematics import ArmKinematics

    k = ArmKinematics()
    t = k.link_transforms_numpy(np.zeros(7))
    flange, camera = t[k.frame_index["flange"], 0], t[k.frame_index["wrist_camera"], 0]
    return (np.linalg.inv(flange) @ camera).round(9).tolist()


@pytest.mark.slow
def test_real_run_scans_and_pokes_twice_through_franky(tmp_path, capsys) -> None:
    pytest.importorskip("franky")
    pytest.importorskip("franky_sim")
    sys.path.insert(0, str(HERE))  # the camera driver real.yaml names
    proc, host, port, key = _start_cell()
    try:
        cell = _write(tmp_path / "real.yaml", {
            **CELL, "robot_host": host, "realtime": "ignore",
            "camera": {"driver": "franky_sim_camera:FrankySimCamera",
                       "options": {"port": port, "authkey": key}},
            "hand_eye": {"matrix": _hand_eye()},
            "limits": {"relative_dynamics_factor": 1.0, "max_speed_scale": 1.0},
        })
        run = _write(tmp_path / "run.yaml", {
            "robot": {"kind": "franka", "cell": cell.name}, "modes": ["poke"],
            "interactions": 2,
            # the poke's own defaults (10 mm/s, stop at 15 N), as a first run on the arm
            "scan": {"views": 4, "geometry_s": 10.0},
            # counted in optimiser steps: a busy CI machine fits the scan as well as an
            # idle one (in seconds, CI once fitted too little geometry to find a target)
            "training": {"per_interaction_s": 1.0, "background": False,
                         "steps_per_second": 30.0},
            "threads": 1, "images": False,
        })  # the 1 kHz simulator needs a core of its own (a real arm brings its own)
        started = time.perf_counter()
        assert main(["run", "--config", str(run), "--dry-run"]) == 0
        dry = capsys.readouterr().out
        print(dry)
        assert "checked transfer" in dry and "nothing moved" in dry
        out = tmp_path / "record"
        code = main(["run", "--config", str(run), "--yes", "--out", str(out)])
        wall = time.perf_counter() - started
        printed = capsys.readouterr().out
        print(printed)
        print(f"dry run + run: {wall:.0f} s")
        assert code == 0, printed
    finally:
        proc.kill()
        proc.wait(10)
        sys.path.remove(str(HERE))
    lines = (out / "interactions.jsonl").read_text().splitlines()
    assert len(lines) == 2
    for entry in map(json.loads, lines):
        assert entry["success"], entry["message"]
        detail = entry["label"]["detail"]
        print(f"poke {entry['index']} at {np.round(entry['point'], 3).tolist()}: "
              f"{entry['label']['name']} ({entry['label']['confidence']:.2f}), slope "
              f"{detail['slope_n_per_m']:.0f} N/m, peak {detail['peak_force_n']:.1f} N, "
              f"{detail['n_contact']} contact samples, stop {detail['stop_reason']}")
        assert entry["label"]["name"] in ("rigid", "soft")
        assert detail["n_contact"] > 0 and detail["peak_force_n"] > 1.0  # it touched
        assert (out / entry["trace_file"]).exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "finished" and metrics["successes"] == 2
    assert metrics["scene"] == "franka" and "miou" not in metrics  # no ground truth
    assert (out / "checkpoint.pt").exists()


def test_a_lost_robot_stops_the_run_with_its_record_resumable(tmp_path, monkeypatch,
                                                              capsys) -> None:
    """Once the robot stops answering (here: the simulator's guarded move raising what
    FrankaBackend raises on a network error) the run ends at once with exit 1, keeps the
    finished interaction and says how to resume; the lost one is not recorded as failed."""
    from probefield.robot.backend import RobotUnavailable
    from probefield.sim.sim_robot import SimRobot

    out = tmp_path / "record"
    original = SimRobot.guarded_move

    def pulled_cable_after_the_first_interaction(self, move):
        done = out / "interactions.jsonl"
        if done.exists() and done.read_text().strip():
            raise RobotUnavailable("guarded move: lost the connection to the robot (test)")
        return original(self, move)

    monkeypatch.setattr(SimRobot, "guarded_move", pulled_cable_after_the_first_interaction)
    run = _write(tmp_path / "run.yaml", {
        "scene": "tiny-test", "modes": ["poke"], "interactions": 3, "images": False,
        "scan": {"views": 4, "geometry_s": 4.0},
        "training": {"per_interaction_s": 0.3, "steps_per_second": 30.0}})
    code = main(["run", "--config", str(run), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "lost the connection" in err and f"--resume {out}" in err
    assert "Traceback" not in err
    assert len((out / "interactions.jsonl").read_text().splitlines()) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "robot_lost" and "lost the connection" in metrics["error"]
    assert (out / "checkpoint.pt").exists()
