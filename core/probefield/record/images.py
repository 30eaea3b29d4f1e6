"""Pictures of a run: one strip per interaction and a final montage, as RGB uint8 arrays.

Strip panels, left to right: the camera image with the chosen point, the uncertainty the
choice was made on, the prediction, the ground truth (simulation) and the error (green
right, red wrong, grey unscored). Classes keep one colour everywhere (the mesh palette).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.field.geometry import PALETTE

UPSCALE = 2
GREY = np.array([60, 60, 60], np.uint8)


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
    out[scored & right] = (40, 170, 60)
    out[scored & ~right] = (210, 40, 40)
    return out


def _panel(image: NDArray, title: str) -> NDArray[np.uint8]:
    big = cv2.resize(np.ascontiguousarray(image), None, fx=UPSCALE, fy=UPSCALE,
                     interpolation=cv2.INTER_NEAREST)
    cv2.putText(big, title, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                cv2.LINE_AA)
    return big


def interaction_strip(rgb: NDArray, pixel: tuple[int, int] | None, score: NDArray,
                      prediction: NDArray, truth: NDArray | None, *, categorical: bool,
                      low: float = 0.0, high: float = 1.0, caption: str = "") -> NDArray:
    """The five panels of one interaction, side by side."""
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
    return np.concatenate(panels, axis=1)


def montage(final_strip: NDArray, thumbnails: Sequence[NDArray], per_row: int = 8
            ) -> NDArray[np.uint8]:
    """The final strip over a grid of the prediction after each interaction."""
    if not thumbnails:
        return final_strip
    rows = [list(thumbnails[i : i + per_row]) for i in range(0, len(thumbnails), per_row)]
    rows[-1] += [np.zeros_like(thumbnails[0])] * (per_row - len(rows[-1]))
    grid = np.concatenate([np.concatenate(r, axis=1) for r in rows], axis=0)
    width = max(grid.shape[1], final_strip.shape[1])

    def pad(a: NDArray) -> NDArray:
        return np.pad(a, ((0, 0), (0, width - a.shape[1]), (0, 0)))

    return np.concatenate([pad(final_strip), pad(grid)], axis=0)
