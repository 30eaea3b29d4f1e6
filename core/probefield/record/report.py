"""`probefield report DIR`: one self-contained HTML page of a run record.

Everything is embedded (PNG as base64 data URIs), so the page can be mailed or archived
alone. The metric curves are drawn with matplotlib from `metrics.json`; the table lists
every interaction from `interactions.jsonl` with its label or failure reason, its
confidence and the converter's `detail` (what it measured on the way: a fitted slope, a
peak force), which is what a person checks a surprising label against. Each interaction's
reading is drawn as an inline SVG from its trace, the same plot the viewer shows.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any

from probefield.record.interaction import Interaction
from probefield.record.reading_plots import declared_plot, plot_svg, reading_plot
from probefield.record.run_record import IMAGES, RecordError, RunRecord, atomic_write

CURVE_KEYS = ("miou", "false_confidence", "l1", "relative_error")


def _data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()


def curves_png(curve: list[dict[str, Any]], title: str = "") -> bytes | None:
    """The metrics after each interaction, one panel per metric (None if there are none)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({k for point in curve for k in point
                   if "." in k and k.split(".", 1)[1] in CURVE_KEYS})
    if not keys:
        return None
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.2), squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        xs = [p["interactions"] for p in curve if p.get(key) is not None]
        ys = [p[key] for p in curve if p.get(key) is not None]
        ax.plot(xs, ys, marker="o", markersize=3)
        ax.set_xlabel("interactions")
        ax.set_title(key)
        ax.grid(alpha=0.3)
        if key.endswith(("miou", "false_confidence")):
            ax.set_ylim(0, 1)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    return html.escape(str(value))


def _detail_value(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        shown = ", ".join(_detail_value(v) for v in value[:4])
        return f"[{shown}{', ...' if len(value) > 4 else ''}]"
    if isinstance(value, dict):
        return "{...}"
    return str(value)


def detail_text(detail: dict[str, Any], limit: int | None = None) -> str:
    """A label's detail as 'key value; key value' (plain text), the first `limit` entries
    of plain values only when given (for a one-line progress display)."""
    items = list(detail.items())
    if limit is not None:
        items = [(k, v) for k, v in items
                 if isinstance(v, (int, float, bool, str)) and len(str(v)) <= 24][:limit]
    return "; ".join(f"{key} {_detail_value(value)}" for key, value in items)


def label_caption(entry: Interaction) -> str:
    """What the interaction gave, for a person: label, confidence and detail, or failure."""
    if entry.success and entry.label is not None:
        text = f"{entry.label.name} (confidence {entry.label.confidence:.2f})"
        detail = detail_text(entry.label.detail)
        return f"{text}: {detail}" if detail else text
    return f"failed: {entry.reason}" + (f" ({entry.message})" if entry.message else "")


def write_report(root: str | Path, out: str | Path | None = None) -> Path:
    record = RunRecord.open(root)
    metrics = record.metrics()
    if metrics is None:
        raise RecordError(f"{record.root} has no metrics.json yet: the run has not finished "
                          "its scan")
    entries = record.interactions()
    title = (f"probefield run: {metrics.get('scene')} / {'+'.join(metrics.get('modes', []))} / "
             f"{metrics.get('strategy')}")
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             "</title><style>body{font-family:sans-serif;margin:2em;max-width:1400px}"
             "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;"
             "padding:3px 6px}img{max-width:100%}.fail{color:#b00}"
             ".detail{font-size:12px;max-width:40em}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    summary = {k: metrics[k] for k in ("status", "interactions", "successes", "wall_s",
                                       "robot_s", "rescans", "miou", "false_confidence", "l1",
                                       "relative_error") if k in metrics}
    summary.update({f"noi@0.9 {h}": v for h, v in (metrics.get("noi_0.9") or {}).items()})
    summary.update({f"robot s to 0.9 {h}": v
                    for h, v in (metrics.get("robot_s_0.9") or {}).items()})
    summary.update({f"held-out {k}": v for k, v in (metrics.get("heldout") or {}).items()})
    parts.append("<table>" + "".join(f"<tr><th>{html.escape(str(k))}</th><td>{_fmt(v)}</td></tr>"
                                     for k, v in summary.items()) + "</table>")
    png = curves_png(metrics.get("curve", []))
    if png is not None:
        parts.append(f"<h2>Metrics after each interaction</h2><img src='{_data_uri(png)}'>")
    montage = record.root / "montage.png"
    if montage.exists():
        parts.append(f"<h2>Final map</h2><img src='{_data_uri(montage.read_bytes())}'>")
    parts.append("<h2>Interactions</h2><table><tr><th>#</th><th>mode</th><th>pixel</th>"
                 "<th>point (m)</th><th>result</th><th>confidence</th><th>detail</th>"
                 "<th>metrics after</th></tr>")
    for e in entries:
        measured = e.success and e.label is not None
        result = (html.escape(e.label.name) if measured and e.label
                  else f"<span class='fail'>failed: {html.escape(str(e.reason))}</span>")
        confidence = _fmt(e.label.confidence) if e.label else ""
        detail = (html.escape(detail_text(e.label.detail)) if measured and e.label
                  else html.escape(e.message or ""))
        after = ", ".join(f"{k} {_fmt(v)}" for k, v in e.metrics.items()
                          if "." in k and v is not None)
        point = ", ".join(f"{x:.3f}" for x in e.point)
        parts.append(f"<tr><td>{e.index}</td><td>{html.escape(e.mode)}</td>"
                     f"<td>{list(e.pixel)}</td><td>{point}</td><td>{result}</td>"
                     f"<td>{confidence}</td><td class='detail'>{detail}</td><td>{after}</td>"
                     "</tr>")
    parts.append("</table><h2>Each interaction</h2><p>Each reading as the mode plots it "
                 "(the viewer's plot), and the map after it: camera image, uncertainty, "
                 "prediction, truth where the simulator knows it; legends beneath.</p>")
    plots = {mode: declared_plot(mode) for mode in {e.mode for e in entries}}
    for e in entries:
        image = record.root / IMAGES / f"{e.index:04d}.png"
        plot = reading_plot(e, record.root, plots[e.mode])
        parts.append(f"<div class='interaction' id='interaction-{e.index}'>"
                     f"<p><b>#{e.index} {html.escape(e.mode)}</b>: "
                     f"{html.escape(label_caption(e))}</p>")
        if plot is not None:
            parts.append(plot_svg(plot))
        if image.exists():
            parts.append(f"<img src='{_data_uri(image.read_bytes())}'>")
        parts.append("</div>")
    parts.append("</body></html>")
    path = Path(out) if out is not None else record.root / "report.html"
    atomic_write(path, "\n".join(parts).encode())
    return path
