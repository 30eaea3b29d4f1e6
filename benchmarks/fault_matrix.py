"""Fault matrix: every fault of a mode's parts x every built-in mode, in the simulator.

    python benchmarks/fault_matrix.py [--modes poke spectro push] [--faults ...] [--jobs 3]
                                      [--json docs/results/fault_matrix.json [--update]]
    python benchmarks/fault_matrix.py --show docs/results/fault_matrix.json

Short runs (poke and spectro on tiny-test, push on push-cylinders; the scan and training
cut to seconds, a sensor timeout of 0.5 s) with the faults of the SDK kit's `FAULTS`,
injected by its `FaultInjector`, each in its own interaction: 2, 4, ..., with a clean
interaction before and after each. Poke and spectro take all nine in one run of 19
interactions; push two per run (`FAULTS_PER_RUN`: its scene has few targets). A cell
passes when its interaction is recorded with the fault's reason, the run finishes, and
the interaction after it succeeds. Bar (issue 23): every cell.
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from probefield.bench.fault_runs import (
    SCENE_OF_MODE,
    FaultRun,
    fault_batches,
    fault_matrix_run,
)
from probefield_sdk.testing.faults import FAULTS

COLUMNS = ("fault", "mode", "interaction", "expected", "reason recorded", "run status",
           "run interactions", "next succeeded", "ok")


def row(run: FaultRun) -> tuple[str, ...]:
    return (run.fault, run.mode, str(run.interaction), run.expected, run.reason or "(none)",
            run.status, str(run.interactions),
            {True: "yes", False: "no", None: "-"}[run.next_succeeded],
            "yes" if run.ok else "NO")


def table(runs: list[FaultRun]) -> str:
    """The matrix as a Markdown table."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row(r)) + " |" for r in runs]
    return "\n".join(lines)


def _commit() -> str:
    """The commit the matrix ran on (with `+changes` for an uncommitted tree)."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty.strip() else "")


def write_json(path: Path, runs: list[FaultRun], *, update: bool, seed: int) -> None:
    """The matrix as JSON; with `update`, this invocation's modes replace theirs in `path`."""
    command = f"python {' '.join(sys.argv)}  # commit {_commit()}"
    rows, commands = [r.as_dict() for r in runs], [command]
    if update and path.exists():
        old = json.loads(path.read_text())
        modes = {r.mode for r in runs}
        rows = [r for r in old["runs"] if r["mode"] not in modes] + rows
        commands = [*old.get("commands", []), command]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({
        "commands": commands, "seed": seed, "machine": platform.platform(),
        "passed": sum(r["ok"] for r in rows), "cells": len(rows), "runs": rows,
    }, indent=1) + "\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", default=list(SCENE_OF_MODE))
    parser.add_argument("--faults", nargs="+", default=list(FAULTS), choices=list(FAULTS))
    parser.add_argument("--json", type=Path, default=None,
                        help="write the matrix here (docs/results/fault_matrix.json)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1,
                        help="runs at once, a process each (default 1)")
    parser.add_argument("--update", action="store_true",
                        help="replace only this invocation's modes in an existing --json")
    parser.add_argument("--show", type=Path, default=None,
                        help="print the table of a matrix written before, run nothing")
    args = parser.parse_args()
    if args.show is not None:
        stored = json.loads(args.show.read_text())
        shown = [FaultRun(**{k: v for k, v in r.items() if k != "ok"}) for r in stored["runs"]]
        print(table(shown))
        print(f"\n{stored['passed']}/{stored['cells']} cells pass")
        return 0 if stored["passed"] == stored["cells"] else 1
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    runs: list[FaultRun] = []
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        # a process per mode: the runs are independent, and spawned (not forked) so each
        # starts its own simulator and torch
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=context) as pool:
            futures = [(mode, pool.submit(fault_matrix_run, Path(tmp) / f"{mode}-{n}", mode,
                                          batch, seed=args.seed))
                       for mode in args.modes
                       for n, batch in enumerate(fault_batches(mode, args.faults))]
            for mode, future in futures:
                rows = future.result()
                runs += rows
                print(f"{mode}: {sum(r.ok for r in rows)}/{len(rows)} cells pass in "
                      f"{rows[0].wall_s:.0f} s", flush=True)
    print()
    print(table(runs))
    passed = sum(r.ok for r in runs)
    print(f"\n{passed}/{len(runs)} cells pass; {time.perf_counter() - started:.0f} s")
    if args.json is not None:
        write_json(args.json, runs, update=args.update, seed=args.seed)
    return 0 if passed == len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
