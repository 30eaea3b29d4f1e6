"""The real-robot backend: config validation (always) and franky against franky-sim (slow).

The franky-sim tests run the real `FrankaBackend` over the libfranka network protocol on a
loopback address, against a MuJoCo Franka whose state reports contact forces
(`franky_sim_server.py`). They skip where franky or franky-sim is not installed.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from probefield.robot.franka.config import RealConfigError, load_real_config

HERE = Path(__file__).parent
SERVER = HERE / "franky_sim_server.py"

VALID = """\
robot_host: 172.16.0.2
camera: {serial: "123456789", width: 640, height: 480}
hand_eye: {xyz: [0.05, 0.0, 0.04], quat_xyzw: [0.0, 0.0, 0.7071068, 0.7071068]}
table_height: 0.0
workspace: {min: [0.2, -0.5, -0.01], max: [0.8, 0.5, 0.7]}
limits: {max_contact_force: 20.0, relative_dynamics_factor: 0.1}
"""


def test_real_config_validates_and_names_file_and_field(tmp_path: Path) -> None:
    good = tmp_path / "real.yaml"
    good.write_text(VALID)
    config = load_real_config(good)
    assert config.limits.max_contact_force == 20.0
    hand_eye = config.hand_eye.as_matrix()
    assert np.allclose(hand_eye[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-6)  # 90 deg about z
    assert np.allclose(hand_eye[:3, 3], [0.05, 0.0, 0.04])
    assert config.workspace.contains([0.5, 0.0, 0.2])
    assert not config.workspace.contains([0.5, 0.0, 0.9])

    bad = tmp_path / "bad.yaml"
    bad.write_text(VALID.replace("max_contact_force: 20.0", "max_contact_force: -1"))
    with pytest.raises(RealConfigError, match=r"bad\.yaml: limits\.max_contact_force"):
        load_real_config(bad)
    bad.write_text(VALID + "robot_ip: 1.2.3.4\n")
    with pytest.raises(RealConfigError, match=r"bad\.yaml: robot_ip: Extra inputs"):
        load_real_config(bad)
    bad.write_text(VALID.replace("quat_xyzw: [0.0, 0.0, 0.7071068, 0.7071068]",
                                 "quat_xyzw: [0.0, 0.0, 1.0, 1.0]"))
    with pytest.raises(RealConfigError, match=r"bad\.yaml: hand_eye: .*unit quaternion"):
        load_real_config(bad)
    bad.write_text(VALID.replace("max: [0.8, 0.5, 0.7]", "max: [0.1, 0.5, 0.7]"))
    with pytest.raises(RealConfigError, match=r"bad\.yaml: workspace: .*below"):
        load_real_config(bad)
    with pytest.raises(RealConfigError, match=r"missing\.yaml: cannot read"):
        load_real_config(tmp_path / "missing.yaml")


# -- franky-sim ---------------------------------------------------------------------------


def _start_server() -> tuple[subprocess.Popen[str], str]:
    proc = subprocess.Popen([sys.executable, str(SERVER)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60.0
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith("READY "):
            return proc, line.split()[1]
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise RuntimeError("franky-sim server did not start")


@pytest.fixture(scope="module")
def sim_backend() -> Iterator[object]:
    franky = pytest.importorskip("franky")
    pytest.importorskip("franky_sim")
    import torch

    from probefield.motion.kinematics import ArmKinematics
    from probefield.robot.franka.backend import FrankaBackend
    from probefield.robot.franka.config import RealRobotConfig

    proc, host = _start_server()
    try:
        config = RealRobotConfig.model_validate({
            "robot_host": host, "realtime": "ignore", "table_height": 0.0,
            "workspace": {"min": [-0.2, -0.6, -0.05], "max": [0.9, 0.6, 1.2]},
            "limits": {"relative_dynamics_factor": 0.3, "max_speed_scale": 1.0},
        })
        backend = FrankaBackend(config, kinematics=ArmKinematics(dtype=torch.float64))
        assert isinstance(backend.robot, franky.Robot)
        yield backend
        backend.close()
    finally:
        proc.kill()
        proc.wait(10)


@pytest.mark.slow
def test_joint_scan_motion_reaches_each_waypoint(sim_backend) -> None:
    backend = sim_backend
    home = backend.joint_positions()
    scan = [home + np.array([0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            home + np.array([-0.25, 0.1, 0.0, 0.1, 0.0, 0.0, 0.0]), home]
    for goal in scan:
        backend.move_joints(goal, speed_scale=1.0)
        time.sleep(0.3)  # franky-sim's PD controller settles after the profile ends
        assert np.max(np.abs(backend.joint_positions() - goal)) < 0.02
    pose = backend.tool_pose("poke_tip")
    assert pose.rotation.shape == (3, 3)
    assert np.linalg.norm(backend.read_wrench()[:3]) < 1.0  # free space


@pytest.mark.slow
def test_guarded_move_stops_within_force_limit_on_block(sim_backend) -> None:
    from probefield_sdk import GuardedMove

    backend = sim_backend
    move = GuardedMove(direction=[0, 0, -1], distance=0.15, speed=0.01, max_force=8.0,
                       tool="poke_tip", stiffness=800.0)
    trace = backend.guarded_move(move)
    force = trace.force_against(move.direction)
    print(f"guarded move: {len(trace)} samples over {trace.t[-1]:.2f} s, stop "
          f"{trace.stop_reason}, final force {force[-1]:.2f} N, travel "
          f"{trace.travel(move.direction)[-1] * 1000:.1f} mm")
    assert trace.stop_reason == "force_limit"
    # Stopped on the first sample whose |F| reaches the limit (the stop is sign-free, like the
    # in-loop reaction), so it is the norm that crosses 8 N; the force along the press can be
    # a hair below it. First contact with the rigid block adds an impact transient of a few
    # newtons within one 5 ms sample (GuardedMove's docstring).
    magnitude = np.linalg.norm(trace.wrench[:, :3], axis=1)
    assert np.all(magnitude[:-1] < 8.0) and 8.0 <= magnitude[-1] < 8.0 + 6.0
    assert force[-1] > 0.95 * magnitude[-1]  # and almost all of it is along the press
    assert trace.wrench[-1, 2] > 0  # pressing down reads +z: the table pushes up
    travel = trace.travel(move.direction)
    assert 0.03 < travel[-1] < 0.1  # the hand meets the block ~70 mm down
    lag = (trace.commanded - trace.position) @ move.direction
    assert lag[-1] > 0.005  # the impedance gave way while pressing
    backend.move_joints(backend.joint_positions() + np.array([0, -0.1, 0, 0, 0, 0, 0]))


@pytest.mark.slow
def test_guarded_move_travel_limit_and_workspace_refusal(sim_backend) -> None:
    from probefield_sdk import GuardedMove, MotionFailed

    backend = sim_backend
    up = GuardedMove(direction=[0, 0, 1], distance=0.02, speed=0.02, max_force=8.0,
                     tool="poke_tip")
    trace = backend.guarded_move(up)
    assert trace.stop_reason == "travel_limit"
    assert 0.01 < trace.travel(up.direction)[-1] <= 0.025
    out = GuardedMove(direction=[1, 0, 0], distance=0.8, speed=0.02, max_force=8.0,
                      tool="poke_tip")
    before = backend.joint_positions()
    with pytest.raises(MotionFailed) as failure:
        backend.guarded_move(out)
    assert failure.value.reason == "workspace"
    assert np.allclose(backend.joint_positions(), before, atol=1e-3)
