"""Every recorded poke of a bench converted again by the poke converter installed now.

A change to the converter (a new reason to refuse a press, a threshold) is scored on the
very presses a bench took, before a new bench is run: this prints each press whose outcome
changes (class, or reading against no reading) with the truth at the read pixel, and the
largest contact-force lean among the presses kept (`reaction_lean_deg`). The loop's later
choices, which new labels would have changed, are not replayed.

    python benchmarks/reconvert_pokes.py OUT [OUT ...] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import yaml

from probefield_poke.converter import RigidityConverter
from probefield_poke.settings import PokeSettings
from probefield_sdk import InvalidReading, NoContact, SaturatedReading
from probefield_sdk.testing.recorded import load_trace


def outcome(converter: RigidityConverter, record: Path, index: int) -> tuple[str | None, Any]:
    """(class or None, lean in degrees or the refusal's message)."""
    try:
        label = converter.convert(load_trace(record, index))
    except (InvalidReading, NoContact, SaturatedReading) as exc:
        return None, str(exc)
    return str(label.detail["class"]), label.detail.get("reaction_lean_deg")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, nargs="+")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a PokeSettings field for the converter (YAML value)")
    args = parser.parse_args()
    settings = PokeSettings(**{k: yaml.safe_load(v) for k, v in
                               (item.split("=", 1) for item in args.set)})
    converter = RigidityConverter(settings)
    presses = changed = 0
    leans: list[float] = []
    for out in args.out:
        for record in sorted((out / "runs").iterdir()):
            lines = record / "interactions.jsonl"
            if not lines.exists():
                continue
            for line in lines.read_text().splitlines():
                entry = json.loads(line)
                if entry.get("mode") != "poke" or not entry.get("trace_file"):
                    continue
                presses += 1
                old = (entry.get("label") or {}).get("name")
                new, about = outcome(converter, record, int(entry["index"]))
                if new is not None and about is not None:
                    leans.append(float(about))
                if new != old:
                    changed += 1
                    why = f": {about}" if new is None else ""
                    print(f"{record.name} #{entry['index']} (truth {entry.get('truth')}): "
                          f"{old} -> {new}{why}")
    top = f"{max(leans):.1f} deg" if leans else "-"
    print(f"{presses} presses, {changed} change; the largest lean kept {top}")


if __name__ == "__main__":
    main()
