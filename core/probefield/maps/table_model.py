"""Which measured pixels are the table top: near its plane *and* the table's colour.

Height alone cannot tell the table from what lies flat on it: a cloth 4 mm thick is well
inside any margin that also takes in the depth noise of the table, and labelling it
`table` (and never offering it to a mode) is what kept the laundry pile from being mapped.
So the table is modelled the way a person would describe it: a plane at a known height
with a colour of its own. The colour is learned from the scan itself (pixels within a few
millimetres of the plane, most of which are table), robustly, in CIE Lab, so a table top of
any colour works and nothing about the scene's objects is assumed.

Three masks come out of the model (`TableMasks`), all from a view's *measured* depth and
colour:
- `table` (labelled `table` automatically, the table outright in the map): within `margin_m`
  of the plane and of the table's colour;
- `off_table` (the table class ruled out in the map): measured, and above the margin or of
  another colour, so the big automatic table label cannot bleed onto a flat cloth's rim;
- `not_actionable` (never offered to a mode): `table`, or so close to the plane that the depth
  noise cannot tell it from the table (`floor_m`, three times the measured height spread,
  at least `MIN_FLOOR_M`); poking a table pixel in shadow would read "rigid", not "table".

The same model rules the table class out of a rendered map (`restrict_table_class`):
propagated labels can spread the big automatic "table" label onto unlabelled objects of a
similar colour, and the map is then confidently wrong there, so entropy never asks about
them. Above the plane the table class is ruled out and the remaining classes share the
probability; entropy is then over the classes still possible.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import RGBDFrame, back_project
from probefield.maps.frame_cache import FrameCache
from probefield.maps.uncertainty import normalised_entropy

#: Height above the table top (m) below which a point may still be the table.
TABLE_MARGIN_M = 0.01


def above_table(heights: NDArray, off_table: NDArray[np.bool_] | None = None,
                margin: float = TABLE_MARGIN_M) -> NDArray[np.bool_]:
    """Where the table is ruled out: `off_table` where given (the table model's verdict),
    else higher than `margin` above the top (unknown heights, NaN, are not)."""
    if off_table is not None:
        return np.asarray(off_table, dtype=bool)
    return np.nan_to_num(heights, nan=-np.inf) > margin


def restrict_table_class(
    probabilities: NDArray, heights: NDArray, table_class: int,
    margin: float = TABLE_MARGIN_M, *, plane: NDArray[np.bool_] | None = None,
    off_table: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(probabilities, normalised entropy) with the table class removed above the plane.

    `probabilities` (H, W, C), `heights` (H, W) above the table top (NaN: unknown, left
    as is). Entropy is divided by log of the number of classes still possible. Pixels of
    `plane` (see `table_plane`) are the table outright: the experiment loop labels the
    plane `table` from geometry anyway, and this keeps labels of objects from bleeding onto
    the table around them in the map. `off_table`, where given, says where the table is
    ruled out instead of the height margin (the experiment loop's table model also rules
    it out on flat things of another colour).
    """
    p = np.array(probabilities, dtype=float)
    above = above_table(heights, off_table, margin)
    p[above, table_class] = 0.0
    if plane is not None:
        on_plane = np.asarray(plane, dtype=bool) & ~above
        p[on_plane] = 0.0
        p[on_plane, table_class] = 1.0
    p /= np.clip(p.sum(-1, keepdims=True), 1e-12, None)
    classes = p.shape[-1]
    possible = np.where(above, max(classes - 1, 2), classes)
    return p, np.clip(normalised_entropy(p, possible), 0.0, 1.0)


def table_plane(heights: NDArray, normals: NDArray, margin: float = TABLE_MARGIN_M,
                min_up: float = 0.8) -> NDArray[np.bool_]:
    """Pixels on the table plane and facing up: low alone would take in the bottom
    centimetre of every object's sides, whose normals are horizontal."""
    low = np.isfinite(np.asarray(heights, dtype=float)) & (np.nan_to_num(heights) <= margin)
    return low & (np.asarray(normals, dtype=float)[..., 2] >= min_up)


log = logging.getLogger(__name__)

#: Height above the plane (m) within which scan pixels are taken to learn the table colour.
FIT_BAND_M = 0.003
#: Lowest floor (m) below which a point is never offered to a mode.
MIN_FLOOR_M = 0.002
#: Smallest robust spread per Lab channel (L, a, b), so a perfectly uniform rendered table
#: does not make every slight shading "not the table".
MIN_SCALE = np.array([4.0, 1.5, 1.5])
#: Largest normalised Lab distance from the table colour that is still the table.
MAX_COLOUR_DISTANCE = 4.5
#: Fewest fit pixels for a colour model; with fewer the model is geometric only.
MIN_FIT_PIXELS = 200
#: Pixel stride when gathering fit pixels from full-resolution scan frames.
FIT_STRIDE = 4
#: Side (native px) of the opening that clears isolated off-colour table pixels (camera
#: noise) from the off-table mask; anything flat that matters is far wider.
SPECKLE_PX = 5
#: Frames whose full-resolution masks are kept (the loop asks for the same views again).
CACHE_FRAMES = 32


def heights(depth: NDArray, pose: NDArray, intrinsics: tuple[float, float, float, float],
            table_height: float) -> NDArray[np.float64]:
    """Height above the table top of each pixel's measured point (NaN where no depth)."""
    points = back_project(depth, pose, intrinsics)
    return np.where(depth > 0, points[..., 2] - table_height, np.nan)


def _lab(rgb: NDArray) -> NDArray[np.float64]:
    return cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8),
                        cv2.COLOR_RGB2LAB).astype(np.float64)


