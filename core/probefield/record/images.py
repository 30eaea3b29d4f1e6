"""Pictures of a run: one strip per interaction and a final montage, as RGB uint8 arrays.

Strip panels, left to right: the camera image with the chosen point, the uncertainty the
choice was made on, the prediction, the ground truth (simulation) and the error (green
right, red wrong, grey unscored). Classes keep one colour everywhere (the mesh palette).
Under each panel a legend says what its colours mean (class names, or the value range
and unit), so an image read on its own, or cut out into the montage, still says it.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.field.geometry import PALETTE

UPSCALE = 2
GREY = np.array([60, 60, 60], np.uint8)
RIGHT = (40, 170, 60)
WRONG = (210, 40, 40)
FONT = cv2.FONT_HERSHEY_SIMPLEX
LEGEND_ROW = 14  # px per legend line
WHITE = (255, 255, 255)


def _viridis(values: NDArray, low: float = 0.0, high: float = 1.0) -> NDArray[np.uint8]:
    t = np.clip((np.nan_to_num(values, nan=low) - low) / max(high - low, 1e-12), 0, 1)
    bgr = cv2.applyColorMap(np.round(t * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
    return bgr[..., ::-1].copy()


def classes_image(labels: NDArray) -> NDArray[np.uint8]:
    labels = np.asarray(labels)
    out = np.zeros((*labels.shape, 3), np.uint8)
    ok = labels >= 0
    out[ok] = PALETTE[labels[ok] % len(PALETTE)]
    return out


def values_image(values: NDArray, low: float, high: float) -> NDArray[np.uint8]:
    out = _viridis(values, low, high)
    out[~np.isfinite(values)] = 0
    return out


def error_image(prediction: NDArray, truth: NDArray, categorical: bool,
                tolerance: float) -> NDArray[np.uint8]:
    if categorical:
        scored = truth >= 0
        right = prediction == truth
    else:
        scored = np.isfinite(truth)
        right = np.abs(np.nan_to_num(prediction) - np.nan_to_num(truth)) <= tolerance
    out = np.tile(GREY, (*truth.shape, 1))
    out[scored & right] = RIGHT
    out[scored & ~right] = WRONG
    return out


def _panel(image: NDArray, title: str) -> NDArray[np.uint8]:
    big = cv2.resize(np.ascontiguousarray(image), None, fx=UPSCALE, fy=UPSCALE,
                     interpolation=cv2.INTER_NEAREST)
    cv2.putText(big, title, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                cv2.LINE_AA)
    return big


def _text(image: NDArray, text: str, x: int, y: int) -> None:
    cv2.putText(image, text, (x, y), FONT, 0.35, WHITE, 1, cv2.LINE_AA)


def swatch_legend(entries: Sequence[tuple[str, tuple[int, int, int]]], width: int
                  ) -> NDArray[np.uint8]:
    """One line per (name, colour): a square of the colour and its name."""
    out = np.zeros((LEGEND_ROW * len(entries) + 4, width, 3), np.uint8)
    for i, (name, colour) in enumerate(entries):
        y = 2 + i * LEGEND_ROW
        out[y + 2 : y + 12, 4:14] = colour
        _text(out, name, 20, y + 11)
    return out


def ramp_legend(width: int, low: str, high: str, title: str = "") -> NDArray[np.uint8]:
    """The viridis ramp with the values at its ends (and what it shows)."""
    out = np.zeros((3 * LEGEND_ROW + 4, width, 3), np.uint8)
    bar = _viridis(np.linspace(0.0, 1.0, width - 8)[None]).repeat(10, axis=0)
    out[4:14, 4 : width - 4] = bar
    _text(out, low, 4, 14 + LEGEND_ROW)
    (w, _), _ = cv2.getTextSize(high, FONT, 0.35, 1)
    _text(out, high, max(4, width - 4 - w), 14 + LEGEND_ROW)
    if title:
        _text(out, title, 4, 14 + 2 * LEGEND_ROW)
    return out


def class_entries(classes: Sequence[str], *images: NDArray | None
                  ) -> list[tuple[str, tuple[int, int, int]]]:
    """(name, palette colour) per class; unnamed classes (no names given) as 'class i'."""
    names = list(classes)
    if not names:
        seen = [int(np.max(a)) for a in images if a is not None and np.size(a) and np.max(a) >= 0]
        names = [f"class {i}" for i in range(max(seen, default=0) + 1)]
    return [(name, tuple(int(v) for v in PALETTE[i % len(PALETTE)]))
            for i, name in enumerate(names)]


def _stack_legends(cells: Sequence[NDArray]) -> NDArray[np.uint8]:
    height = max(c.shape[0] for c in cells)
    return np.concatenate([np.pad(c, ((0, height - c.shape[0]), (0, 0), (0, 0)))
                           for c in cells], axis=1)


def interaction_strip(rgb: NDArray, pixel: tuple[int, int] | None, score: NDArray,
                      prediction: NDArray, truth: NDArray | None, *, categorical: bool,
                      low: float = 0.0, high: float = 1.0, caption: str = "",
                      classes: Sequence[str] = (), unit: str = "") -> NDArray:
    """The five panels of one interaction, side by side, each with its legend beneath.

    `classes` names the class indices of a categorical head; `unit` labels a continuous
    head's range.
    """
    marked = np.ascontiguousarray(rgb[..., :3]).copy()
    if pixel is not None:
        r, c = pixel
        cv2.circle(marked, (int(c), int(r)), 3, (255, 0, 0), 1)
        cv2.drawMarker(marked, (int(c), int(r)), (255, 255, 0), cv2.MARKER_CROSS, 5, 1)
    paint = classes_image if categorical else (lambda a: values_image(a, low, high))
    blank = np.zeros_like(marked)
    panels = [
        _panel(marked, caption or "camera"),
        _panel(_viridis(score), "uncertainty"),
        _panel(paint(prediction), "prediction"),
        _panel(paint(truth) if truth is not None else blank,
               "ground truth" if truth is not None else "no ground truth"),
        _panel(error_image(prediction, truth, categorical, 0.1 * (high - low))
               if truth is not None else blank, "error"),
    ]
    width = panels[0].shape[1]
    if categorical:
        values = swatch_legend(class_entries(classes, prediction, truth), width)
        tolerance = "the true class"
    else:
        suffix = f" {unit}" if unit else ""
        values = ramp_legend(width, f"{low:g}{suffix}", f"{high:g}{suffix}", "value")
        tolerance = f"within {0.1 * (high - low):g}{' ' + unit if unit else ''}"
    legends = [
        swatch_legend([("chosen point", (255, 255, 0))], width),
        ramp_legend(width, "certain", "uncertain"),
        values,
        values if truth is not None else np.zeros((1, width, 3), np.uint8),
        swatch_legend([(f"right ({tolerance})", RIGHT), ("wrong", WRONG),
                       ("not scored", tuple(int(v) for v in GREY))], width),
    ]
    return np.concatenate([np.concatenate(panels, axis=1), _stack_legends(legends)], axis=0)


def montage(final_strip: NDArray, thumbnails: Sequence[NDArray], per_row: int = 8
            ) -> NDArray[np.uint8]:
    """The final strip over a grid of the prediction after each interaction."""
    if not thumbnails:
        return final_strip
    # the heads of a run with several modes have legends of their own heights
    h = max(t.shape[0] for t in thumbnails)
    w = max(t.shape[1] for t in thumbnails)
    cells = [np.pad(t, ((0, h - t.shape[0]), (0, w - t.shape[1]), (0, 0))) for t in thumbnails]
    rows = [cells[i : i + per_row] for i in range(0, len(cells), per_row)]
    rows[-1] += [np.zeros_like(cells[0])] * (per_row - len(rows[-1]))
    grid = np.concatenate([np.concatenate(r, axis=1) for r in rows], axis=0)
    width = max(grid.shape[1], final_strip.shape[1])

    def pad(a: NDArray) -> NDArray:
        return np.pad(a, ((0, 0), (0, width - a.shape[1]), (0, 0)))

    return np.concatenate([pad(final_strip), pad(grid)], axis=0)
