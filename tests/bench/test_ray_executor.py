"""The bench's cells as Ray tasks: the same records as the local executor, and records that
come back to the driver when its output folder is not visible where a task runs."""

from __future__ import annotations

import json
import sys

import pytest

from probefield.bench.executors import RECORD, _archive, _unpack, cell_task
from probefield.experiment.run_state import CURVE_CLOCKS

TINY = ["bench", "--scenes", "tiny-test", "--strategies", "entropy", "--seeds", "2",
        "--interactions", "1", "--geometry-s", "4", "--train-s", "0.2", "--no-force",
        "--baseline-on", ""]


def _cells(out) -> dict[str, dict]:
    """Each cell's scores, the curve's included, without its clocks (`wall_s`, and
    `robot_s`, which holds the wall seconds of training)."""
    keep = ("status", "interactions", "miou", "curve", "false_confidence", "heldout")
    cells = {}
    for path in sorted((out / "runs").glob("*/metrics.json")):
        metrics = {k: v for k, v in json.loads(path.read_text()).items() if k in keep}
        metrics["curve"] = [{k: v for k, v in point.items() if k not in CURVE_CLOCKS}
                            for point in metrics.get("curve", [])]
        cells[path.parent.name] = metrics
    return cells


@pytest.mark.slow  # about 4 minutes: .ci/run runs it on its own, with the ray extra
def test_a_bench_on_a_local_ray_gives_the_local_executors_records(run_cli, tmp_path):
    pytest.importorskip("ray")
    local = run_cli(*TINY, "--out", str(tmp_path / "local"), timeout=1500)
    assert local.code == 0, local.stderr
    on_ray = run_cli(*TINY, "--executor", "ray", "--out", str(tmp_path / "ray"), timeout=1500)
    assert on_ray.code == 0, on_ray.stderr
    cells = _cells(tmp_path / "ray")
    assert len(cells) == 2 and cells == _cells(tmp_path / "local")
    saved = json.loads((tmp_path / "ray" / "results.json").read_text())
    assert saved["environment"]["executor"] == "ray"
    assert set(saved["cells"]["placement"]) == set(cells)  # which node ran each cell
    again = run_cli(*TINY, "--executor", "ray", "--out", str(tmp_path / "ray"), timeout=1500)
    assert "2 of 2 cells reused" in again.stdout  # the same key, whichever executor


def test_without_ray_the_ray_executor_says_how_to_install_it(run_cli, tmp_path):
    blocked = tmp_path / "no-ray"
    blocked.mkdir()
    (blocked / "ray.py").write_text("raise ImportError('no ray here')\n")
    result = run_cli(*TINY, "--executor", "ray", "--out", str(tmp_path / "b"),
                     env={"PYTHONPATH": str(blocked)})
    assert result.code == 2 and 'pip install -e ".[ray]"' in result.stderr


WRITE = ("import pathlib, sys; p = pathlib.Path(sys.argv[1]); "
         "p.mkdir(parents=True, exist_ok=True); "
         "old = (p / 'log').read_text() if (p / 'log').exists() else ''; "
         "(p / 'log').write_text(old + 'ran\\n')")


def test_a_task_that_cannot_see_the_drivers_folder_sends_the_record_back(tmp_path):
    record = tmp_path / "out" / "runs" / "cell"
    command = [sys.executable, "-c", WRITE, RECORD]
    code, _, archive, _ = cell_task(command, str(record), str(tmp_path / "absent-marker"),
                                    None)
    assert code == 0 and archive is not None and not record.exists()  # ran elsewhere
    _unpack(archive, record)
    assert (record / "log").read_text() == "ran\n"
    # a cell being continued travels to the task and comes back with what it added
    code, _, archive, _ = cell_task(command, str(record), str(tmp_path / "absent-marker"),
                                    _archive(record))
    _unpack(archive, record)
    assert (record / "log").read_text() == "ran\nran\n"


def test_a_task_that_sees_the_drivers_folder_writes_there(tmp_path):
    marker = tmp_path / ".marker"
    marker.write_text("")
    record = tmp_path / "runs" / "cell"
    code, _, archive, _ = cell_task([sys.executable, "-c", WRITE, RECORD], str(record),
                                    str(marker), None)
    assert code == 0 and archive is None and (record / "log").read_text() == "ran\n"
