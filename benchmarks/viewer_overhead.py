"""What `--viewer` costs a run: the demo's wall time without and with the live viewer,
a headless Chromium connected to it the whole time (the issue's bar: <= 5 % apart).

Training is counted in optimiser steps (`--steps-per-second`), so a viewer that stole CPU
from the loop would show as a longer run rather than as a less trained map. Runs one after
the other on an otherwise idle machine; `--order` swaps them.

    python benchmarks/viewer_overhead.py --json docs/results/viewer_overhead.json
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serving(port: int) -> bool:
    """The viewer answers HTTP (a bare socket probe would make it log a failed handshake)."""
    import urllib.request

    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=2):
            return True
    except OSError:
        return False


def _browser(niced: bool):
    sys.path.insert(0, str(HERE.parent / "tests" / "viewer"))
    from system_browser import browser

    return browser(nice=19 if niced else None)


def run_once(out: Path, viewer: bool, extra: list[str], browser: str) -> dict:
    port = _free_port()
    command = [sys.executable, "-m", "probefield", "run", "--out", str(out), "--quiet",
               *extra] + (["--viewer", "--port", str(port)] if viewer else [])
    started = time.perf_counter()
    proc = subprocess.Popen(command)
    driver = None
    try:
        if viewer:
            end = time.monotonic() + 300
            while time.monotonic() < end and proc.poll() is None and not _serving(port):
                time.sleep(0.5)
            if browser != "none":
                driver = _browser(niced=browser == "niced")
                driver.get(f"http://127.0.0.1:{port}")
        code = proc.wait()
    finally:
        if driver is not None:
            driver.quit()
    wall = time.perf_counter() - started
    metrics = json.loads((out / "metrics.json").read_text())
    return {"viewer": viewer, "exit": code, "wall_s": wall, "run_wall_s": metrics["wall_s"],
            "status": metrics["status"], "interactions": metrics["interactions"],
            "miou": metrics["curve"][-1].get("rigidity.miou")}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-second", type=float, default=30.0)
    parser.add_argument("--order", choices=("plain-first", "viewer-first"),
                        default="plain-first")
    parser.add_argument("--browser", choices=("same", "niced", "none"), default="same",
                        help="a headless Chromium on this machine connected the whole "
                             "run (same), the same at nice 19, standing in for a browser "
                             "on another machine (niced), or none")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("run_args", nargs="*", help="extra `probefield run` arguments "
                        "(default: the demo)")
    args = parser.parse_args()
    extra = ["--steps-per-second", str(args.steps_per_second), *args.run_args]
    order = [False, True] if args.order == "plain-first" else [True, False]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, viewer in enumerate(order):
            row = run_once(Path(tmp) / f"run{k}", viewer, extra, args.browser)
            rows.append(row)
            print(f"{'with' if viewer else 'without'} --viewer: {row['run_wall_s']:.1f} s "
                  f"(process {row['wall_s']:.1f} s), {row['interactions']} interactions, "
                  f"{row['status']}, final mIoU {row['miou']}", flush=True)
    plain = next(r for r in rows if not r["viewer"])
    viewed = next(r for r in rows if r["viewer"])
    overhead = viewed["run_wall_s"] / plain["run_wall_s"] - 1.0
    print(f"viewer overhead: {overhead:+.1%} of the run's wall time (bar: <= 5 %)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"command": sys.argv, "order": args.order,
                                         "browser": args.browser,
                                         "runs": rows, "overhead": overhead}, indent=2))
    return 0 if all(r["exit"] == 0 for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
