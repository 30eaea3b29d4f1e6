"""What an interaction measured, as one plot: the viewer's panel and the report's figure.

The mode says which channels of its trace show the reading (`ModeManifest.reading_plot`:
force against displacement for a poke, force against time for a push, counts against
wavelength for the spectrometer); a mode that does not say gets its first 1-D channel
against time, or against the sample index.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Samples a plotted series keeps: a 1 kHz poke trace has thousands, a browser or an SVG
#: needs a few hundred to show its shape.
MAX_POINTS = 400


@dataclass
class ReadingPlot:
    """x and one or more y series of one reading, with names and units."""

    x: NDArray[np.float64]
    ys: list[NDArray[np.float64]]
    x_name: str
    x_unit: str
    y_name: str
    y_unit: str

    @property
    def title(self) -> str:
        return f"{self.y_name} ({self.y_unit}) against {self.x_name} ({self.x_unit})"


def declared_plot(mode_id: str) -> tuple[str, str] | None:
    """The installed mode's `reading_plot` (None: not declared, or not installed here)."""
    from probefield.plugin_host import shared_registry
    from probefield_sdk.registry import UnknownMode

    try:
        return shared_registry().get(mode_id).manifest.reading_plot
    except UnknownMode:
        return None


def _unit(entry: Any, channel: str) -> str:
    summary = (entry.reading or {}).get(channel)
    return str(summary.get("unit", "")) if isinstance(summary, dict) else ""


def _thin(x: NDArray, ys: list[NDArray]) -> tuple[NDArray, list[NDArray]]:
    if len(x) <= MAX_POINTS:
        return x, ys
    keep = np.unique(np.linspace(0, len(x) - 1, MAX_POINTS).round().astype(int))
    return x[keep], [y[keep] for y in ys]


def reading_plot(entry: Any, record_root: Path, plot: tuple[str, str] | None
                 ) -> ReadingPlot | None:
    """The plot of `entry`'s trace (None: no trace, or none of the named channels)."""
    if not entry.trace_file:
        return None
    path = Path(record_root) / entry.trace_file
    if not path.exists():
        return None
    with np.load(path) as trace:
        channels = {name: np.asarray(trace[name], float) for name in trace.files}
    if plot is None:
        flat = [n for n, v in channels.items() if v.ndim == 1 and n != "time"]
        if not flat:
            return None
        plot = ("time", flat[0]) if "time" in channels else ("sample", flat[0])
    x_name, y_name = plot
    if y_name not in channels:
        return None
    y = channels[y_name]
    if x_name in channels:
        x = channels[x_name]
    else:
        x = np.arange(y.shape[-1], dtype=float)
        x_name = "sample"
    # a 2-D channel is several readings of one spectrum (rows) or samples of a vector
    if y.ndim == 1:
        ys = [y]
    elif y.shape[1] == len(x):
        ys = list(y)  # rows along x
    else:
        ys = list(y.T)  # columns along x
    if any(len(s) != len(x) for s in ys):
        return None
    x, ys = _thin(x, ys)
    return ReadingPlot(x, ys, x_name, _unit(entry, x_name), y_name, _unit(entry, y_name))


def plot_svg(plot: ReadingPlot, width: int = 360, height: int = 200) -> str:
    """The plot as a small inline SVG (axes with their ranges, one polyline per series), so
    the static report needs no plotting library and no network."""
    left, right, top, bottom = 48, 8, 18, 30
    w, h = width - left - right, height - top - bottom
    x0, x1 = float(np.min(plot.x)), float(np.max(plot.x))
    allys = np.concatenate(plot.ys)
    y0, y1 = float(np.min(allys)), float(np.max(allys))
    x1 = x1 if x1 > x0 else x0 + 1.0
    y1 = y1 if y1 > y0 else y0 + 1.0
    colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd"]
    lines = []
    for k, y in enumerate(plot.ys):
        px = left + (plot.x - x0) / (x1 - x0) * w
        py = top + h - (y - y0) / (y1 - y0) * h
        points = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(px, py, strict=True))
        lines.append(f'<polyline fill="none" stroke="{colours[k % len(colours)]}" '
                     f'stroke-width="1.5" points="{points}"/>')
    title = html.escape(plot.title)
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'class="reading-plot"><title>{title}</title>'
        f'<rect x="{left}" y="{top}" width="{w}" height="{h}" fill="white" stroke="#999"/>'
        + "".join(lines)
        + f'<text x="{left}" y="{height - 8}" font-size="11">{x0:.3g}</text>'
        f'<text x="{left + w}" y="{height - 8}" font-size="11" text-anchor="end">'
        f'{x1:.3g}</text>'
        f'<text x="{left + w / 2}" y="{height - 8}" font-size="11" text-anchor="middle">'
        f'{html.escape(plot.x_name)} ({html.escape(plot.x_unit)})</text>'
        f'<text x="{left - 4}" y="{top + h}" font-size="11" text-anchor="end">{y0:.3g}</text>'
        f'<text x="{left - 4}" y="{top + 10}" font-size="11" text-anchor="end">{y1:.3g}</text>'
        f'<text x="{left}" y="12" font-size="11">{html.escape(plot.y_name)} '
        f'({html.escape(plot.y_unit)})</text></svg>')
