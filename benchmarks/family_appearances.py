"""How many readings a generated scene needs at least, against how many a bench took.

The field spreads a reading to what looks alike (its trunk is shared with colour and
geometry), so one reading can label every object of one look, but never an object that
looks different, and it labels a look-alike of another class wrong. A scene whose colours
follow its classes needs a reading per class; one whose colours mislead needs one per
distinct (class, look) pair. This prints, per generated scene of a bench JSON, its objects,
its classes, its distinct looks (colour and texture) and (class, look) pairs, and the
bench's NoI@0.9 and final mIoU for one strategy: where NoI tracks the pairs, the family's
NoI is set by the scenes, not the selector (issue 21's family bar is 1.5 x the public goal).

    python benchmarks/family_appearances.py docs/results/issue21_overhead_families.json \
        [--strategy reach]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from probefield.scenes.loading import load_scene
from probefield.scenes.schema import SceneObject
from probefield.sim.ground_truth import object_class

#: The scene property each family's mode maps.
FAMILY_PROPERTY = {"material": "material", "laundry": "material", "rigidity": "rigidity"}


def look(obj: SceneObject) -> tuple[Any, ...]:
    """What the camera tells objects apart by: colour and texture (shape aside)."""
    a = obj.appearance
    texture = None if a.texture is None else (a.texture.kind, a.texture.color2)
    return (a.color, texture)


def scene_counts(scene_name: str) -> dict[str, int]:
    scene = load_scene(scene_name).scene
    family = scene_name.split(":")[1]
    prop = FAMILY_PROPERTY[family]
    classes = [object_class(scene.properties[prop], o) for o in scene.objects]
    looks = [look(o) for o in scene.objects]
    return {"objects": len(scene.objects), "classes": len(set(classes)),
            "looks": len(set(looks)), "pairs": len(set(zip(classes, looks, strict=True)))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--strategy", default="reach")
    args = parser.parse_args()
    runs = json.loads(args.results.read_text())["runs"].values()
    rows: dict[str, list[tuple[dict[str, int], Any, Any]]] = {}
    for run in sorted(runs, key=lambda r: (r["scene"].split(":")[1], int(r["scene"].split(":")[2])
                                           if r["scene"].startswith("gen:") else 0)):
        if run["strategy"] != args.strategy or not run["scene"].startswith("gen:"):
            continue
        noi = run["metrics"].get("noi_0.9")
        noi = next(iter(noi.values())) if isinstance(noi, dict) else noi
        family = run["scene"].split(":")[1]
        if family not in FAMILY_PROPERTY:
            continue
        rows.setdefault(family, []).append((scene_counts(run["scene"]), noi,
                                            run["metrics"].get("miou")))
        counts = rows[family][-1][0]
        print(f"{run['scene']:<16} objects {counts['objects']:>2}  classes {counts['classes']}  "
              f"looks {counts['looks']:>2}  (class, look) pairs {counts['pairs']:>2}  "
              f"NoI@0.9 {noi if noi is not None else 'never':>5}  "
              f"final {run['metrics'].get('miou'):.3f}")
    for family, items in rows.items():
        pairs = [c["pairs"] for c, _, _ in items]
        # a run that never reached 0.9 counts as above every run that did
        nois = [np.inf if n is None else n for _, n, _ in items]
        reached = sum(1 for _, n, _ in items if n is not None)
        under = sum(1 for c, n, _ in items if n is not None and n < c["pairs"])
        print(f"{family}: median (class, look) pairs {np.median(pairs):g}, median NoI@0.9 "
              f"{np.median(nois):g} ({reached}/{len(items)} reached, a run that never did "
              f"counted as the highest); NoI below the pairs on {under} of {len(items)} scenes")


if __name__ == "__main__":
    main()
