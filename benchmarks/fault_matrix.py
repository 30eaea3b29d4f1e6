"""Fault matrix: every fault of a mode's parts x every built-in mode, in the simulator.

    python benchmarks/fault_matrix.py [--modes poke spectro push] [--faults ...] [--jobs 3]
                                      [--json docs/results/fault_matrix.json]

One short run per mode (poke and spectro on tiny-test, push on push-heavy-box; the scan
and training cut to seconds, a sensor timeout of 0.5 s) with every fault of the SDK kit's
`FAULTS`, injected by its `FaultInjector`, each in its own interaction: 2, 4, ..., 18,
with a clean interaction before and after each, 19 in all. A cell passes when its
interaction is recorded with the fault's reason, the run finishes, and the interaction
after it succeeds. Bar (issue 23): every cell.
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import platform
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from probefield.bench.fault_runs import SCENE_OF_MODE, FaultRun, fault_matrix_run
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", default=list(SCENE_OF_MODE))
    parser.add_argument("--faults", nargs="+", default=list(FAULTS), choices=list(FAULTS))
    parser.add_argument("--json", type=Path, default=None,
                        help="write the matrix here (docs/results/fault_matrix.json)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1,
                        help="modes run at once, a process each (default 1)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    runs: list[FaultRun] = []
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        # a process per mode: the runs are independent, and spawned (not forked) so each
        # starts its own simulator and torch
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=context) as pool:
            futures = {mode: pool.submit(fault_matrix_run, Path(tmp) / mode, mode,
                                         args.faults, seed=args.seed) for mode in args.modes}
            for mode, future in futures.items():
                rows = future.result()
                runs += rows
                print(f"{mode}: {sum(r.ok for r in rows)}/{len(rows)} cells pass in "
                      f"{rows[0].wall_s:.0f} s", flush=True)
    print()
    print(table(runs))
    passed = sum(r.ok for r in runs)
    print(f"\n{passed}/{len(runs)} cells pass; {time.perf_counter() - started:.0f} s")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({
            "command": "python " + " ".join(sys.argv), "seed": args.seed,
            "machine": platform.platform(), "passed": passed, "cells": len(runs),
            "wall_s": {r.mode: round(r.wall_s, 1) for r in runs},
            "runs": [r.as_dict() for r in runs],
        }, indent=1) + "\n")
    return 0 if passed == len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
