"""Turning a bench's runs into the paper's Table 1, curves, the force tables and the targets."""

from __future__ import annotations

import io
import warnings
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from probefield.bench.grid import Cell
from probefield.evaluation.metrics import interactions_to, robot_time_to

#: Targets of the bench (issue 7): mean over seeds, <= 30 interactions.
MIOU_TARGETS = {"material-objects": 0.91, "laundry-pile": 0.89, "rigidity-mix": 0.91}
#: Targets of the generated families (issue 19): mean final mIoU over their scenes, and
#: the spectrometer's labels right at >= this share of the readings away from boundaries.
FAMILY_TARGETS = {"gen:material": 0.91, "gen:rigidity": 0.91, "gen:laundry": 0.89}
READINGS_RIGHT = 0.95
SEGMENT_GAP_SCENE, SEGMENT_GAP = "laundry-pile", 0.25
CYLINDER_TOLERANCE, BOX_TOLERANCE = 0.10, 0.15
DEMO_LIMIT_S = 300.0
#: The segment baseline's score under the paper's protocol, and its rows' strategy suffix.
PROPAGATED, PROPAGATED_SUFFIX = "propagated_miou", "(propagated)"


def at(curve: Sequence[Mapping[str, Any]], key: str, interactions: int) -> float | None:
    """`key` after `interactions` (the last value before it for a run that stopped early)."""
    value = None
    for point in curve:
        if point["interactions"] <= interactions and point.get(key) is not None:
            value = float(point[key])
    return value


def _mean_std(values: list[float]) -> tuple[float | None, float | None]:
    values = [v for v in values if v is not None and np.isfinite(v)]
    if not values:
        return None, None
    return float(np.mean(values)), float(np.std(values))


