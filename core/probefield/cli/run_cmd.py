"""`probefield run`: the autonomous experimenter, simulated by default.

With no arguments it runs the default demo: the rigidity scene with the poke mode, 20
interactions. Flags override fields of `--config FILE` (a YAML run config); the resolved
config is written to the record. `--resume DIR` continues a record where it stopped.
`--robot franka` runs on the real arm described by the cell's real.yaml (`--robot-config`
or the run config's `robot.cell`); it shows the planned scan and asks before the first
motion unless `--yes`, and `--dry-run` only plans and shows it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from probefield.cli.errors import CliError
from probefield.config.errors import ConfigError

#: Exit code of a run stopped by Ctrl-C (the shell's convention for SIGINT).
INTERRUPTED = 130


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser("run", help="run the autonomous experimenter (simulated by default)",
                            description=__doc__.split("\n\n")[1])
    p.add_argument("--config", metavar="FILE", help="YAML run config (see docs/running.md)")
    p.add_argument("--scene", help="built-in scene name or scene YAML file")
    p.add_argument("--mode", action="append", dest="modes", metavar="ID",
                   help="interaction mode (repeat for several properties in one run)")
    p.add_argument("--interactions", type=int, metavar="N")
    p.add_argument("--strategy", help="entropy, paper-clip, paper-gaussian, reach, random, "
                   "segment or a plugin's strategy")
    p.add_argument("--preset", choices=("default", "paper"), help="neural-field preset")
    p.add_argument("--seed", type=int)
    p.add_argument("--robot", metavar="KIND",
                   help="sim (the default), franka, or a registered backend's kind")
    p.add_argument("--robot-config", dest="robot_config", metavar="FILE",
                   help="the real cell's real.yaml (robot franka; docs/real-robot.md)")
    p.add_argument("--sim-ideal", action="store_true", dest="sim_ideal",
                   help="the simulator's ideal sensor and camera models (a sensor sees the "
                   "surface on its axis alone, the camera its true pose, clean), for "
                   "comparison; the bench: --set robot.ideal=true")
    p.add_argument("--dry-run", action="store_true", dest="dry_run",
                   help="plan and show the scan's motions from the current joints, move "
                   "nothing, write no record")
    p.add_argument("--yes", "-y", action="store_true",
                   help="robot franka: do not ask before the first motion")
    p.add_argument("--device", help="torch device of the field: cpu, cuda, cuda:N")
    p.add_argument("--threads", type=int, metavar="N", help="torch CPU threads")
    p.add_argument("--geometry-s", type=float, dest="geometry_s", metavar="S",
                   help="training seconds on the scan before the first interaction")
    p.add_argument("--train-s", type=float, dest="train_s", metavar="S",
                   help="training seconds after each interaction")
    p.add_argument("--steps-per-second", type=float, dest="steps_per_second", metavar="R",
                   help="train R optimiser steps per budget second instead of wall time "
                   "(load-independent; training.steps_per_second)")
    p.add_argument("--out", metavar="DIR", help="record folder (default runs/<time>-...)")
    p.add_argument("--resume", metavar="DIR", help="continue the record in DIR")
    p.add_argument("--rerun", action="store_true",
                   help="also log the live run to a rerun recording (needs rerun-sdk)")
    p.add_argument("--set", action="append", dest="settings", default=[],
                   metavar="KEY=VALUE", help="any run-config field, dotted, with a YAML value "
                   "(repeatable; after --config and the options above), e.g. "
                   "--set selection.views=all --set training.per_interaction_s=1.5")
    p.add_argument("--viewer", action="store_true",
                   help="serve a live 3D view of the run in the browser (needs the viewer "
                        "extra: pip install -e '.[viewer]'; docs/viewer.md)")
    p.add_argument("--port", type=int, default=8080, metavar="P",
                   help="the viewer's port (default 8080; the next free one if taken)")
    p.add_argument("--viewer-host", dest="viewer_host", default="127.0.0.1", metavar="HOST",
                   help="address the viewer listens on (default 127.0.0.1; 0.0.0.0 to be "
                        "reached from other machines)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    p.set_defaults(handler=run)


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The run-config overrides of the command line; `--set` ones last (they win)."""
    from probefield.experiment.run_config import parse_setting

    return {**_options(args), **dict(parse_setting(t) for t in args.settings)}


