"""`probefield bench` on a tiny grid: cells run as records, a table, targets, files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from probefield.bench.grid import Cell
from probefield.bench.summary import at, table_rows, targets


def _runs_writing_to(folder: Path) -> list[int]:
    """Pids of live processes whose command line names `folder` (Linux /proc)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and os.fsencode(folder) in (proc / "cmdline").read_bytes():
                pids.append(int(proc.name))
        except OSError:
            continue
    return pids


def _kill_while_second_cell_runs(command: list[str], out: Path, log: Path) -> None:
    """Start the bench (one cell at a time), SIGKILL its driver once its first cell has
    finished and the second cell's run is going."""
    first = out / "runs" / "tiny-test-entropy-s0" / "metrics.json"
    second = out / "runs" / "tiny-test-random-s0"
    with log.open("w") as printed:
        driver = subprocess.Popen([sys.executable, "-m", "probefield", *command],
                                  stdout=printed, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and driver.poll() is None:
        if first.exists() and _runs_writing_to(second):
            break
        time.sleep(0.2)
    assert driver.poll() is None, "the bench ended before it could be killed"
    assert _runs_writing_to(second), "the second cell's run never started"
    driver.kill()
    driver.wait()


@pytest.mark.slow  # about 60 s: .ci/run runs it with the Ray test
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="dying with the driver is "
                    "done on Linux (PR_SET_PDEATHSIG)")
def test_bench_runs_a_tiny_grid_and_writes_its_results(run_cli, tmp_path):
    """Killed after its first cell, the bench's rerun reads that cell back, finishes the
    other (its run died with the driver), and writes the table, results and plots."""
    out = tmp_path / "bench"
    command = ["bench", "--scenes", "tiny-test", "--strategies", "entropy,random", "--seeds",
               "1", "--interactions", "2", "--geometry-s", "6", "--train-s", "0.5",
               "--no-force", "--baseline-on", "", "--out", str(out)]
    _kill_while_second_cell_runs(command, out, tmp_path / "driver.out")
    printed = (tmp_path / "driver.out").read_text()
    assert "[1/2 done, " in printed, printed  # progress per finished cell
    done = out / "runs" / "tiny-test-entropy-s0" / "metrics.json"
    assert json.loads(done.read_text())["status"] == "finished"
    stamp = done.stat().st_mtime_ns
    for _ in range(50):  # the second cell's run goes with the driver, not on as an orphan
        if not _runs_writing_to(out):
            break
        time.sleep(0.2)
    assert not _runs_writing_to(out)
    result = run_cli(*command, timeout=600)
    assert result.code == 0, result.stderr
    assert "1 of 2 cells reused" in result.stdout
    assert done.stat().st_mtime_ns == stamp  # the finished cell is read back, not rerun
    assert "| tiny-test | poke | entropy |" in result.stdout
    assert "entropy above random at" not in result.stdout  # only 2 interactions were run
    for cell in ("tiny-test-entropy-s0", "tiny-test-random-s0"):
        metrics = json.loads((out / "runs" / cell / "metrics.json").read_text())
        assert metrics["status"] == "finished" and metrics["interactions"] == 2
    saved = json.loads((out / "results.json").read_text())
    assert {r["strategy"] for r in saved["rows"]} == {"entropy", "random"}
    assert (out / "results.md").read_text().startswith("# Bench results")
    assert (out / "curves-tiny-test.png").stat().st_size > 1000
    # the report is rendered from results.json alone, the same as results.md
    report = run_cli("bench", "report", str(out), "--markdown", "--plots", str(tmp_path / "p"))
    assert report.code == 0, report.stderr
    assert report.stdout.strip() == (out / "results.md").read_text().strip()
    assert (tmp_path / "p" / "curves-tiny-test.png").read_bytes() == (
        out / "curves-tiny-test.png").read_bytes()
    assert saved["environment"]["code"]["probefield"]["version"]
    assert len(saved["runs"]["tiny-test-entropy-s0"]["metrics"]["curve"]) == 3

    finished = out / "runs" / "tiny-test-random-s0" / "metrics.json"
    stamp = finished.stat().st_mtime_ns
    again = run_cli(*command)
    assert again.code == 0
    assert finished.stat().st_mtime_ns == stamp  # finished cells are read back, not rerun
    assert "2 of 2 cells reused" in again.stdout


