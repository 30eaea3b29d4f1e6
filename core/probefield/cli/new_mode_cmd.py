"""`probefield new-mode NAME [--dir D]`: scaffold a mode package."""

from __future__ import annotations

import argparse
from pathlib import Path

from probefield.cli.errors import CliError
from probefield.scaffold import ScaffoldError, scaffold_mode


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "new-mode", help="create a new interaction-mode package from a working template"
    )
    parser.add_argument(
        "name", help="mode id: lower-case words joined by '-', e.g. 'hardness-tap' (package "
        "probefield_hardness_tap, distribution probefield-hardness-tap)")
    parser.add_argument("--dir", type=Path, default=Path.cwd(), help="parent directory")
    parser.set_defaults(handler=new_mode)


def new_mode(args: argparse.Namespace) -> int:
    try:
        target = scaffold_mode(args.name, args.dir)
    except ScaffoldError as exc:
        raise CliError(str(exc)) from exc
    print(f"created {target}")
    print("next:")
    print(f"  pip install -e '{target}[test]'   # the mode and pytest; 'probefield modes' lists "
          f"'{args.name}'")
    print(f"  pytest {target / 'tests'}   # the SDK conformance kit and the converter's tests")
    print(f"  probefield doctor {args.name}   # imports and builds every part")
    return 0