def _options(args: argparse.Namespace) -> dict[str, Any]:
    return {"scene": args.scene, "modes": args.modes, "interactions": args.interactions,
            "strategy": args.strategy, "preset": args.preset, "seed": args.seed,
            "robot.kind": args.robot,
            "robot.ideal": True if args.sim_ideal else None,
            # typed here, so meant from here, not from the run config's folder
            "robot.cell": None if args.robot_config is None else str(
                Path(args.robot_config).resolve()),
            "device": args.device, "threads": args.threads,
            "scan.geometry_s": args.geometry_s,
            "training.per_interaction_s": args.train_s,
            "training.steps_per_second": args.steps_per_second,
            "rerun": True if args.rerun else None}


def run(args: argparse.Namespace) -> int:
    from probefield.bench.cell_lifetime import die_with_parent

    die_with_parent()  # a bench cell's run: not an orphan once the bench is killed
    from probefield.experiment.session import (
        RunDeclined,
        RunSession,
        RunStopped,
        SessionError,
    )
    from probefield.record.run_record import RecordError

    if args.dry_run:
        return dry_run(args)
    if args.viewer:  # before the record exists: a missing extra leaves nothing behind
        from probefield.viewer.viser_scene import require_viser

        try:
            require_viser()
        except RuntimeError as exc:
            raise CliError(f"--viewer: {exc}") from None
    try:
        session = RunSession.prepare(
            config_file=args.config, overrides=_overrides(args), out=args.out,
            resume=args.resume)
    except (ConfigError, RecordError, SessionError) as exc:
        raise CliError(str(exc)) from None
    progress = Progress(session.config.interactions, quiet=args.quiet)
    observers = [_live_viewer(session.config, args)] if args.viewer else []
    if not args.quiet:
        print(f"probefield run: {session.describe()}")
        print(f"record: {session.record.root}")
        if observers:
            print(f"viewer: http://{args.viewer_host}:{observers[0].port}  (closes when "
                  f"the run ends; replay with probefield view {session.record.root})")
    confirm = None if args.yes or not session.confirms_first_motion else ask_before_moving
    try:
        metrics = session.run(on_event=progress.event, on_phase=progress.phase,
                              confirm=confirm, observers=observers)
    except RunDeclined as exc:
        raise CliError(str(exc), code=1) from None
    except RunStopped as exc:
        progress.close()
        raise CliError(str(exc), code=1) from None
    except SessionError as exc:
        raise CliError(str(exc)) from None
    progress.close()
    if not args.quiet:
        print(summary(metrics))
        print(f"record: {session.record.root}  (probefield report {session.record.root})")
    if metrics["status"] == "interrupted":
        print(f"interrupted: continue with 'probefield run --resume {session.record.root}'",
              file=sys.stderr)
        return INTERRUPTED
    if metrics["status"] == "mode_failing":
        print(f"mode {metrics.get('failing_mode')!r} kept raising (its tracebacks are in "
              f"{session.record.root}/interactions.jsonl); fix it, then continue with "
              f"'probefield run --resume {session.record.root}'", file=sys.stderr)
    if metrics["status"] == "stuck":
        print(f"stuck: no checked path back to the view ({metrics.get('stuck')}); the arm "
              "stopped where it was. Free it (or clear what blocks it), then continue with "
              f"'probefield run --resume {session.record.root}'", file=sys.stderr)
    return 1 if metrics["status"] in ("aborted", "mode_failing", "stuck") else 0


def _live_viewer(config: Any, args: argparse.Namespace) -> Any:
    """The live viewer of `--viewer`, serving before the run starts; a clear error when
    viser is missing (the record, already created, stays empty and can be removed)."""
    try:
        from probefield.viewer.live_viewer import LiveViewer
        from probefield.viewer.viser_scene import ViewerUnavailable

        return LiveViewer(config, port=args.port, host=args.viewer_host)
    except ImportError as exc:
        raise CliError(f"--viewer: {exc}") from None
    except ViewerUnavailable as exc:
        raise CliError(f"--viewer: {exc}") from None
    except OSError as exc:
        raise CliError(f"--viewer: cannot serve on {args.viewer_host}:{args.port} ({exc}); "
                       f"choose another --port") from None


def dry_run(args: argparse.Namespace) -> int:
    """`--dry-run`: print the planned scan; exit 0 when at least one view can be reached."""
    from probefield.experiment.session import RunSession, SessionError

    if args.resume is not None:
        raise CliError("--dry-run plans a new run; it does not combine with --resume")
    try:
        session = RunSession.for_dry_run(config_file=args.config, overrides=_overrides(args))
        plan = session.dry_run()
    except (ConfigError, SessionError) as exc:
        raise CliError(str(exc)) from None
    print(f"probefield run --dry-run: {session.describe()}")
    print(format_plan(plan))
    print("dry run: nothing moved; the interactions' motions depend on the map and are "
          "planned and checked the same way during the run")
    return 0 if plan.reachable else 1


