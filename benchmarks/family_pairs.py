"""Two strategies on one family, from two bench JSONs, paired by scene (issue 19).

`probefield bench report` renders one results.json; the issue's test ("entropy above random
at 10 and 20 interactions with intervals that do not overlap") sometimes needs rows that two
benches ran, e.g. when one strategy's cells were re-run on a later commit that changes
nothing on its path. This prints, per family and at 10 / 20 / the last interaction, each
strategy's mean mIoU with the 95 % t-interval over scenes that the bench uses, whether the
intervals are apart, and the paired difference by scene.

    python benchmarks/family_pairs.py A.json:entropy[:KEY=VALUE] B.json:random \
        [--family gen:laundry]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from probefield.bench.summary import at, ci95, family_of


def scene_scores(spec: str) -> tuple[str, dict[str, tuple[float, float, float]]]:
    """`FILE:STRATEGY[:KEY=VALUE,...]` -> (label, {scene: (mIoU@10, @20, final)})."""
    path, strategy, *rest = spec.split(":", 2)
    wanted = dict(item.split("=", 1) for item in rest[0].split(",")) if rest else None
    runs: dict[str, Any] = json.loads(Path(path).read_text())["runs"]
    out = {}
    for run in runs.values():
        settings = {str(k): str(v) for k, v in run["settings"]}
        if run["strategy"] != strategy or (wanted is not None and settings != wanted):
            continue
        curve = run["metrics"].get("curve", [])
        out[run["scene"]] = (at(curve, "miou", 10), at(curve, "miou", 20),
                             run["metrics"].get("miou"))
    return f"{strategy}{'' if not rest else ' [' + rest[0] + ']'}", out


def interval(values: list[float]) -> tuple[float, float, float]:
    """(mean, low, high): the bench's own 95 % t-interval (`ci95`), so "apart" here is
    the same test the bench's targets make."""
    mean, half = float(np.mean(values)), ci95(values) or 0.0
    return mean, mean - half, mean + half


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", help="FILE:STRATEGY[:KEY=VALUE,...] (the one expected above)")
    parser.add_argument("second", help="FILE:STRATEGY[:KEY=VALUE,...]")
    parser.add_argument("--family", action="append", help="only these families")
    args = parser.parse_args()
    (name_a, a), (name_b, b) = scene_scores(args.first), scene_scores(args.second)
    families = sorted({family_of(s) for s in set(a) & set(b)})
    for family in args.family or families:
        scenes = sorted(s for s in set(a) & set(b) if family_of(s) == family)
        if len(scenes) < 2:
            print(f"{family}: {len(scenes)} scene(s) in both, nothing to compare")
            continue
        print(f"{family}: {name_a} against {name_b}, {len(scenes)} scenes")
        for index, label in enumerate(("@10", "@20", "final")):
            ma, la, ha = interval([a[s][index] for s in scenes])
            mb, lb, hb = interval([b[s][index] for s in scenes])
            diff = [a[s][index] - b[s][index] for s in scenes]
            print(f"  {label:>5}: {ma:.3f} [{la:.3f}, {ha:.3f}] against {mb:.3f} [{lb:.3f}, "
                  f"{hb:.3f}]; intervals {'apart' if la > hb else 'overlap'}; paired "
                  f"{np.mean(diff):+.3f} (sd {np.std(diff, ddof=1):.3f}), first better on "
                  f"{sum(d > 0 for d in diff)} of {len(diff)}")


if __name__ == "__main__":
    main()
