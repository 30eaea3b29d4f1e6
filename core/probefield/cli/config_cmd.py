"""`probefield config schema|validate`: every kind of config file, checked as a run would.

`schema KIND` prints the JSON Schema of a scene, run config or robot cell (for an editor's
YAML completion); `validate FILE` tells the kind from the file's fields (or `--kind`) and
loads it with that kind's own loader, so it finds what a run would: a missing mesh, a cell
file a run config names. `scenes schema` and `scenes validate` are these, for scenes.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import cast

from probefield.cli.config_kinds import check_file, model_of
from probefield.config import KINDS, ConfigError, ConfigKind

#: Exit code of a file that is not valid (the CLI's code for bad input).
INVALID = 2


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("config", help="print the schema of, or validate, a scene, "
                                 "run config or robot cell file")
    sub = parser.add_subparsers(dest="config_command", metavar="SUBCOMMAND", required=True)
    schema = sub.add_parser("schema", help="print the JSON Schema of one kind of config file")
    schema.add_argument("kind", choices=KINDS, help="scene, run (config) or cell (real.yaml)")
    schema.set_defaults(handler=print_schema)
    validate = sub.add_parser("validate", help="check a config file; exit 2 naming each "
                              "problem")
    validate.add_argument("file", metavar="FILE")
    validate.add_argument("--kind", choices=KINDS, help="what the file is (default: told by "
                          "its fields: objects -> scene, workspace -> cell, else run)")
    validate.set_defaults(handler=validate_file)


def print_schema(args: argparse.Namespace) -> int:
    print(json.dumps(model_of(cast(ConfigKind, args.kind)).model_json_schema(), indent=2))
    return 0


def validate_file(args: argparse.Namespace) -> int:
    """`FILE: ok (kind)` on stdout, or every problem on stderr, one a line, and exit 2."""
    try:
        kind, _ = check_file(args.file, args.kind)
    except ConfigError as exc:
        for line in str(exc).splitlines():
            print(line, file=sys.stderr)
        return INVALID
    print(f"{args.file}: ok ({kind})")
    return 0