def format_plan(plan: Any) -> str:
    """The scan plan as the operator reads it: joints in degrees, camera positions in m."""

    def deg(q: Any) -> str:
        return "[" + " ".join(f"{v:7.1f}" for v in np.degrees(q)) + "]"

    lines = [f"robot {plan.robot}, current joints (deg) {deg(plan.start)}",
             f"scan: {len(plan.transfers) - plan.overhead} of {plan.ring_views} ring views "
             f"{'and the overhead view ' if plan.overhead else ''}have a collision-free IK "
             f"solution, {plan.reachable} with a checked transfer"]
    for t in plan.transfers:
        name = ("overhead view" if plan.overhead and t is plan.transfers[-1]
                else f"view {t.view}")
        head = (f"  {name}: joints (deg) {deg(t.goal)}, camera at "
                f"{np.round(t.camera, 3).tolist()} m")
        if t.refused is not None:
            lines.append(f"{head}\n      REFUSED, skipped: {t.refused}")
            continue
        lines.append(f"{head}\n      checked transfer, {len(t.waypoints)} waypoint(s)")
        lines += [f"        -> {deg(q)}" for q in t.waypoints[:-1]]
    return "\n".join(lines)


def ask_before_moving(plan: Any) -> bool:
    """Show the scan and ask on the terminal; no terminal (a script) counts as no."""
    print(format_plan(plan))
    print("The robot will now move to the first view. Keep the emergency stop in hand.")
    if not sys.stdin.isatty():
        print("not confirmed: stdin is not a terminal; pass --yes to run unattended",
              file=sys.stderr)
        return False
    try:
        answer = input("Move the robot? [y/N] ")
    except EOFError:
        return False
    return answer.strip().lower() in ("y", "yes")


def summary(metrics: dict[str, Any]) -> str:
    parts = [f"{metrics['status']}: {metrics['interactions']} interactions "
             f"({metrics['successes']} succeeded) in {metrics['wall_s']:.0f} s"]
    for head, values in metrics.get("heads", {}).items():
        shown = ", ".join(f"{k} {v:.3f}" for k, v in values.items() if v is not None)
        if shown:
            parts.append(f"{head}: {shown}")
    for key, value in (metrics.get("heldout") or {}).items():
        if key != "views" and value is not None:
            parts.append(f"held-out {key} {value:.3f}")
    if metrics.get("failures"):
        parts.append("failures: " + ", ".join(f"{k} x{v}" for k, v in metrics["failures"].items()))
    if metrics.get("rescans"):
        parts.append(f"re-scans after disturbances: {metrics['rescans']}")
    return "\n".join(parts)


def label_text(label: str | None, confidence: float | None,
               detail: dict[str, Any] | None) -> str:
    """'1.59 N (0.98; slope_n_per_m 300; r2 0.99)': the label, its confidence and the first
    few plain entries of the converter's detail, which say why it labelled so."""
    from probefield.record.report import detail_text

    inside = [f"{confidence:.2f}"] if confidence is not None else []
    if detail:
        shown = detail_text(detail, limit=3)
        inside += [shown] if shown else []
    return f"{label} ({'; '.join(inside)})" if inside else str(label)


class Progress:
    """A one-line progress bar on a terminal, one line per interaction otherwise."""

    WIDTH = 20

    def __init__(self, total: int, quiet: bool = False) -> None:
        self.total = max(total, 1)
        self.quiet = quiet
        self.tty = sys.stdout.isatty()
        self.started = time.perf_counter()
        self._open = False

    def phase(self, text: str) -> None:
        if self.quiet:
            return
        self._end_line()
        print(f"  {text} ...", flush=True)

    def event(self, event: Any) -> None:
        if self.quiet:
            return
        filled = round(self.WIDTH * event.index / self.total)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        metric = next((f"{k} {v:.3f}" for k, v in event.metrics.items()
                       if k in ("miou", "l1") and v is not None), "")
        # the label's detail rides on the event once the loop sends it (InteractionEvent.detail)
        detail = event.detail
        what = (label_text(event.label, event.confidence, detail) if event.success
                else f"failed: {event.reason}")
        t = event.timings
        line = (f"[{bar}] {event.index}/{event.total} {event.mode}: {what} | {metric} "
                f"doubt {event.uncertainty:.2f} | act {t.get('act_s', 0):.1f}s "
                f"train {t.get('train_s', 0):.1f}s | {time.perf_counter() - self.started:.0f}s")
        if self.tty:
            print("\r" + line.ljust(110), end="", flush=True)
            self._open = True
        else:
            print(line, flush=True)

    def _end_line(self) -> None:
        if self._open:
            print()
            self._open = False

    def close(self) -> None:
        self._end_line()