def test_a_cell_made_by_another_config_is_rerun_not_reused(run_cli, tmp_path):
    """Reusing an output folder after a change must not report the old results: the cell
    whose config changed runs again, and its old record is kept aside, not deleted."""
    from probefield.bench.cell_key import write_key
    from probefield.bench.grid import keyed

    out = tmp_path / "bench"
    options = ["--geometry-s", "4", "--train-s", "0.3"]
    cell = Cell("tiny-test", "entropy", 0, "poke")
    # a finished record of the same cell made with training.per_interaction_s 0.3
    _, key, inputs = keyed(cell, 1, 1, [*options, "--steps-per-second", "30"])  # as the bench
    record = out / "runs" / cell.name
    record.mkdir(parents=True)
    old = {"status": "finished", "interactions": 1, "miou": 0.123, "marker": "old"}
    (record / "metrics.json").write_text(json.dumps(old))
    (record / "config.yaml").write_text("training: {per_interaction_s: 0.3}\n")
    write_key(out, cell.name, key, inputs)
    same = ["bench", "--scenes", "tiny-test", "--strategies", "entropy", "--seeds", "1",
            "--interactions", "1", *options, "--no-force", "--baseline-on", "", "--out",
            str(out)]
    reused = run_cli(*same)
    assert reused.code == 0 and "1 of 1 cells reused" in reused.stdout
    changed = [a if a != "0.3" else "0.4" for a in same]  # training.per_interaction_s
    again = run_cli(*changed, timeout=600)
    assert again.code == 0, again.stderr
    assert "0 of 1 cells reused" in again.stdout and "moved to stale/" in again.stdout
    assert "per_interaction_s: 0.4" in (record / "config.yaml").read_text()
    assert json.loads((record / "metrics.json").read_text())["miou"] != 0.123
    kept = out / "stale" / cell.name
    assert json.loads((kept / "metrics.json").read_text()) == old

def test_a_failed_cell_is_reported_and_the_others_still_run(tmp_path):
    from probefield.bench.cell_key import write_key
    from probefield.bench.grid import FAILED, keyed, run_cells

    bad, good = Cell("tiny-test", "entropy", 1, "no-such-mode"), Cell("tiny-test", "entropy",
                                                                        0, "poke")
    extra = ["--geometry-s", "4", "--train-s", "0.2"]
    _, key, inputs = keyed(good, 1, 1, extra)  # the good cell: a finished record to read
    (tmp_path / "runs" / good.name).mkdir(parents=True)
    (tmp_path / "runs" / good.name / "metrics.json").write_text(
        json.dumps({"status": "finished", "interactions": 1, "miou": 0.5}))
    write_key(tmp_path, good.name, key, inputs)
    results = run_cells([bad, good], tmp_path, interactions=1, workers=1, extra=extra)
    assert results[bad]["status"] == FAILED and "no-such-mode" in results[bad]["error"]
    assert results[good]["status"] == "finished"  # the bench went on after the failure


@pytest.mark.slow  # two cells (about 100 s): .ci/run runs it with the Ray test
def test_a_sweep_multiplies_the_grid_and_the_table_shows_the_swept_field(run_cli, tmp_path):
    out = tmp_path / "bench"
    result = run_cli("bench", "--scenes", "tiny-test", "--strategies", "entropy", "--seeds",
                     "1", "--interactions", "1", "--geometry-s", "4", "--set",
                     "training.per_interaction_s=0.2,0.3", "--no-force", "--baseline-on", "",
                     "--out", str(out), timeout=600)
    assert result.code == 0, result.stderr
    assert "| scene | mode | strategy | training.per_interaction_s | seeds |" in result.stdout
    for value in ("0.2", "0.3"):
        assert f"| tiny-test | poke | entropy | {value} | 1 |" in result.stdout
        config = out / "runs" / f"tiny-test-entropy-s0-training.per_interaction_s={value}"
        assert f"per_interaction_s: {value}" in (config / "config.yaml").read_text()
    report = run_cli("bench", "report", str(out))
    assert "| tiny-test | poke | entropy | 0.3 | 1 |" in report.stdout


