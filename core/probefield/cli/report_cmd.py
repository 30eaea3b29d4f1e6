"""`probefield report DIR`: a self-contained HTML page of a run record."""

from __future__ import annotations

import argparse

from probefield.cli.errors import CliError


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser("report", help="write an HTML report of a run record",
                            description="Write DIR/report.html (or --out FILE): the run's "
                            "metrics, curves, final map and every interaction.")
    p.add_argument("record", metavar="DIR", help="the --out folder of a run")
    p.add_argument("--out", metavar="FILE", help="where to write the page")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from probefield.record.report import write_report
    from probefield.record.run_record import RecordError

    try:
        path = write_report(args.record, args.out)
    except RecordError as exc:
        raise CliError(str(exc)) from None
    print(path)
    return 0
