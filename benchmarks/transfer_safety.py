"""Does the loop ever knock what it did not mean to touch, or move the arm unchecked?

Runs the bench grid (`probefield bench`, entropy by default) and reads every cell's record:
transfer contacts from the simulator's contact log (`contacts` in metrics.json), motions the
backend executed against those the planner checked (`motions`), `collision` failures (a
planned transfer the simulator stopped on contact), `no_clear_path` stops, and how each run
ended. Prints one row per run and the totals against the bars of docs/reliability.md, and
writes them as JSON.

    python benchmarks/transfer_safety.py --scenes rigidity-mix,material-objects,laundry-pile \
        --seeds 3 --interactions 30 --out bench/safety --json docs/results/transfer_safety.json

An existing --out is continued (finished cells are read back, as the bench does). `--also
DIR` adds the runs of other bench folders to the figures (a grid run in parts, on the same
code).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

KNOCK_N = 5.0


def run_bench(args: argparse.Namespace) -> None:
    command = [sys.executable, "-m", "probefield", "bench", "--scenes", args.scenes,
               "--strategies", args.strategies, "--baseline-on", "", "--seeds",
               str(args.seeds), "--interactions", str(args.interactions), "--workers",
               str(args.workers), "--no-force", "--no-demo", "--out", str(args.out)]
    print("$", " ".join(command), flush=True)
    subprocess.run(command, check=False)


def _commit(record: Path) -> str | None:
    """The commit the bench keyed the run's code with (its folder's `keys/`), short."""
    key = record.parent.parent / "keys" / f"{record.name}.json"
    if not key.exists():
        return None
    code = json.loads(key.read_text())["inputs"].get("code", {}).get("probefield", {})
    commit = code.get("commit")
    if not commit:
        return None
    return commit[:7] + ("+changes" if code.get("uncommitted") else "")


def run_row(record: Path) -> dict[str, Any]:
    metrics = json.loads((record / "metrics.json").read_text())
    lines = (record / "interactions.jsonl").read_text().splitlines()
    entries = [json.loads(line) for line in lines if line.strip()]
    contacts = metrics.get("contacts") or {}
    events = contacts.get("events", [])
    knocks = [e for e in events if e["peak_n"] >= KNOCK_N]
    motions = metrics.get("motions") or {}
    return {
        "run": record.name, "commit": _commit(record), "status": metrics.get("status"),
        "interactions": len(entries),
        "contacts": len(events), "knocks": len(knocks),
        "peak_n": max((e["peak_n"] for e in events), default=0.0),
        "knock_detail": [f"{e['robot']}-{e['other']} {e['peak_n']:.1f} N (#{e['interaction']})"
                         for e in knocks],
        "unplanned": motions.get("unplanned"), "executed": motions.get("executed"),
        "collision_failures": sum(e.get("reason") == "collision" for e in entries),
        "no_clear_path": sum(e.get("reason") == "no_clear_path" for e in entries),
        "miou": metrics.get("miou"), "l1": metrics.get("l1"),
    }


def markdown(rows: list[dict[str, Any]]) -> str:
    """The runs as docs/reliability.md shows them."""
    lines = ["| run | commit | status | interactions | transfer contacts (peak) | of them >= 5 N "
             "| unplanned / executed motions | `collision` failures | mIoU (L1 N) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        knocks = str(r["knocks"]) + (f" ({'; '.join(r['knock_detail'])})" if r["knocks"] else "")
        contacts = f"{r['contacts']} ({r['peak_n']:.1f} N)" if r["contacts"] else "0"
        miou = (f"{r['miou']:.3f}" if r["miou"] is not None
                else f"({r['l1']:.2f})" if r.get("l1") is not None else "-")
        lines.append(f"| {r['run']} | {r['commit'] or '-'} | {r['status']} | "
                     f"{r['interactions']} | {contacts} | {knocks} | {r['unplanned']} / "
                     f"{r['executed']} | {r['collision_failures']} | {miou} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="rigidity-mix,material-objects,laundry-pile")
    parser.add_argument("--strategies", default="entropy")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--interactions", type=int, default=30)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("bench/safety"))
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    parser.add_argument("--read-only", action="store_true",
                        help="summarise an existing --out without running anything")
    parser.add_argument("--also", type=Path, action="append", default=[],
                        help="another bench folder whose runs count too (repeatable)")
    parser.add_argument("--markdown", action="store_true",
                        help="also print the rows as the Markdown table of docs/reliability.md")
    args = parser.parse_args()
    if not args.read_only:
        run_bench(args)
    records = sorted(p.parent for out in (args.out, *args.also)
                     for p in (out / "runs").glob("*/metrics.json"))
    if not records:
        print(f"no run records under {args.out / 'runs'}", file=sys.stderr)
        return 1
    rows = [run_row(r) for r in records]
    print(f"{'run':34} {'commit':8} {'status':10} {'n':>3} {'contacts':>8} {'knocks':>6} "
          f"{'peak N':>7} "
          f"{'unplanned':>9} {'collision':>9} {'stuck':>5} {'mIoU':>6}")
    for r in rows:
        miou = f"{r['miou']:.3f}" if r["miou"] is not None else "-"
        print(f"{r['run']:34} {r['commit'] or '-':8} {r['status']:10} {r['interactions']:3d} "
              f"{r['contacts']:8d} "
              f"{r['knocks']:6d} {r['peak_n']:7.1f} {r['unplanned']!s:>9} "
              f"{r['collision_failures']:9d} {r['no_clear_path']:5d} {miou:>6}")
        for detail in r["knock_detail"]:
            print(f"    knock: {detail}")
    if args.markdown:
        print()
        print(markdown(rows))
    interactions = sum(r["interactions"] for r in rows)
    totals = {
        "runs": len(rows), "interactions": interactions,
        "knocks_over_5n": sum(r["knocks"] for r in rows),
        "unplanned_motions": sum(r["unplanned"] or 0 for r in rows),
        "collision_failures": sum(r["collision_failures"] for r in rows),
        "collision_failures_per_30": 30 * sum(r["collision_failures"] for r in rows)
        / max(interactions, 1),
        "stuck_runs": sum(r["status"] == "stuck" for r in rows),
        "statuses": sorted({r["status"] for r in rows}),
    }
    print(f"\n{totals['runs']} runs, {interactions} interactions: transfer contacts >= "
          f"{KNOCK_N:.0f} N: {totals['knocks_over_5n']} (bar 0); unplanned motions: "
          f"{totals['unplanned_motions']} (bar 0); collision failures: "
          f"{totals['collision_failures']} ({totals['collision_failures_per_30']:.2f} per 30 "
          f"interactions, bar < 1); stuck runs: {totals['stuck_runs']}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        command = " ".join(["python", "benchmarks/transfer_safety.py", *sys.argv[1:]])
        args.json.write_text(json.dumps({"command": command, "totals": totals, "runs": rows},
                                        indent=2) + "\n")
    ok = totals["knocks_over_5n"] == 0 and totals["unplanned_motions"] == 0
    return 0 if ok and totals["collision_failures_per_30"] < 1 else 1


if __name__ == "__main__":
    sys.exit(main())
