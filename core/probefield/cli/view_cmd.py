"""`probefield view RUN_DIR`: replay a record in the browser (docs/viewer.md)."""

from __future__ import annotations

import argparse
import contextlib
import time
from typing import Any

from probefield.cli.errors import CliError


def add_parser(commands: Any) -> None:
    p = commands.add_parser(
        "view", help="replay a run record in the browser (3D map, arm, readings)",
        description="Serve a record (finished, stopped or still running) as a 3D scene "
                    "with a slider over its interactions. Needs the viewer extra: "
                    "pip install -e '.[viewer]'.")
    p.add_argument("record", metavar="RUN_DIR", help="a run's output folder")
    p.add_argument("--port", type=int, default=8080, metavar="P",
                   help="port to serve on (default 8080; the next free one if taken)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; 0.0.0.0 for other "
                        "machines)")
    p.add_argument("--serve-s", type=float, dest="serve_s", metavar="S",
                   help="stop serving after S seconds (default: until Ctrl-C)")
    p.set_defaults(handler=view)


def view(args: argparse.Namespace) -> int:
    from probefield.viewer.record_field import ReplayError
    from probefield.viewer.viser_scene import ViewerUnavailable, require_viser

    try:
        require_viser()
        from probefield.viewer.replay import Replay

        replay = Replay(args.record, port=args.port, host=args.host)
    except (ViewerUnavailable, ReplayError) as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"cannot serve on {args.host}:{args.port} ({exc}); choose another "
                       f"--port") from None
    frames = len(replay.snapshots) or 1
    print(f"probefield view: {args.record} ({len(replay.entries)} interactions, "
          f"{frames} map(s){'' if replay.snapshots else ', final map only: no snapshots'})")
    print(f"viewer: http://{args.host}:{replay.port}  (Ctrl-C to stop)", flush=True)
    try:
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C is how a person stops it
            if args.serve_s is not None:
                time.sleep(args.serve_s)
            else:
                while True:
                    time.sleep(3600)
    finally:
        replay.close()
    return 0
