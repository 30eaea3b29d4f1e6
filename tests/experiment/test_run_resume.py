"""Killing or interrupting a run loses at most the interaction in progress; --resume goes on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from probefield.record.run_record import RunRecord

FAST = ["--scene", "tiny-test", "--geometry-s", "8", "--train-s", "0.5", "--steps-per-second", "30",
        "--quiet"]


def start(out: Path, interactions: int) -> subprocess.Popen:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    # a shell's background job starts with SIGINT ignored, and children inherit that; the
    # run under test must get Ctrl-C as a terminal would deliver it
    return subprocess.Popen(
        [sys.executable, "-m", "probefield", "run", *FAST, "--interactions", str(interactions),
         "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def wait_for_lines(out: Path, count: int, process: subprocess.Popen, timeout: float = 180) -> None:
    deadline = time.monotonic() + timeout
    path = out / "interactions.jsonl"
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().count("\n") >= count:
            return
        if process.poll() is not None:
            pytest.fail(f"run ended early: {process.communicate()}")
        time.sleep(0.05)
    process.kill()
    pytest.fail("no interaction was recorded in time")


def resume(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "probefield", "run", "--resume", str(out),
                           "--quiet", *extra], capture_output=True, text=True, timeout=300)


def test_a_killed_run_resumes_from_its_record(tmp_path):
    out = tmp_path / "run"
    process = start(out, interactions=3)
    wait_for_lines(out, 1, process)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    kept = RunRecord.open(out).interactions()
    assert kept, "the finished interaction was lost"
    with open(out / "interactions.jsonl", "a") as fh:  # what a kill mid-write leaves
        fh.write('{"index": 99, "mode": "po')

    done = resume(out)
    assert done.returncode == 0, done.stderr
    entries = RunRecord.open(out).interactions()
    assert [e.index for e in entries] == [1, 2, 3]
    assert entries[: len(kept)] == kept  # nothing recorded before the kill changed
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "finished" and metrics["interactions"] == 3
    assert [p["interactions"] for p in metrics["curve"]][-3:] == [1, 2, 3]


@pytest.mark.slow  # about 55 s: .ci/run runs it after the default suite
def test_ctrl_c_leaves_a_complete_resumable_record(tmp_path):
    out = tmp_path / "run"
    process = start(out, interactions=3)
    wait_for_lines(out, 1, process)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "--resume" in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    lines = RunRecord.open(out).interactions()
    assert metrics["status"] == "interrupted"
    assert metrics["interactions"] == len(lines) >= 1

    more = resume(out, "--interactions", "4")
    assert more.returncode == 0, more.stderr
    assert [e.index for e in RunRecord.open(out).interactions()] == [1, 2, 3, 4]
    # time per phase covers both sessions, as wall_s does, and so does the robot's time
    after = json.loads((out / "metrics.json").read_text())
    assert all(after["phase_s"][k] >= v for k, v in metrics["phase_s"].items())
    assert after["phase_s"]["train"] > metrics["phase_s"]["train"]
    assert after["wall_s"] > metrics["wall_s"]
    assert after["motion_s"] > metrics["motion_s"] and after["robot_s"] > metrics["robot_s"]
    robot = [p["robot_s"] for p in after["curve"]]
    assert robot == sorted(robot)


def test_resume_refuses_to_change_what_the_record_was_made_with(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_text("scene: tiny-test\ninteractions: 2\n")
    refused = resume(out, "--scene", "rigidity-mix")
    assert refused.returncode == 2
    assert "--scene" in refused.stderr or "scene" in refused.stderr
    not_a_record = resume(tmp_path / "elsewhere")
    assert not_a_record.returncode == 2 and "not a run record" in not_a_record.stderr


class Died(BaseException):
    """The process dying at this point (not an error the loop may catch and record)."""


def test_a_death_in_the_record_write_leaves_no_line_without_its_files(tmp_path, monkeypatch):
    """Interaction 2 dies while its image is written: the record must not hold its line
    (a line whose image never came would stay a hole after --resume). The resume redoes
    it, clears what the cut-off writes left, and the montage shows every interaction,
    the first session's too."""
    import cv2
    from small_runs import small_run

    from probefield.experiment.session import RunSession
    from probefield.record.run_outputs import ImageStrips

    out = tmp_path / "run"
    write = ImageStrips.write

    def dies_on_the_second(self, name, *args, **kwargs):
        if name == "0002":
            raise Died
        return write(self, name, *args, **kwargs)

    monkeypatch.setattr(ImageStrips, "write", dies_on_the_second)
    # 5 s of geometry: at 4 s this scene's field, that young, lost its surface after the
    # first label on one commit's path (every pixel failed the poke rule, the run stopped
    # after one interaction), which is not what this test is about
    with pytest.raises(Died):
        small_run(out, interactions=2, **{"scan.geometry_s": 5.0})
    assert [e.index for e in RunRecord.open(out).interactions()] == [1]
    assert (out / "images" / "0001.png").exists()
    monkeypatch.setattr(ImageStrips, "write", write)
    (out / ".metrics.json.x1y2.tmp").write_text('{"status": "runn')  # a write cut off
    (out / "images" / ".0002.png.z3.tmp").write_bytes(b"\x89PNG")

    metrics = RunSession.prepare(resume=out).run()
    assert metrics["status"] == "finished"
    assert [e.index for e in RunRecord.open(out).interactions()] == [1, 2]
    assert not list(out.rglob(".*.tmp"))
    montage = cv2.imread(str(out / "montage.png"))
    for i in (1, 2):
        strip = cv2.imread(str(out / "images" / f"{i:04d}.png"))
        h, w = strip.shape[0], strip.shape[1] // 5
        prediction = strip[:, 2 * w : 3 * w]
        assert np.array_equal(montage[h : 2 * h, (i - 1) * w : i * w], prediction), i