def table_rows(results: Mapping[Cell, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per scene and strategy, and for the segment baseline a second row scored
    as the paper scored it (`propagated_miou`: its readings over its segments, no field).
    Generated scenes (`gen:FAMILY:N`) give one row per family instead, over its scenes and
    seeds, with a 95 % interval of the mean."""
    groups: dict[tuple[str, str, tuple[tuple[str, str], ...]],
                 list[tuple[Cell, Mapping[str, Any]]]] = defaultdict(list)
    for cell, metrics in results.items():
        groups[family_of(cell.scene), cell.strategy, cell.settings].append((cell, metrics))
    rows = []
    for (scene, strategy, settings), runs in sorted(groups.items()):
        key = "miou" if any("miou" in m for _, m in runs) else "l1"
        found = [_row(scene, strategy, runs, key)]
        if any(PROPAGATED in m for _, m in runs):
            found.append(_row(scene, f"{strategy} {PROPAGATED_SUFFIX}", runs, PROPAGATED))
        for row in found:
            row["settings"] = dict(settings)
            if scene.startswith(GENERATED):
                row["scenes"] = len({c.scene for c, _ in runs})
                for k in ("final", "at_10", "at_20"):
                    row[f"{k}_ci95"] = ci95(
                        [m.get(key) if k == "final" else at(m.get("curve", []), key,
                                                           int(k[3:]))
                         for _, m in runs])
        rows += found
    return rows


#: How a generated scene's name starts, and its family row's scene column.
GENERATED = "gen:"


def family_of(scene: str) -> str:
    """`gen:material:3` -> `gen:material` (its family's row); other scenes are their own."""
    return ":".join(scene.split(":")[:2]) if scene.startswith(GENERATED) else scene


def ci95(values: list[Any]) -> float | None:
    """The half-width of a 95 % t-interval of the mean (None for fewer than 2 values)."""
    values = [float(v) for v in values if v is not None and np.isfinite(v)]
    if len(values) < 2:
        return None
    from scipy import stats

    return float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1)
                 / np.sqrt(len(values)))


def _row(scene: str, strategy: str, runs: list[tuple[Cell, Mapping[str, Any]]], key: str
         ) -> dict[str, Any]:
    field_map = key != PROPAGATED  # the propagated label image has no confidence or views
    row: dict[str, Any] = {"scene": scene, "strategy": strategy, "mode": runs[0][0].mode,
                           "seeds": len(runs), "metric": key if field_map else "miou"}
    row["final"], row["final_std"] = _mean_std([m.get(key) for _, m in runs])
    for k in (10, 20):  # a run that ended early keeps its last value; a shorter one has none
        row[f"at_{k}"], row[f"at_{k}_std"] = _mean_std(
            [at(m.get("curve", []), key, k) for _, m in runs
             if m.get("status") != "finished" or m.get("interactions", 0) >= k])
    noi = [interactions_to(m.get("curve", []), key, 0.9) if not field_map
           else next(iter((m.get("noi_0.9") or {}).values()), None) for _, m in runs]
    reached = [n for n in noi if n is not None]
    row["noi"] = float(np.mean(reached)) if reached else None
    row["noi_reached"] = len(reached)
    row["noi_median"] = _median_of_reached(noi)
    # the robot's time to the same level (scan included): seconds of motion by the
    # simulator's clock plus the computing the arm waits on (docs/metrics.md)
    row["robot_s_0.9"] = _median_of_reached(
        [robot_time_to(m.get("curve", []), key, 0.9) for _, m in runs])
    # each class's first label: shown on its object one interaction later, pooled
    firsts = [f for _, m in runs for f in (m.get("first_label") or {}).values() if f]
    scored = sum(f["n"] for f in firsts)
    row["first_label_shown"] = sum(f["shown"] for f in firsts) / scored if scored else None
    row["first_labels"] = scored
    row["false_confidence"] = row["heldout"] = None
    if field_map:
        row["false_confidence"], _ = _mean_std([m.get("false_confidence") for _, m in runs])
        row["heldout"], _ = _mean_std([(m.get("heldout") or {}).get(f"{_head(m)}.{key}")
                                       for _, m in runs])
    row["interactions"], _ = _mean_std([m.get("interactions") for _, m in runs])
    row["wall_s"], _ = _mean_std([m.get("wall_s") for _, m in runs])
    # transfer safety per run (a backend with a contact log only): knocks of 5 N or more,
    # and `collision` failures (a planned transfer the backend stopped on contact)
    row["contacts"], _ = _mean_std([(m.get("contacts") or {}).get("over_5n")
                                    for _, m in runs if "contacts" in m])
    row["collisions"], _ = _mean_std([(m.get("failures") or {}).get("collision", 0)
                                      for _, m in runs])
    row["failed"], _ = _mean_std([sum((m.get("failures") or {}).values()) for _, m in runs])
    # the converter's labels against the truth at the read spot, away from boundaries,
    # pooled over the runs' readings
    scored = [r for _, m in runs for r in (m.get("readings") or {}).values()
              if r.get("interior_n")]
    right = sum(r["interior_accuracy"] * r["interior_n"] for r in scored)
    total = sum(r["interior_n"] for r in scored)
    row["readings_right"] = right / total if total else None
    return row


def _median_of_reached(values: list[float | None]) -> float | None:
    """The median with a run that never got there (None) counted as later than any; None
    where half the runs or more never got there."""
    if not values:
        return None
    median = float(np.median([np.inf if v is None else v for v in values]))
    return median if np.isfinite(median) else None


def _head(metrics: Mapping[str, Any]) -> str:
    return next(iter(metrics.get("heads") or {"": None}))


def _fmt(value: float | None, std: float | None = None, digits: int = 3) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}f}" + (f" ± {std:.{digits}f}" if std is not None else "")


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The table; a bench with `--set` sweeps gains a column per swept field. A generated
    family's row gives its mean with the 95 % interval in brackets (the others: ± std)."""
    swept = sorted({k for r in rows for k in r.get("settings") or {}})
    lines = ["| scene | mode | strategy | " + "".join(f"{k} | " for k in swept)
             + "seeds | metric | final | @10 | @20 | NoI@0.9 | robot s to 0.9 "
             "| first label shown | false conf. | held-out | readings right | interactions "
             "| failed/run | knocks/run | collisions/run | wall s |",
             "| --- | --- | --- | " + "--- | " * len(swept)
             + "--- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
             "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        noi = (f"{r['noi']:.1f} ({r['noi_reached']}/{r['seeds']})" if r["noi"] is not None
               else f"- (0/{r['seeds']})")
        if r.get("noi_median") is not None:
            noi += f", median {r['noi_median']:g}"
        values = "".join(f"{(r.get('settings') or {}).get(k, '-')} | " for k in swept)
        runs = f"{r['seeds']} ({r['scenes']} scenes)" if "scenes" in r else f"{r['seeds']}"
        lines.append(
            f"| {r['scene']} | {r['mode']} | {r['strategy']} | {values}{runs} | "
            f"{r['metric']} | "
            f"{_spread(r, 'final')} | {_spread(r, 'at_10')} | {_spread(r, 'at_20')} | {noi} | "
            f"{_fmt(r.get('robot_s_0.9'), digits=0)} | {_first_shown(r)} | "
            f"{_fmt(r['false_confidence'])} | {_fmt(r['heldout'])} | "
            f"{_fmt(r.get('readings_right'))} | {_fmt(r['interactions'], digits=1)} | "
            f"{_fmt(r.get('failed'), digits=1)} | "
            f"{_fmt(r.get('contacts'), digits=1)} | {_fmt(r.get('collisions'), digits=1)} | "
            f"{_fmt(r['wall_s'], digits=0)} |")
    return "\n".join(lines)


