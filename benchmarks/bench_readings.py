"""What the readings of a finished bench said against the truth at the read spot (issue 19).

A family's map can only be as right as its labels: this prints, per family (or public
scene) and strategy, how many readings were right, away from boundaries and in all, and the
commonest confusions (truth -> label, with their mean confidence), and for pokes on springs
near the 1000 N/m threshold the measured slope against the declared stiffness, and for
spectrometer readings away from boundaries the gain the spot delivered (mean NIR
reflectance over the true material's base curve: 1 is a flat top filling the spot at the
nominal standoff). It reads the bench's run records (OUT/runs/*/interactions.jsonl) and the
scenes they name.

With `--relabel` every spectrometer reading is labelled again from its recorded raw counts
by the spectro converter installed now, so a change of calibration or classifier is scored
on the very readings a bench took (the loop's later choices, which the new labels would
have changed, are not replayed).

    python benchmarks/bench_readings.py bench/families [--relabel] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from probefield.scenes.loading import load_scene
from probefield_sdk import Trace
from probefield_spectro.calibration_data import read_calibration_csv, shipped_csv
from probefield_spectro.classifier import NIR_FROM, ReferenceCorrection
from probefield_spectro.converter import MaterialConverter
from probefield_spectro.reflectance import known_materials, reflectance


def scene_name(config: dict[str, Any]) -> str:
    return str(config["scene"])


def family(scene: str) -> str:
    parts = scene.split(":")
    return ":".join(parts[:2]) if scene.startswith("gen:") else scene


class SpectroReadings:
    """Relabels recorded spectrometer traces and measures the gain each delivered."""

    def __init__(self, relabel: bool) -> None:
        self.converter = MaterialConverter() if relabel else None
        calibration = read_calibration_csv(shipped_csv())
        self.reflectance = ReferenceCorrection(np.asarray(calibration.dark),
                                               np.asarray(calibration.white))

    def counts(self, record: Path, entry: dict[str, Any]) -> np.ndarray | None:
        if entry.get("mode") != "spectro" or not entry.get("trace_file"):
            return None
        with np.load(record / entry["trace_file"]) as trace:
            return np.asarray(trace["counts"], dtype=float)

    def label(self, counts: np.ndarray) -> dict[str, Any]:
        assert self.converter is not None
        trace = Trace(mode="spectro")
        trace.add("counts", counts, "counts")
        label = self.converter.convert(trace)
        return {"name": label.detail["material"], "confidence": float(label.confidence)}

    def gain(self, counts: np.ndarray, truth: str) -> float:
        level = self.reflectance.transform(counts.mean(axis=0)[None])[0, NIR_FROM:].mean()
        return float(level / reflectance(truth)[NIR_FROM:].mean())


def summarise(out: Path, relabel: bool = False) -> dict[str, Any]:
    groups: dict[tuple[str, str], dict[str, Any]] = defaultdict(
        lambda: {"readings": 0, "right": 0, "interior": 0, "interior_right": 0,
                 "confusions": Counter(), "confidence": defaultdict(list), "springs": [],
                 "gains": defaultdict(list)})
    spectro = SpectroReadings(relabel)
    for record in sorted((out / "runs").iterdir()):
        config_path = record / "config.yaml"
        lines = record / "interactions.jsonl"
        if not config_path.exists() or not lines.exists():
            continue
        config = yaml.safe_load(config_path.read_text())
        scene = load_scene(scene_name(config)).scene
        stiffness = {o.name: o.physics.stiffness_n_per_m for o in scene.objects}
        group = groups[family(scene_name(config)), _strategy(config)]
        for line in lines.read_text().splitlines():
            entry = json.loads(line)
            label, truth = entry.get("label"), entry.get("truth")
            if not entry.get("success") or label is None or truth is None \
                    or isinstance(truth, float):
                continue
            counts = spectro.counts(record, entry)
            if counts is not None and relabel:
                label = spectro.label(counts)
            right = label["name"] == truth
            if counts is not None and entry.get("truth_interior") \
                    and truth in known_materials():
                group["gains"][truth].append(spectro.gain(counts, truth))
            group["readings"] += 1
            group["right"] += right
            if entry.get("truth_interior"):
                group["interior"] += 1
                group["interior_right"] += right
            if not right:
                group["confusions"][f"{truth} -> {label['name']}"] += 1
                group["confidence"][f"{truth} -> {label['name']}"].append(label["confidence"])
            slope = (label.get("detail") or {}).get("slope_n_per_m")
            if slope is not None:
                spring = _spring_under(scene, entry["point"], stiffness)
                if spring is not None and 700.0 <= spring <= 1500.0:
                    group["springs"].append((spring, slope, label["name"], truth))
    return {f"{fam} / {strategy}": _row(g) for (fam, strategy), g in sorted(groups.items())}


def _strategy(config: dict[str, Any]) -> str:
    """The strategy with its options, so cells of a bench that swept them stay apart."""
    options = config.get("strategy_options") or {}
    named = ", ".join(f"{k}={v}" for k, v in sorted(options.items()))
    return str(config.get("strategy")) + (f" ({named})" if named else "")


def _spring_under(scene: Any, point: list[float], stiffness: dict[str, float | None]
                  ) -> float | None:
    """The declared stiffness of the spring-topped box or cylinder whose outline holds the
    read point (horizontally, 1 cm slack), if any."""
    p = np.asarray(point, dtype=float)
    for obj in scene.objects:
        k = stiffness.get(obj.name)
        if k is None or obj.shape.kind not in ("box", "cylinder"):
            continue
        centre = np.asarray(obj.pose.position, dtype=float)
        reach = (max(obj.shape.size[:2]) / 2 * np.sqrt(2) if obj.shape.kind == "box"
                 else obj.shape.radius)
        if np.linalg.norm(p[:2] - centre[:2]) <= reach + 0.01:
            return float(k)
    return None


def _share(a: int, b: int) -> float | None:
    return round(a / b, 3) if b else None


def _row(g: dict[str, Any]) -> dict[str, Any]:
    return {
        "readings": g["readings"], "right": _share(g["right"], g["readings"]),
        "interior_readings": g["interior"],
        "interior_right": _share(g["interior_right"], g["interior"]),
        "confusions": [{"pair": pair, "count": n,
                        "mean_confidence": round(float(np.mean(g["confidence"][pair])), 2)}
                       for pair, n in g["confusions"].most_common(6)],
        "near_threshold_springs": [
            {"declared_n_per_m": round(k, 1), "measured_n_per_m": round(s, 1),
             "read": read, "truth": truth} for k, s, read, truth in g["springs"]],
        "spectro_gain_5_50_95": {
            material: [round(float(v), 3) for v in np.percentile(gains, [5, 50, 95])]
            for material, gains in sorted(g["gains"].items())},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bench", type=Path, help="a finished bench's --out folder")
    parser.add_argument("--relabel", action="store_true",
                        help="label spectrometer readings again with the installed converter")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    rows = summarise(args.bench, args.relabel)
    for name, row in rows.items():
        print(f"{name}: {row['right']} of {row['readings']} readings right "
              f"({row['interior_right']} of {row['interior_readings']} away from boundaries)")
        for c in row["confusions"]:
            print(f"    {c['pair']}: {c['count']} (mean confidence {c['mean_confidence']})")
        springs = row["near_threshold_springs"]
        if springs:
            ratios = [s["measured_n_per_m"] / s["declared_n_per_m"] for s in springs]
            wrong = sum(s["read"] != s["truth"] for s in springs)
            print(f"    pokes on springs of 700-1500 N/m: {len(springs)}, measured/declared "
                  f"median {np.median(ratios):.2f}, {wrong} on the wrong side of 1000 N/m")
        for material, (low, mid, high) in row["spectro_gain_5_50_95"].items():
            print(f"    spectro gain on {material} (5/50/95 %): {low} / {mid} / {high}")
    if args.json is not None:
        args.json.write_text(json.dumps({"bench": str(args.bench), "relabel": args.relabel,
                                         "groups": rows}, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
