"""An `--out` folder the run cannot write to, or a disk without room, is a clear error
naming the folder and what to do, non-zero, before the scan; a disk that fills mid-run
leaves a consistent, resumable record.

Read-only and full disks are made for real where the test can: `chmod` for a user, and
for root (whom `chmod` does not stop) a read-only or small tmpfs in a private mount
namespace (`unshare`), which nothing outside the test process sees. Where neither works
the test says so and skips.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from collections import namedtuple
from pathlib import Path

import pytest

from probefield.cli.main import main
from probefield.record import run_record

FAST = ["--scene", "tiny-test", "--geometry-s", "4", "--train-s", "0.5", "--steps-per-second",
        "30", "--quiet"]
IS_ROOT = os.geteuid() == 0
Usage = namedtuple("Usage", "total used free")


def unshare_prefix() -> list[str] | None:
    """The command that runs a shell in a private mount namespace where it may mount a
    tmpfs, or None where this machine does not allow it."""
    if shutil.which("unshare") is None:
        return None
    prefix = ["unshare", "--mount", "--propagation", "private"]
    if not IS_ROOT:
        prefix.insert(1, "--map-root-user")
    try:
        probe = subprocess.run([*prefix, "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
                               capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return prefix if probe.returncode == 0 else None


UNSHARE = unshare_prefix()
needs_unshare = pytest.mark.skipif(
    UNSHARE is None, reason="this machine does not allow a private mount namespace "
    "(unshare --mount), in which the test mounts a read-only or small tmpfs")


def in_namespace(script: str, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PY": sys.executable}
    return subprocess.run([*UNSHARE, "sh", "-c", textwrap.dedent(script)], capture_output=True,
                          text=True, timeout=timeout, env=env)


def cli(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str]:
    """`probefield ARGS` in this process (main(), as the console script calls it)."""
    code = main(list(args))
    return code, capsys.readouterr().err


def assert_refused_before_the_scan(code: int, err: str, folder: Path, *todo: str) -> None:
    assert code == 2, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("probefield: error: "), err  # the CLI's error path, no traceback
    assert "Traceback" not in err
    assert str(folder) in line and any(t in line for t in todo), line


# -- read-only ------------------------------------------------------------------------------

@pytest.mark.skipif(IS_ROOT, reason="chmod does not stop root from writing; the read-only "
                    "tmpfs test below covers root")
def test_a_read_only_out_is_refused_before_the_scan(tmp_path, capsys):
    parent = tmp_path / "locked"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        code, err = cli(capsys, "run", *FAST, "--interactions", "1", "--out",
                        str(parent / "run"))
    finally:
        parent.chmod(0o755)
    assert_refused_before_the_scan(code, err, parent / "run", "write to")
    assert list(parent.iterdir()) == []


@needs_unshare
def test_a_read_only_filesystem_is_refused_before_the_scan(tmp_path):
    mount = tmp_path / "ro"
    mount.mkdir()
    done = in_namespace(f"""
        mount -t tmpfs -o ro,size=64m tmpfs {mount} || exit 90
        "$PY" -m probefield run {' '.join(FAST)} --interactions 1 --out {mount}/run
        echo "rc=$?" >&2
        ls -A {mount} >&2
    """)
    err = done.stderr
    assert "rc=2" in err, err
    refusal = next(line for line in err.splitlines() if line.startswith("probefield: error"))
    assert f"{mount}/run" in refusal and "Read-only file system" in refusal, refusal
    assert "write to" in refusal and "Traceback" not in err
    assert err.strip().endswith("rc=2"), "something was left on the read-only disk"


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    out.write_text("not a folder")
    code, err = cli(capsys, "run", *FAST, "--interactions", "1", "--out", str(out))
    assert_refused_before_the_scan(code, err, out, "another --out")
    assert out.read_text() == "not a folder"


# -- too little room ------------------------------------------------------------------------

def test_a_disk_without_room_is_refused_before_the_scan(tmp_path, capsys, monkeypatch):
    out = tmp_path / "deep" / "run"
    seen: list[Path] = []

    def full(path: str | Path) -> Usage:
        seen.append(Path(path))
        return Usage(10 * 2**30, 10 * 2**30 - 2**20, 2**20)  # 1 MiB left

    monkeypatch.setattr(run_record.shutil, "disk_usage", full)
    code, err = cli(capsys, "run", *FAST, "--interactions", "3", "--out", str(out))
    assert_refused_before_the_scan(code, err, out, "free some space")
    assert "1.0 MiB free" in err and f"{run_record.needed_bytes(3) / 2**20:.0f} MiB" in err
    assert seen == [tmp_path]  # the disk the folder would be made on
    assert not (tmp_path / "deep").exists()


@needs_unshare
def test_a_small_real_disk_is_refused_before_the_scan(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    done = in_namespace(f"""
        mount -t tmpfs -o size=4m tmpfs {mount} || exit 90
        "$PY" -m probefield run {' '.join(FAST)} --interactions 2 --out {mount}/run
        echo "rc=$?" >&2
        ls -A {mount} >&2
    """)
    err = done.stderr
    assert err.strip().endswith("rc=2"), err  # and the disk was left empty
    refusal = next(line for line in err.splitlines() if line.startswith("probefield: error"))
    assert f"{mount}/run" in refusal and "MiB free" in refusal, refusal


@pytest.mark.slow  # a run and its resume: the refusals above are the default suite's part
@needs_unshare
def test_a_disk_that_fills_mid_run_leaves_a_consistent_resumable_record(tmp_path):
    """Another process fills the disk after the first interaction: the run stops with the
    folder named, exit 1, every file of the record whole, and resumes once there is room."""
    mount, copy = tmp_path / "disk", tmp_path / "copy"
    mount.mkdir()
    done = in_namespace(f"""
        mount -t tmpfs -o size={run_record.needed_bytes(2) + 8 * 2**20} tmpfs {mount} || exit 90
        "$PY" -m probefield run {' '.join(FAST)} --interactions 2 --out {mount}/run &
        pid=$!
        while [ ! -s {mount}/run/interactions.jsonl ] && kill -0 $pid 2>/dev/null; do
            sleep 0.05
        done
        cat /dev/zero > {mount}/filler 2>/dev/null
        wait $pid
        echo "rc=$?" >&2
        ls -A {mount}/run {mount}/run/images {mount}/run/traces >&2
        mkdir -p {copy} && cp -a {mount}/run {copy}/stopped
        rm {mount}/filler
        "$PY" -m probefield run --resume {mount}/run --quiet
        echo "resumed=$?" >&2
        cp -a {mount}/run {copy}/resumed
    """)
    err = done.stderr
    assert "rc=1" in err, err
    stop = [line for line in err.splitlines() if line.startswith("probefield: error")]
    assert stop and f"{mount}/run" in stop[0] and "No space left on device" in stop[0], err
    assert "free some space" in stop[0] and "--resume" in stop[0]
    assert "another --out" not in stop[0]  # a record goes on in its own folder
    assert "Traceback" not in err

    stopped = copy / "stopped"
    assert not list(stopped.rglob(".*.tmp")), "a temporary file was left behind"
    lines = (stopped / "interactions.jsonl").read_text().splitlines(keepends=True)
    assert lines and all(line.endswith("\n") for line in lines)
    indices = [json.loads(line)["index"] for line in lines]
    assert indices == list(range(1, len(indices) + 1))
    metrics = json.loads((stopped / "metrics.json").read_text())  # whole, old or new
    assert metrics["interactions"] <= len(indices)

    assert "resumed=0" in err, err
    resumed = copy / "resumed"
    final = json.loads((resumed / "metrics.json").read_text())
    assert final["status"] == "finished" and final["interactions"] == 2
    again = [json.loads(line)["index"] for line in
             (resumed / "interactions.jsonl").read_text().splitlines()]
    assert again == [1, 2] and again[: len(indices)] == indices