def _first_shown(row: Mapping[str, Any]) -> str:
    share = row.get("first_label_shown")
    return "-" if share is None else f"{share:.0%} of {row['first_labels']}"


def _spread(row: Mapping[str, Any], key: str) -> str:
    value = row[key]
    if value is None or f"{key}_ci95" not in row:
        return _fmt(value, row.get(f"{key}_std"))
    ci = row[f"{key}_ci95"]
    return _fmt(value) + ("" if ci is None else f" [{value - ci:.3f}, {value + ci:.3f}]")


def targets(rows: list[dict[str, Any]], force: Mapping[str, Any] | None,
            demo_wall_s: float | None) -> list[tuple[str, bool | None, str]]:
    """(target, passed or None when not measured, the figure) for each bench target; with
    `--set` sweeps, the grid's targets once per combination, named by it."""
    combos: dict[tuple[tuple[str, Any], ...], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        combos[tuple(sorted((r.get("settings") or {}).items()))].append(r)
    if len(combos) > 1 or (combos and next(iter(combos))):
        out = []
        for combo, group in combos.items():
            name = "[" + ", ".join(f"{k}={v}" for k, v in combo) + "] "
            out += [(name + n, p, f) for n, p, f in _grid_targets(group)]
        return out + _other_targets(force, demo_wall_s)
    return _grid_targets(rows) + _other_targets(force, demo_wall_s)


def _grid_targets(rows: list[dict[str, Any]]) -> list[tuple[str, bool | None, str]]:
    by = {(r["scene"], r["strategy"]): r for r in rows}
    benched = {r["scene"] for r in rows}
    out: list[tuple[str, bool | None, str]] = []
    for scene, bar in MIOU_TARGETS.items():
        if scene not in benched:  # a bench of other scenes says nothing of this one
            continue
        row = by.get((scene, "entropy"))
        value = None if row is None else row["final"]
        out.append((f"{scene}: entropy mIoU >= {bar}", None if value is None else value >= bar,
                    _fmt(value)))
    for family, bar in FAMILY_TARGETS.items():
        row = by.get((family, "entropy"))
        if row is not None:
            out.append((f"{family}: entropy mIoU >= {bar} (mean over its scenes)",
                        None if row["final"] is None else row["final"] >= bar,
                        _spread(row, "final")))
    for scene in sorted({r["scene"] for r in rows}):
        e, r = by.get((scene, "entropy")), by.get((scene, "random"))
        if e is None or r is None or e["metric"] != "miou":
            continue
        for k in (10, 20):
            if e[f"at_{k}"] is None or r[f"at_{k}"] is None:
                continue
            if scene.startswith(GENERATED):  # over many scenes: the intervals must part
                e_ci, r_ci = e.get(f"at_{k}_ci95") or 0.0, r.get(f"at_{k}_ci95") or 0.0
                out.append((f"{scene}: entropy above random at {k}, 95 % intervals apart",
                            e[f"at_{k}"] - e_ci > r[f"at_{k}"] + r_ci,
                            f"{_spread(e, f'at_{k}')} vs {_spread(r, f'at_{k}')}"))
                continue
            out.append((f"{scene}: entropy above random at {k}", e[f"at_{k}"] > r[f"at_{k}"],
                        f"{e[f'at_{k}']:.3f} vs {r[f'at_{k}']:.3f}"))
    for row in rows:
        if row["scene"].startswith(GENERATED) and row["mode"] == "spectro" \
                and row.get("readings_right") is not None:
            out.append((f"{row['scene']} {row['strategy']}: spectrometer labels right away "
                        f"from boundaries >= {READINGS_RIGHT:.0%}",
                        row["readings_right"] >= READINGS_RIGHT,
                        f"{row['readings_right']:.1%}"))
    e = by.get((SEGMENT_GAP_SCENE, "entropy"))
    s = by.get((SEGMENT_GAP_SCENE, "segment"))
    p = by.get((SEGMENT_GAP_SCENE, f"segment {PROPAGATED_SUFFIX}"))
    baseline = p if p is not None and p["final"] is not None else s
    if e is not None and baseline is not None and e["final"] is not None \
            and baseline["final"] is not None:
        figure = f"{baseline['final']:.3f} vs {e['final']:.3f}"
        if baseline is p and s is not None and s["final"] is not None:
            figure += f" (segment labels through the field: {s['final']:.3f})"
        out.append((f"{SEGMENT_GAP_SCENE}: segment >= {SEGMENT_GAP} below entropy",
                    e["final"] - baseline["final"] >= SEGMENT_GAP, figure))
    return out


def heavy_boxes(force: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The heavy-box checks of a bench, one per seed (a bench from before seeds: its one)."""
    box = force.get("heavy_box")
    if not box:
        return []
    return list(box) if isinstance(box, list) else [{"seed": 0, **box}]


def _other_targets(force: Mapping[str, Any] | None, demo_wall_s: float | None
                   ) -> list[tuple[str, bool | None, str]]:
    out: list[tuple[str, bool | None, str]] = []
    if force:
        cylinders = force.get("cylinders", [])
        measured = [c["relative_error"] for c in cylinders if c.get("relative_error") is not None]
        missing = [c for c in cylinders if c.get("relative_error") is None]
        if cylinders:
            seeds = len({c.get("seed", 0) for c in cylinders})
            over = f" over {seeds} seeds" if seeds > 1 else ""
            figure = f"worst {max(measured):.1%}{over}" if measured else "none measured"
            if missing:  # a push that failed is not a pass
                figure += f"; {len(missing)} not measured"
            out.append((f"cylinders within {CYLINDER_TOLERANCE:.0%} of mu m g",
                        bool(measured) and not missing and max(measured) <= CYLINDER_TOLERANCE,
                        figure))
        boxes = heavy_boxes(force)
        errors = [b.get("mean_relative_error") for b in boxes]
        if boxes:
            # every seed, not their mean: a mean hides the seed whose pushes landed badly
            scored = [e for e in errors if e is not None]
            figure = "mean error " + " / ".join(
                "-" if e is None else f"{e:.1%}" for e in errors)
            figure += f" (seed{'s' if len(boxes) > 1 else ''} " + ", ".join(
                str(b.get("seed", 0)) for b in boxes) + ")"
            out.append((f"heavy-box profile within {BOX_TOLERANCE:.0%} of the model on "
                        "every seed", None if not scored else (
                            len(scored) == len(errors) and max(scored) <= BOX_TOLERANCE),
                        figure))
    if demo_wall_s is not None:
        out.append(("default demo under 5 minutes", demo_wall_s <= DEMO_LIMIT_S,
                    f"{demo_wall_s:.0f} s"))
    return out


def force_markdown(force: Mapping[str, Any]) -> str:
    lines = []
    cylinders = force.get("cylinders") or []
    if cylinders:
        lines += ["| cylinder | seed | mass kg | measured N | mu m g N | error |",
                  "| --- | --- | --- | --- | --- | --- |"]
        lines += [f"| {c['object']} | {c.get('seed', 0)} | {c.get('mass_kg', '-')} | "
                  + (f"{c['measured_n']:.3f} | {c['expected_n']:.3f} | "
                     f"{c['relative_error']:.1%} |" if c.get("measured_n") is not None
                     else f"not measured: {c.get('error')} | - | - |")
                  for c in cylinders]
    generated = force.get("generated") or []
    if generated:
        measured = [g for g in generated if g.get("relative_error") is not None]
        lines += ["", "Generated stiction scenes, one push per free box or cylinder at the side "
                  "facing the robot, against the quasi-static model of its support contacts:",
                  "", "| scene | object | mass kg | measured N | model N | error |",
                  "| --- | --- | --- | --- | --- | --- |"]
        lines += [f"| {g['scene']} | {g['object']} | {g.get('mass_kg', '-')} | "
                  + (f"{g['measured_n']:.2f} | {g['expected_n']:.2f} | "
                     f"{g['relative_error']:.1%} |" if g.get("relative_error") is not None
                     else f"not measured: {g.get('error')} | - | - |")
                  for g in generated]
        if measured:
            errors = sorted(g["relative_error"] for g in measured)
            lines += ["", f"{len(measured)} of {len(generated)} measured; median error "
                      f"{errors[len(errors) // 2]:.1%}, within 15 % in "
                      f"{sum(e <= 0.15 for e in errors)} of {len(errors)}."]
    boxes = heavy_boxes(force)
    if boxes:
        seeds = [b.get("seed", 0) for b in boxes]
        pushes = max(len(b["pushes"]) for b in boxes)
        lines += ["", f"Heavy box, stiction rendered along the pushed face after {pushes} "
                  "pushes, per seed (box frame y, m; the 5 kg mass at +0.12):", "",
                  "| y m | model N | " + " | ".join(f"seed {s} N" for s in seeds) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in seeds) + " |"]
        for i, b in enumerate(max((box["bins"] for box in boxes), key=len)):
            cells = []
            for box in boxes:
                mine = box["bins"][i] if i < len(box["bins"]) else {"rendered_n": None}
                cells.append("-" if mine["rendered_n"] is None else
                             f"{mine['rendered_n']:.2f} ({mine['relative_error']:.0%})")
            lines.append(f"| {b['y_m']:+.2f} | {b['model_n']:.2f} | " + " | ".join(cells) + " |")
        lines += ["", "| seed | pushes at y m (measured N / model N) | mean error |",
                  "| --- | --- | --- |"]
        for box in boxes:
            where = ", ".join(f"{p['y_m']:+.3f} ({p['measured_n']:.2f} / {p['model_n']:.2f})"
                              for p in box["pushes"])
            error = box.get("mean_relative_error")
            if box.get("error"):
                where = f"the check failed: {box['error']}"
            lines.append(f"| {box.get('seed', 0)} | {where} | "
                         f"{'-' if error is None else format(error, '.1%')} |")
    return "\n".join(lines).lstrip("\n")  # a check that is absent leaves no blank line


def curves_png(results: Mapping[Cell, Mapping[str, Any]], scene: str) -> bytes | None:
    """mIoU and false confidence against interactions, mean and spread over seeds; and,
    where the records keep robot time, each run's mIoU against it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {c: m for c, m in results.items() if c.scene == scene}
    if not runs or not any("miou" in m for m in runs.values()):
        return None
    timed = any("robot_s" in p for m in runs.values() for p in m.get("curve", []))
    fig, axes = plt.subplots(1, 3 if timed else 2, figsize=(15 if timed else 10, 3.6))
    for colour, (strategy, settings) in enumerate(
            sorted({(c.strategy, c.settings) for c in runs})):
        curves = [m.get("curve", []) for c, m in runs.items()
                  if (c.strategy, c.settings) == (strategy, settings)]
        label = strategy + (" [" + ", ".join(f"{k}={v}" for k, v in settings) + "]"
                            if settings else "")
        top = max((p["interactions"] for curve in curves for p in curve), default=0)
        xs = np.arange(top + 1)
        for ax, key in zip(axes[:2], ("miou", "false_confidence"), strict=True):
            values = np.array([[np.nan if (v := at(curve, key, int(x))) is None else v
                                for x in xs] for curve in curves])
            with warnings.catch_warnings():  # steps no run reached stay empty
                warnings.simplefilter("ignore", RuntimeWarning)
                mean, std = np.nanmean(values, 0), np.nanstd(values, 0)
            ax.plot(xs, mean, label=label, color=f"C{colour}")
            ax.fill_between(xs, mean - std, mean + std, alpha=0.2, color=f"C{colour}")
        if timed:  # one line per run: seeds do not share their robot times
            for k, curve in enumerate(curves):
                points = [p for p in curve if "robot_s" in p and p.get("miou") is not None]
                axes[2].plot([p["robot_s"] / 60 for p in points],
                             [p["miou"] for p in points], color=f"C{colour}", lw=1,
                             label=label if k == 0 else None)
    titles = ("mIoU", "false confidence", "mIoU against robot time")
    for ax, title in zip(axes, titles, strict=False):
        ax.set_title(f"{scene}: {title}")
        ax.set_xlabel("interactions")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend()
    if timed:
        axes[2].set_xlabel("robot minutes (motion by the simulator's clock + computing)")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()
