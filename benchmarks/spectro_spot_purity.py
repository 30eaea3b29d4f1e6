"""What a recorded spectrometer reading's spot covered, rebuilt in the simulator (issue 19).

The bench counts a reading "away from a boundary" when the truth is one class within 6
capture pixels of the read pixel (`evaluation.scoring.BOUNDARY_PX`, about 5 mm at the
interaction view), but the spectrometer integrates a spot about 4 cm wide at its standoff,
so a reading 5 mm inside a cloth can still be a third the cloth beside it or the table.
This rebuilds each scene of a bench's runs, casts the sensor's cone from the pose the
primitive read from (its `approach_pose` for the map's point and normal, at the recorded
standoff; the dither ring around it is left out), and prints, for the readings the bench
counts as away from boundaries, how much of the spot lay on the true material and how
often the label was right at each share. Scenes are built once per record; a laundry pile's
cloth settles from the cache (`XDG_CACHE_HOME`) or takes a minute the first time.

    python benchmarks/spectro_spot_purity.py OUT [OUT ...] [--family laundry] [--list]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from probefield.sim.scene_builder import build_world
from probefield.sim.surface_probe import probe_spot
from probefield_sdk import InteractionTarget
from probefield_spectro.primitive import HoverAndRead
from probefield_spectro.sensor import FIELD_OF_VIEW_DEG
from probefield_spectro.settings import SpectroSettings

#: Shares of the spot on the true material the readings are binned by.
BINS = ((0.0, 0.8), (0.8, 0.95), (0.95, 1.0 + 1e-9))


def spot_shares(world: Any, entry: dict[str, Any]) -> dict[str, float]:
    """{material or surface: share of the spot's light} for the pose `entry` was read at."""
    standoff = (entry.get("reading") or {}).get("meta", {}).get("standoff_m")
    primitive = HoverAndRead(SpectroSettings() if standoff is None
                                 else SpectroSettings(standoff_m=float(standoff)))
    pose, _ = primitive.approach_pose(InteractionTarget(entry["point"], entry["normal"]))
    hits = probe_spot(world, np.asarray(pose.position), np.asarray(pose.rotation),
                      FIELD_OF_VIEW_DEG)
    share: dict[str, float] = defaultdict(float)
    for hit in hits:
        share[hit.material or hit.object] += hit.weight
    total = sum(share.values()) or 1.0
    return {k: v / total for k, v in share.items()}


def interior_readings(out: Path, family: str | None) -> list[dict[str, Any]]:
    rows = []
    for record in sorted((out / "runs").iterdir()):
        lines, config = record / "interactions.jsonl", record / "config.yaml"
        if not lines.exists() or not config.exists():
            continue
        cfg = yaml.safe_load(config.read_text())
        scene = str(cfg["scene"])
        if family is not None and not scene.startswith(f"gen:{family}:"):
            continue
        entries = [json.loads(line) for line in lines.read_text().splitlines()]
        entries = [e for e in entries if e.get("mode") == "spectro" and e.get("label")
                   and e.get("truth_interior")]
        if not entries:
            continue
        world = build_world(scene, seed=int(cfg.get("seed", 0)))
        for e in entries:
            shares = spot_shares(world, e)
            rows.append({"run": record.name, "index": e["index"], "truth": e["truth"],
                         "label": e["label"]["name"], "own": shares.get(e["truth"], 0.0),
                         "shares": shares})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, nargs="+")
    parser.add_argument("--family", default=None, help="only gen:FAMILY scenes")
    parser.add_argument("--list", action="store_true", help="print every wrong reading")
    args = parser.parse_args()
    rows = [r for out in args.out for r in interior_readings(out, args.family)]
    right = sum(r["truth"] == r["label"] for r in rows)
    print(f"readings away from boundaries (bench's 6 px): {len(rows)}, right {right} "
          f"({right / max(len(rows), 1):.3f})")
    for low, high in BINS:
        sel = [r for r in rows if low <= r["own"] < high]
        ok = sum(r["truth"] == r["label"] for r in sel)
        print(f"  spot {low:.0%}-{min(high, 1.0):.0%} on the true material: {len(sel)} "
              f"readings, right {ok} ({ok / max(len(sel), 1):.3f})")
    if args.list:
        for r in rows:
            if r["truth"] != r["label"]:
                spot = ", ".join(f"{k} {v:.2f}" for k, v in sorted(r["shares"].items(),
                                                                   key=lambda kv: -kv[1]))
                print(f"  {r['run']} #{r['index']}: {r['truth']} -> {r['label']} ({spot})")


if __name__ == "__main__":
    main()
