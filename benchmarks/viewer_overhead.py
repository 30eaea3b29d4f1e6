"""What `--viewer` costs a run: the demo's wall time without and with the live viewer,
something connected to it the whole time (the issue's bar: <= 5 % apart).

What is connected (`--browser`): a headless Chromium on this machine (`same`, or `niced`
at nice 19), nothing (`none`), or `client`: a websocket client that speaks viser's protocol
and receives every message the viewer sends but draws nothing. That is the viewer's own
cost with a browser watching from another machine, as it would beside a robot; the
Chromium rows add what the browser's software WebGL takes from the same CPU.
`--client-delay-s` makes the client slow: it waits that long after each message it reads,
so the viewer's sends back up behind it (a browser on a slow link or machine).

Training is counted in optimiser steps (`--steps-per-second`), so a viewer that stole CPU
from the loop would show as a longer run rather than as a less trained map. Runs one after
the other on an otherwise idle machine; `--order` swaps them.

    python benchmarks/viewer_overhead.py --json docs/results/viewer_overhead.json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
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


class ProtocolClient:
    """A viser client without a renderer, on a thread: it reads until the server closes.
    The field's maps arrive as `GlbMessage`s (the arm's links as `MeshMessage`s)."""

    def __init__(self, port: int, delay_s: float) -> None:
        import msgspec
        import viser
        from websockets.sync.client import connect

        self.connection = connect(f"ws://127.0.0.1:{port}",
                                  subprotocols=[f"viser-v{viser.__version__}"],
                                  max_size=None, open_timeout=30)
        # viser counts a client as connected (and the viewer starts meshing for it) from
        # its first camera message, which a browser sends as soon as it draws
        self.connection.send(msgspec.msgpack.encode({
            "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [1.6, 0.0, 1.2], "fov": 1.0, "near": 0.01, "far": 100.0,
            "image_height": 720, "image_width": 1280, "look_at": [0.5, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0]}))
        self.delay_s, self.messages, self.bytes = delay_s, 0, 0
        self.kinds: Counter[str] = Counter()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        from websockets.exceptions import ConnectionClosed

        with contextlib.suppress(ConnectionClosed):  # the run ended and closed it
            for message in self.connection:
                self.messages += 1
                self.bytes += len(message)
                self._count_kinds(message)
                if self.delay_s:
                    time.sleep(self.delay_s)

    def _count_kinds(self, message: bytes) -> None:
        """What the window carried, by message type: its header gives the sizes of the
        zstd-compressed msgpack part that lists them (the arrays follow it raw)."""
        import msgspec
        import zstandard

        size = int.from_bytes(message[:8], "little")
        packed = int.from_bytes(message[8:16], "little")
        inner = zstandard.ZstdDecompressor().decompress(message[16:16 + packed],
                                                         max_output_size=size)
        for item in msgspec.msgpack.decode(inner)["messages"]:
            self.kinds[str(item.get("type"))] += 1

    def quit(self) -> None:
        self.connection.close()
        self.thread.join(10)


def run_once(out: Path, viewer: bool, extra: list[str], browser: str,
             delay_s: float = 0.0) -> dict:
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
            if browser == "client":
                driver = ProtocolClient(port, delay_s)
            elif browser != "none":
                driver = _browser(niced=browser == "niced")
                driver.get(f"http://127.0.0.1:{port}")
        code = proc.wait()
    finally:
        if driver is not None:
            driver.quit()
    wall = time.perf_counter() - started
    metrics = json.loads((out / "metrics.json").read_text())
    row = {"viewer": viewer, "exit": code, "wall_s": wall, "run_wall_s": metrics["wall_s"],
           "status": metrics["status"], "interactions": metrics["interactions"],
           "miou": metrics["curve"][-1].get("rigidity.miou")}
    if isinstance(driver, ProtocolClient):
        row["client"] = {"messages": driver.messages, "bytes": driver.bytes,
                         "delay_s": delay_s, "kinds": dict(driver.kinds)}
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-second", type=float, default=30.0)
    parser.add_argument("--order", choices=("plain-first", "viewer-first"),
                        default="plain-first")
    parser.add_argument("--browser", choices=("same", "niced", "client", "none"),
                        default="same",
                        help="a headless Chromium on this machine connected the whole "
                             "run (same), the same at nice 19 (niced), a protocol client "
                             "that draws nothing, standing in for a browser on another "
                             "machine (client), or nothing (none)")
    parser.add_argument("--client-delay-s", type=float, default=0.0,
                        help="with --browser client: wait this long after each message "
                             "read (a slow browser)")
    parser.add_argument("--repeats", type=int, default=1,
                        help="pairs of runs, alternating; the overhead is the median of "
                             "the pairs' (one pair's runs differ by a few per cent here)")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("run_args", nargs="*", help="extra `probefield run` arguments "
                        "(default: the demo)")
    args = parser.parse_args()
    extra = ["--steps-per-second", str(args.steps_per_second), *args.run_args]
    order = ([False, True] if args.order == "plain-first" else [True, False]) * args.repeats
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, viewer in enumerate(order):
            row = run_once(Path(tmp) / f"run{k}", viewer, extra, args.browser,
                           args.client_delay_s)
            rows.append(row)
            client = row.get("client")
            seen = (f", the client read {client['messages']} messages "
                    f"({client['bytes'] / 1e6:.1f} MB), maps "
                    f"{client['kinds'].get('GlbMessage', 0)}" if client else "")
            print(f"{'with' if viewer else 'without'} --viewer: {row['run_wall_s']:.1f} s "
                  f"(process {row['wall_s']:.1f} s), {row['interactions']} interactions, "
                  f"{row['status']}, final mIoU {row['miou']}{seen}", flush=True)
    pairs = [rows[k : k + 2] for k in range(0, len(rows), 2)]
    overheads = [next(r for r in pair if r["viewer"])["run_wall_s"]
                 / next(r for r in pair if not r["viewer"])["run_wall_s"] - 1.0
                 for pair in pairs]
    overhead = statistics.median(overheads)
    each = ", ".join(f"{o:+.1%}" for o in overheads)
    print(f"viewer overhead: {overhead:+.1%} of the run's wall time (median of {len(pairs)} "
          f"pair(s): {each}; bar: <= 5 %)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"command": sys.argv, "order": args.order,
                                         "browser": args.browser,
                                         "client_delay_s": args.client_delay_s,
                                         "runs": rows, "pair_overheads": overheads,
                                         "overhead": overhead}, indent=2))
    return 0 if all(r["exit"] == 0 for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