def test_a_sweep_of_an_invalid_value_is_refused_before_any_cell_runs(run_cli, tmp_path):
    bad = run_cli("bench", "--scenes", "tiny-test", "--set", "scan.views=4,many",
                  "--no-force", "--out", str(tmp_path / "b"))
    assert bad.code == 2 and "scan.views=many" in bad.stderr
    assert not (tmp_path / "b" / "runs").exists()


def test_a_report_of_a_folder_without_results_says_so(run_cli, tmp_path):
    missing = run_cli("bench", "report", str(tmp_path))
    assert missing.code == 2 and "no bench results there" in missing.stderr


def test_unknown_scene_or_strategy_exits_2(run_cli, tmp_path):
    bad = run_cli("bench", "--scenes", "nowhere", "--out", str(tmp_path))
    assert bad.code == 2 and "built-in scenes" in bad.stderr
    bad = run_cli("bench", "--scenes", "tiny-test", "--strategies", "guess", "--out",
                  str(tmp_path))
    assert bad.code == 2 and "known: entropy" in bad.stderr


def _metrics(values: list[float], status: str = "finished") -> dict:
    curve = [{"interactions": i, "miou": v} for i, v in enumerate(values)]
    return {"status": status, "interactions": len(values) - 1, "miou": values[-1],
            "curve": curve, "noi_0.9": {"material": None}, "heads": {"material": {}}}


def test_the_table_and_targets_compare_strategies_at_the_same_interaction_counts():
    ramp = [0.3 + 0.021 * i for i in range(31)]  # 0.51 at 10, 0.93 at 30
    flat = [0.3 + 0.01 * i for i in range(31)]
    results = {Cell("material-objects", "entropy", s, "spectro"): _metrics(ramp) for s in (0, 1)}
    results |= {Cell("material-objects", "random", s, "spectro"): _metrics(flat) for s in (0, 1)}
    rows = {r["strategy"]: r for r in table_rows(results)}
    assert rows["entropy"]["at_10"] == pytest.approx(0.51)
    assert rows["random"]["at_20"] == pytest.approx(0.5)
    checks = {name: passed for name, passed, _ in targets(list(rows.values()), None, None)}
    assert checks["material-objects: entropy mIoU >= 0.91"] is True
    assert checks["material-objects: entropy above random at 10"] is True
    assert "laundry-pile: entropy mIoU >= 0.89" not in checks  # not benched: no verdict


def test_a_run_that_stopped_early_keeps_its_last_value():
    curve = [{"interactions": 0, "miou": 0.2}, {"interactions": 5, "miou": 0.95}]
    assert at(curve, "miou", 10) == 0.95
    assert at(curve, "miou", 3) == 0.2


def test_the_segment_gap_is_judged_on_the_papers_protocol_and_reports_both_scores():
    def segment(field: float, propagated: float) -> dict:
        curve = [{"interactions": i, "miou": field, "propagated_miou": propagated}
                 for i in range(10)]
        return {"status": "finished", "interactions": 9, "miou": field,
                "propagated_miou": propagated, "curve": curve, "noi_0.9": {"material": None},
                "heads": {"material": {}}}

    entropy = [0.5 + 0.014 * i for i in range(31)]  # 0.92 at 30
    results = {Cell("laundry-pile", "entropy", s, "spectro"): _metrics(entropy) for s in (0, 1)}
    results |= {Cell("laundry-pile", "segment", 0, "spectro"): segment(0.70, 0.58),
                Cell("laundry-pile", "segment", 1, "spectro"): segment(0.68, 0.56)}
    rows = {r["strategy"]: r for r in table_rows(results)}
    assert rows["segment"]["final"] == pytest.approx(0.69)
    assert rows["segment (propagated)"]["final"] == pytest.approx(0.57)
    assert rows["segment (propagated)"]["false_confidence"] is None
    checks = {name: (passed, figure) for name, passed, figure in targets(list(rows.values()),
                                                                         None, None)}
    passed, figure = checks["laundry-pile: segment >= 0.25 below entropy"]
    assert passed is True  # 0.92 - 0.57; through the field (0.69) it would not be
    assert "0.570 vs 0.920" in figure and "0.690" in figure
    del results[Cell("laundry-pile", "segment", 0, "spectro")]["propagated_miou"]
    del results[Cell("laundry-pile", "segment", 1, "spectro")]["propagated_miou"]
    rows = {r["strategy"]: r for r in table_rows(results)}  # older records: the field's map
    assert "segment (propagated)" not in rows
    checks = {name: passed for name, passed, _ in targets(list(rows.values()), None, None)}
    assert checks["laundry-pile: segment >= 0.25 below entropy"] is False


