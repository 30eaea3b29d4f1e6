"""Writing a scene's views to disk: RGB, depth and ground truth, as PNG and NPY.

PNGs are for looking at (depth and labels colourised), NPYs for computing with (metric
depth, class indices, values in the property's unit).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame
from probefield.scenes.schema import CategoricalProperty, Scene

#: A fixed palette so a class keeps its colour across images and runs.
PALETTE = np.array([
    [90, 90, 90], [230, 159, 0], [86, 180, 233], [0, 158, 115], [240, 228, 66],
    [0, 114, 178], [213, 94, 0], [204, 121, 167], [255, 255, 255], [120, 60, 20],
], dtype=np.uint8)


def colour_labels(labels: NDArray) -> NDArray[np.uint8]:
    out = PALETTE[np.maximum(labels, 0) % len(PALETTE)]
    out[labels < 0] = 0
    return out


def colour_values(values: NDArray, lo: float | None = None, hi: float | None = None) -> NDArray:
    finite = np.isfinite(values)
    if not finite.any():
        return np.zeros((*values.shape, 3), np.uint8)
    lo = float(np.nanmin(values)) if lo is None else lo
    hi = float(np.nanmax(values)) if hi is None else hi
    scaled = np.clip((np.nan_to_num(values, nan=lo) - lo) / max(hi - lo, 1e-9), 0, 1)
    rgb = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1]
    rgb[~finite] = 0
    return rgb


def _png(path: Path, rgb: NDArray[np.uint8]) -> None:
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"could not write {path}")


def write_view(
    out: Path, view: str, frame: RGBDFrame, truth: dict[str, NDArray], scene: Scene
) -> list[Path]:
    """Files for one view, named `<view>_<what>.<ext>`; returns what was written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save_png(name: str, image: NDArray[np.uint8]) -> None:
        path = out / f"{view}_{name}.png"
        _png(path, image)
        written.append(path)

    def save_npy(name: str, array: NDArray) -> None:
        path = out / f"{view}_{name}.npy"
        np.save(path, array)
        written.append(path)

    save_png("rgb", frame.rgb)
    save_npy("depth", frame.depth)
    valid = frame.depth > 0
    save_png("depth", colour_values(np.where(valid, frame.depth, np.nan)))
    for name, image in truth.items():
        save_npy(f"gt_{name}", image)
        if isinstance(scene.properties[name], CategoricalProperty):
            save_png(f"gt_{name}", colour_labels(image))
        else:
            save_png(f"gt_{name}", colour_values(image))
    return written