@dataclass(frozen=True)
class TableMasks:
    """Per-pixel verdicts of the table model for one image (see the module docstring)."""

    table: NDArray[np.bool_]
    off_table: NDArray[np.bool_]
    not_actionable: NDArray[np.bool_]


@dataclass(frozen=True)
class TableModel:
    """The table plane (`height`) and, when the scan showed enough of it, its colour."""

    height: float
    margin_m: float = TABLE_MARGIN_M
    floor_m: float = MIN_FLOOR_M
    colour: tuple[float, float, float] | None = None
    scale: tuple[float, float, float] | None = None
    _cache: FrameCache[TableMasks] = field(
        default_factory=lambda: FrameCache(CACHE_FRAMES), compare=False, repr=False)

    @classmethod
    def fit(cls, frames: Sequence[RGBDFrame], table_height: float,
            margin_m: float = TABLE_MARGIN_M) -> TableModel:
        """Learn the table's colour and height noise from scan frames."""
        labs, hs = [], []
        for frame in frames:
            k = frame.intrinsics
            s = FIT_STRIDE
            h = heights(frame.depth[::s, ::s], frame.pose, (k.fx / s, k.fy / s, k.cx / s,
                                                            k.cy / s), table_height)
            near = np.abs(np.nan_to_num(h, nan=np.inf)) < FIT_BAND_M
            labs.append(_lab(frame.rgb[::s, ::s])[near])
            hs.append(h[near])
        lab = np.concatenate(labs) if labs else np.zeros((0, 3))
        if len(lab) < MIN_FIT_PIXELS:
            log.warning("table model: only %d pixels near the table plane in the scan; "
                        "telling the table by height alone", len(lab))
            return cls(table_height, margin_m)
        centre = np.median(lab, axis=0)
        scale = np.maximum(1.4826 * np.median(np.abs(lab - centre), axis=0), MIN_SCALE)
        matching = np.linalg.norm((lab - centre) / scale, axis=1) <= MAX_COLOUR_DISTANCE
        h = np.concatenate(hs)[matching]
        spread = 1.4826 * float(np.median(np.abs(h - np.median(h))))
        floor = float(np.clip(3.0 * spread, MIN_FLOOR_M, margin_m))
        model = cls(table_height, margin_m, floor, tuple(centre.tolist()),  # type: ignore[arg-type]
                    tuple(scale.tolist()))  # type: ignore[arg-type]
        log.info("table model: Lab colour %s (spread %s) from %d pixels; height noise %.1f "
                 "mm, floor %.1f mm", np.round(centre, 1), np.round(scale, 1), len(lab),
                 spread * 1e3, floor * 1e3)
        return model

    def masks(self, depth: NDArray, rgb: NDArray, pose: NDArray,
              intrinsics: tuple[float, float, float, float]) -> TableMasks:
        """The table model's verdicts on one image."""
        h = heights(depth, pose, intrinsics, self.height)
        known = np.isfinite(h)
        low = known & (np.nan_to_num(h, nan=np.inf) <= self.margin_m)
        table = low
        if self.colour is not None and self.scale is not None:
            distance = np.linalg.norm((_lab(rgb) - np.asarray(self.colour))
                                      / np.asarray(self.scale), axis=-1)
            # opened over everything measured, so the thin low rim of a tall object's side
            # stays joined to the rest of it and only lone pixels are cleared
            off_colour = (known & (distance > MAX_COLOUR_DISTANCE)).astype(np.uint8)
            kernel = np.ones((SPECKLE_PX, SPECKLE_PX), np.uint8)
            off_colour = cv2.morphologyEx(off_colour, cv2.MORPH_OPEN, kernel).astype(bool)
            table = low & ~off_colour
        floor = known & (np.nan_to_num(h, nan=np.inf) <= self.floor_m)
        return TableMasks(table, known & ~table, table | floor)

    def frame_masks(self, frame: RGBDFrame, stride: int = 1) -> TableMasks:
        """`masks` of a frame at full resolution, sampled every `stride`-th pixel as the
        loop's selection images are; kept for the frames asked about most recently."""
        k = frame.intrinsics
        full = self._cache.get(frame, lambda: self.masks(frame.depth, frame.rgb, frame.pose,
                                                         (k.fx, k.fy, k.cx, k.cy)))
        s = stride
        return TableMasks(full.table[::s, ::s], full.off_table[::s, ::s],
                          full.not_actionable[::s, ::s])
