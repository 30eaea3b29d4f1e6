"""Entry point of the `probefield` command: one parser, one plugin discovery per process.

Each command lives in its own module exposing `add_parser(subparsers)`; the parser it adds
sets `handler`, a function of the parsed arguments returning the exit code.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from probefield import __version__
from probefield.cli import (
    bench_cmd,
    config_cmd,
    modes_cmd,
    new_mode_cmd,
    plugin_cmds,
    plugins_cmd,
    record_cmd,
    report_cmd,
    run_cmd,
    scenes_cmd,
    view_cmd,
)
from probefield.cli.errors import CliError
from probefield.plugin_host.preferences import PreferencesError

COMMANDS = (run_cmd, report_cmd, record_cmd, bench_cmd, modes_cmd, plugins_cmd, new_mode_cmd,
            scenes_cmd, config_cmd, view_cmd)


class _Parser(argparse.ArgumentParser):
    """Usage errors exit 2 with the message and the list of what exists."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        choices = [
            a for a in self._actions if isinstance(a, argparse._SubParsersAction)
        ]
        hint = ""
        if choices:
            hint = "\navailable commands: " + ", ".join(sorted(choices[0].choices))
        self.exit(2, f"{self.prog}: error: {message}{hint}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="probefield",
        description="A robot arm that maps physical scene properties by experimenting.",
    )
    parser.add_argument("--version", action="version", version=f"probefield {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug details")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        module.add_parser(commands)
    plugin_cmds.add_parsers(commands, set(commands.choices))
    return parser


def _configure_logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.WARNING,
        format="probefield: %(levelname)s: %(message)s",
        stream=sys.stderr,
    )


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    # discovery runs while the parser is built (plugin commands), so logging comes first
    _configure_logging(bool({"-v", "--verbose"} & set(words[:1])))
    try:
        parser = build_parser()  # plugin commands come from discovery, which reads prefs
    except PreferencesError as exc:
        print(f"probefield: error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(words)
    if args.verbose:
        logging.getLogger().setLevel(logging.DEBUG)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.handler(args) or 0)
    except CliError as exc:
        print(f"probefield: error: {exc}", file=sys.stderr)
        return exc.code
    except PreferencesError as exc:
        print(f"probefield: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("probefield: interrupted", file=sys.stderr)
        return 130