def test_a_cell_that_stopped_by_itself_is_read_back_not_resumed(tmp_path):
    """The segment baseline ends `no_target` after one reading per segment; a second bench
    over the same directory must not resume it (a resumed baseline reads segments again)."""
    from probefield.bench.cell_key import write_key
    from probefield.bench.grid import keyed, run_cells

    cell = Cell("tiny-test", "segment", 0, "poke")
    record = tmp_path / "runs" / cell.name
    record.mkdir(parents=True)
    stopped = {"status": "no_target", "interactions": 3, "miou": 0.5, "marker": "kept"}
    (record / "metrics.json").write_text(json.dumps(stopped))
    (record / "config.yaml").write_text("scene: tiny-test\n")
    _, key, inputs = keyed(cell, 30, 1, [])
    write_key(tmp_path, cell.name, key, inputs)  # made by this very bench
    results = run_cells([cell], tmp_path, interactions=30, workers=1, extra=[])
    assert results[Cell("tiny-test", "segment", 0, "poke")]["marker"] == "kept"
    assert json.loads((record / "metrics.json").read_text()) == stopped


def test_a_cells_key_reads_its_arguments_as_run_does():
    """The bench keys a cell by the config `probefield run` makes of its arguments; it
    reads them itself (the bench does not import the CLI), so the two must agree."""
    from probefield.bench.cell_key import RUN_FLAGS, run_overrides
    from probefield.cli.main import build_parser
    from probefield.cli.run_cmd import _overrides
    from probefield.experiment.run_config import load_run_config

    args = ["--scene", "tiny-test", "--mode", "poke", "--strategy", "random", "--seed", "3",
            "--interactions", "7", "--threads", "2", "--geometry-s", "4", "--train-s", "0.5",
            "--steps-per-second", "30", "--set", "selection.views=all"]
    assert set(RUN_FLAGS) <= {a for a in args if a.startswith("--")}
    by_run = load_run_config(**_overrides(build_parser().parse_args(["run", *args])))
    assert load_run_config(**run_overrides(args)) == by_run


def test_each_cell_is_reported_when_it_finishes_not_in_grid_order(tmp_path):
    """On Ray every cell is in flight at once: a slow first cell must not hold back the
    progress lines of those that finished before it."""
    import threading

    from probefield.bench.grid import run_cells

    slow, quick = Cell("tiny-test", "entropy", 0, "poke"), Cell("tiny-test", "random", 0, "poke")
    release = threading.Event()

    class Executor:
        name = "ray"  # every cell submitted at once, as on Ray

        def run(self, command, record):
            if record.name == slow.name:
                assert release.wait(30), "the quick cell was never reported"
            record.mkdir(parents=True, exist_ok=True)
            (record / "metrics.json").write_text(json.dumps(
                {"status": "finished", "interactions": 1, "miou": 0.5}))
            return 0, ""

    reported = []

    def done(cell, metrics):
        reported.append(cell)
        release.set()  # the quick cell's line is out: the slow one may finish

    results = run_cells([slow, quick], tmp_path, interactions=1, workers=1, extra=[],
                        on_done=done, executor=Executor())
    assert reported == [quick, slow]
    assert list(results) == [slow, quick]  # the table still follows the grid
