"""The Ray executor's overhead over the local one: the same bench, back to back.

    python benchmarks/ray_overhead.py [--order local,ray] [--json FILE] [-- BENCH ARGS...]

Runs `probefield bench` with the given grid (default: rigidity-mix and material-objects,
entropy and random, 1 seed, 10 interactions, 2 workers, no force checks or baseline) twice
into fresh folders, once with `--executor local` and once with `--executor ray` (a local
Ray started by the bench itself, so its start-up is counted), and prints each wall time,
the overhead of Ray as a share of the local bench's wall time, and whether every cell's
scores agree. Bar (issue 22): overhead <= 10 %. Run it on an otherwise idle machine: the
cells train by step count, so load changes the times, not the scores.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from probefield.experiment.run_state import CURVE_CLOCKS

GRID = ["--scenes", "rigidity-mix,material-objects", "--strategies", "entropy,random",
        "--seeds", "1", "--interactions", "10", "--workers", "2", "--no-force",
        "--baseline-on", ""]
#: What must agree between the executors: every score of a cell, not its clock.
SCORES = ("status", "interactions", "miou", "false_confidence", "heldout")
BAR = 0.10


def scores(out: Path) -> dict[str, dict]:
    cells = {}
    for path in sorted((out / "runs").glob("*/metrics.json")):
        metrics = json.loads(path.read_text())
        cells[path.parent.name] = {k: metrics.get(k) for k in SCORES}
        cells[path.parent.name]["curve"] = [
            {k: v for k, v in p.items() if k not in CURVE_CLOCKS} for p in metrics.get("curve", [])]
    return cells


def bench(executor: str, grid: list[str], out: Path) -> float:
    started = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "probefield", *grid, "--executor",
                             executor, "--out", str(out)], capture_output=True, text=True,
                            env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})
    wall = time.perf_counter() - started
    if result.returncode != 0:
        sys.exit(f"the {executor} bench failed (exit {result.returncode}):\n"
                 f"{result.stderr[-3000:]}")
    return wall


def _commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--order", default="local,ray", help="which executor runs first")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("bench_args", nargs="*", help="the grid (after --), default: "
                        + " ".join(GRID))
    args = parser.parse_args()
    grid = ["bench", *(args.bench_args or GRID)]
    walls: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="ray-overhead-") as tmp:
        for executor in args.order.split(","):
            print(f"{executor}: probefield {' '.join(grid)} --executor {executor}", flush=True)
            walls[executor] = bench(executor, grid, Path(tmp) / executor)
            print(f"  {walls[executor]:.1f} s", flush=True)
        same = scores(Path(tmp) / "local") == scores(Path(tmp) / "ray")
        cells = len(scores(Path(tmp) / "local"))
    overhead = (walls["ray"] - walls["local"]) / walls["local"]
    verdict = "PASS" if overhead <= BAR else "FAIL"
    print(f"{cells} cells: local {walls['local']:.1f} s, ray {walls['ray']:.1f} s; Ray's "
          f"overhead {overhead:+.1%} of the local wall time ({verdict}: bar {BAR:.0%}); "
          f"scores {'identical' if same else 'DIFFER'}")
    if args.json:
        args.json.write_text(json.dumps({
            "command": "python benchmarks/ray_overhead.py " + " ".join(sys.argv[1:]),
            "grid": grid, "order": args.order, "cells": cells, "wall_s": walls,
            "overhead": overhead, "bar": BAR, "passed": overhead <= BAR,
            "scores_identical": same, "cpus": os.cpu_count(), "machine": platform.platform(),
            "commit": _commit(),
        }, indent=1) + "\n")
    return 0 if overhead <= BAR and same else 1


if __name__ == "__main__":
    sys.exit(main())
