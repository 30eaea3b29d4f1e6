"""`probefield record schema|check`: what a line of `interactions.jsonl` holds, and whether a
record's lines hold it."""

from __future__ import annotations

import argparse
import json

from probefield.cli.errors import CliError


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser("record", help="the run record's schema and checks",
                            description="Work with the run record's format.")
    sub = p.add_subparsers(dest="record_command", metavar="ACTION", required=True)
    schema = sub.add_parser("schema", help="print the JSON Schema of an interactions.jsonl "
                            "line", description="Print the JSON Schema of one line of "
                            "interactions.jsonl, generated from the record's model.")
    schema.set_defaults(handler=run_schema)
    check = sub.add_parser("check", help="read every interaction line of a record",
                           description="Read DIR/interactions.jsonl against the schema; "
                           "exit 2 naming the first line that does not fit.")
    check.add_argument("record", metavar="DIR", help="the --out folder of a run")
    check.set_defaults(handler=run_check)


def run_schema(args: argparse.Namespace) -> int:
    from probefield.record.interaction import record_schema

    print(json.dumps(record_schema(), indent=2))
    return 0


def run_check(args: argparse.Namespace) -> int:
    from probefield.record.run_record import RecordError, RunRecord

    try:
        entries = RunRecord.open(args.record).interactions()
    except RecordError as exc:
        raise CliError(str(exc)) from None
    print(f"{args.record}: {len(entries)} interaction line(s), all valid")
    return 0
