"""Which measured pixels are the table top: near its plane *and* the table's colour.

Height alone cannot tell the table from what lies flat on it: a cloth 4 mm thick is well
inside any margin that also takes in the depth noise of the table, and labelling it
`table` (and never offering it to a mode) is what kept the laundry pile from being mapped.
So the table is modelled the way a person would describe it: a plane at a known height
with a colour of its own. The colour is learned from the scan itself (pixels within a few
millimetres of the plane, most of which are table), robustly, so a table top of any colour
works and nothing about the scene's objects is assumed. Colour is split into chromaticity
(r, g over r + g + b) and brightness: under white light a shadow (the arm's own, below the
wrist camera) and a change of exposure scale all three channels alike, so they keep the
chromaticity and only darken. A pixel is the table's colour when its chromaticity matches
and its brightness is the table's, or lies between `SHADOW_FLOOR` of it and it (in shadow).
A flat thing of the table's chromaticity and darker than it may be the table in shadow, and
only its height can tell, so a darker pixel is taken for table only on the plane itself
(within the depth noise's floor), not anywhere within the margin.

Both are judged per capture, against the table as *that* capture saw it. A real cell's
hand-eye calibration and joint encoders put each capture's table a few millimetres off its
nominal height and slightly tilted (the honest camera: +-3 mm between the scan views of one
run), as much as a cloth is thick; and auto exposure and white balance move the table's
brightness and tint from one capture to the next. One colour and one height over all the
scan views took in both spreads: on a generated laundry pile the table's colour spread grew
to 2.7 times the minimum, its height floor to 6.3 mm, and 43 % of a flat beige cloth became
table (labelled table, never read). So each capture's own table plane is fitted first (the
largest flat population near the nominal height, `capture_heights`), heights are measured
from it, and its table colour is learned from its own pixels near that plane; the model
learned from the whole scan is the fallback for a capture that shows too little table.

A table top may carry more than one colour: a checkered mat, two-tone laminate, the MuJoCo
ground's blue checker that franky-sim's cell stands on. One colour, learned with a median,
took the tone that covered most of a capture and left every tile of the other open to a
mode (the real-run test poked its table and the guarded move went under the workspace
floor). So the table's colour is a few *tones*: the commonest colour of the pixels near the
plane, then again the commonest of those it does not explain, as long as they are at least
`MIN_TONE_SHARE` of them. A thing on the table covers a few per cent of those pixels at
most (measured per capture over the rigidity, material and laundry families and the public
scenes: at most 3.7 % not table, 2.6 % of one class), because only its lowest
millimetres lie within the fit band; only a sheet under `FIT_BAND_M` thick covering a
fifth of the visible table would be taken for a tone of it.

Three masks come out of the model (`TableMasks`), all from a view's *measured* depth and
colour:
- `table` (labelled `table` automatically, the table outright in the map): within `margin_m`
  of the plane and of the table's colour;
- `off_table` (the table class ruled out in the map): measured, and above the margin or of
  another colour, so the big automatic table label cannot bleed onto a flat cloth's rim;
- `not_actionable` (never offered to a mode): `table`, or so close to the plane that the depth
  noise cannot tell it from the table (`floor_m`, three times the measured height spread,
  at least `MIN_FLOOR_M`) and not of another colour than the table even in shadow; poking
  a table pixel in shadow would read "rigid", not "table", while a flat cloth of another
  colour lying within the noise of the plane is still a cloth to read.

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

from probefield.camera.rgbd import Intrinsics, RGBDFrame, back_project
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
#: Smallest robust spread of each chromaticity coordinate, so a perfectly uniform rendered
#: table does not make every slight tint "not the table".
MIN_CHROMA_SCALE = 0.006
#: Smallest robust spread of log brightness (about 5 %), for the same reason.
MIN_LOG_BRIGHTNESS_SCALE = 0.05
#: Largest normalised distance (chromaticity, or brightness beyond its band) that is still
#: the table.
MAX_COLOUR_DISTANCE = 4.5
#: Darkest share of the table's brightness still taken for table in shadow: a shadow takes
#: one light away, and room and camera light remain.
SHADOW_FLOOR = 0.4
#: Fewest fit pixels for a colour model; with fewer the model is geometric only.
MIN_FIT_PIXELS = 200
#: Pixel stride when gathering fit pixels from full-resolution scan frames.
FIT_STRIDE = 4
#: Side (native px) of the opening that clears isolated off-colour table pixels (camera
#: noise) from the off-table mask; anything flat that matters is far wider.
SPECKLE_PX = 5
#: Smallest share of the near-plane pixels (left over by the tones before it) a further table
#: tone must explain; the pixels of things on the table are a few per cent (module docstring).
MIN_TONE_SHARE = 0.2
#: Most tones a table colour is made of.
MAX_TONES = 3
#: Frames whose full-resolution masks are kept (the loop asks for the same views again).
CACHE_FRAMES = 32
#: Half-width (m) of the band around the nominal table height in which a capture's own
#: table plane is sought: well over the cell's calibration error, well under an object.
PLANE_SEARCH_M = 0.012
#: Histogram bin (m) for the starting height, the refits of the plane, and the floor of
#: the robust sigma of its residuals (below the depth noise of any real camera).
PLANE_BIN_M, PLANE_REFITS, PLANE_MIN_SIGMA_M = 0.001, 3, 0.0005
#: Largest slope of a capture's table plane (about 1.7 degrees) before the fit is distrusted.
MAX_PLANE_TILT = 0.03


def capture_plane(points: NDArray, h: NDArray) -> NDArray[np.float64] | None:
    """(a, b, c, x0, y0): the capture's own table plane, h = a (x - x0) + b (y - y0) + c over
    world x, y, or None where the capture shows too little flat table near its nominal
    height (or the fit tilts more than a table can).

    The table is taken for the largest flat population within `PLANE_SEARCH_M` of the
    nominal height: the fit starts at the mode of those heights and refits on the pixels
    within 2.5 robust sigmas of the plane, so flat things a few millimetres up, a minority
    of those pixels, drop out."""
    s = FIT_STRIDE
    x, y = points[::s, ::s, 0].ravel(), points[::s, ::s, 1].ravel()
    hh = np.asarray(h[::s, ::s], dtype=float).ravel()
    near = np.isfinite(hh) & (np.abs(np.nan_to_num(hh, nan=np.inf)) < PLANE_SEARCH_M)
    if near.sum() < MIN_FIT_PIXELS:
        return None
    counts, edges = np.histogram(hh[near], np.arange(-PLANE_SEARCH_M, PLANE_SEARCH_M + 1e-9,
                                                     PLANE_BIN_M))
    mode = edges[int(np.argmax(counts))] + PLANE_BIN_M / 2
    keep = near & (np.abs(np.nan_to_num(hh - mode, nan=np.inf)) < FIT_BAND_M)
    x0, y0 = float(np.median(x[near])), float(np.median(y[near]))
    design = np.stack([x - x0, y - y0, np.ones_like(x)], axis=1)
    coef = np.array([0.0, 0.0, mode])
    for _ in range(PLANE_REFITS):
        if keep.sum() < MIN_FIT_PIXELS:
            return None
        coef = np.linalg.lstsq(design[keep], hh[keep], rcond=None)[0]
        residual = np.nan_to_num(hh - design @ coef, nan=np.inf)
        sigma = max(1.4826 * float(np.median(np.abs(residual[keep]))), PLANE_MIN_SIGMA_M)
        keep = near & (np.abs(residual) < 2.5 * sigma)
    if np.hypot(coef[0], coef[1]) > MAX_PLANE_TILT:
        return None
    return np.array([coef[0], coef[1], coef[2], x0, y0])


def capture_heights(depth: NDArray, pose: NDArray, intrinsics: tuple[float, float, float, float],
                    table_height: float) -> NDArray[np.float64]:
    """Height of each pixel's measured point (NaN where no depth) above the table plane as
    this capture measured it (`capture_plane`), or above the nominal plane where the
    capture's own cannot be fitted."""
    points = back_project(depth, pose, intrinsics)
    h = np.where(depth > 0, points[..., 2] - table_height, np.nan)
    plane = capture_plane(points, h)
    if plane is None:
        return h
    a, b, c, x0, y0 = plane
    return h - (a * (points[..., 0] - x0) + b * (points[..., 1] - y0) + c)


def chroma_brightness(rgb: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(..., 2) chromaticity r, g over r + g + b, and (...) log brightness of RGB pixels."""
    rgb = np.asarray(rgb, dtype=np.float64) + 1.0  # black pixels keep a defined chromaticity
    total = rgb.sum(axis=-1)
    return rgb[..., :2] / total[..., None], np.log(total)


@dataclass(frozen=True)
class Tone:
    """One colour of the table top: its chromaticity (r, g) and lit log brightness, and the
    robust spread of each."""

    chroma: tuple[float, float]
    chroma_scale: tuple[float, float]
    brightness: float
    brightness_scale: float


def colour_distances(rgb: NDArray, tones: Sequence[Tone]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normalised distances of pixels from the nearest table tone, lit and in shadow: the
    larger of the chromaticity distance and how far the brightness lies outside the tone's
    (lit) or outside [SHADOW_FLOOR, 1] x the tone's (in shadow)."""
    c, b = chroma_brightness(rgb)
    lit = np.full(b.shape, np.inf)
    shadow = np.full(b.shape, np.inf)
    for tone in tones:
        chroma_distance = np.linalg.norm(
            (c - np.asarray(tone.chroma)) / np.asarray(tone.chroma_scale), axis=-1)
        over = np.maximum(b - tone.brightness, 0.0)
        lit_t = np.maximum(over, np.maximum(tone.brightness - b, 0.0)) / tone.brightness_scale
        dark = np.maximum(tone.brightness + np.log(SHADOW_FLOOR) - b, 0.0)
        shadow_t = (over + dark) / tone.brightness_scale
        lit = np.minimum(lit, np.maximum(chroma_distance, lit_t))
        shadow = np.minimum(shadow, np.maximum(chroma_distance, shadow_t))
    return lit, shadow


@dataclass(frozen=True)
class TableMasks:
    """Per-pixel verdicts of the table model for one image (see the module docstring)."""

    table: NDArray[np.bool_]
    off_table: NDArray[np.bool_]
    not_actionable: NDArray[np.bool_]
    #: the table colour these verdicts were made with (the capture's own where it showed
    #: enough table, else the scan's)
    tones: tuple[Tone, ...] = ()


@dataclass(frozen=True)
class TableModel:
    """The table plane (`height`) and, when the scan showed enough of it, its colour."""

    height: float
    margin_m: float = TABLE_MARGIN_M
    floor_m: float = MIN_FLOOR_M
    #: The table's colour over the whole scan (empty: told by height alone), the fallback
    #: for a capture that shows too little table to learn its own.
    tones: tuple[Tone, ...] = ()
    _cache: FrameCache[TableMasks] = field(
        default_factory=lambda: FrameCache(CACHE_FRAMES), compare=False, repr=False)

    @classmethod
    def fit(cls, frames: Sequence[RGBDFrame], table_height: float,
            margin_m: float = TABLE_MARGIN_M) -> TableModel:
        """Learn the table's colour (the fallback for captures that show too little table)
        and its height noise from scan frames, each against its own plane and colour."""
        rgbs, hs, near_heights = [], [], []
        for frame in frames:
            rgb, h = _near_plane(frame.depth, frame.rgb, frame.pose, frame.intrinsics,
                                 table_height)
            rgbs.append(rgb)
            near_heights.append(h)
            own = table_tones(rgb)
            if own:  # the noise from this capture's table pixels only
                hs.append(h[colour_distances(rgb, own)[1] <= MAX_COLOUR_DISTANCE])
        rgb = np.concatenate(rgbs) if rgbs else np.zeros((0, 3))
        tones = table_tones(rgb)
        if not tones:
            log.warning("table model: only %d pixels near the table plane in the scan; "
                        "telling the table by height alone", len(rgb))
            return cls(table_height, margin_m)
        h = np.concatenate(hs) if hs else np.zeros(0)
        if len(h) < MIN_FIT_PIXELS:
            h = np.concatenate(near_heights)
        noise = 1.4826 * float(np.median(np.abs(h - np.median(h))))
        floor = float(np.clip(3.0 * noise, MIN_FLOOR_M, margin_m))
        model = cls(table_height, margin_m, floor, tuple(tones))
        log.info("table model: %s from %d pixels of %d captures; height noise %.1f mm, "
                 "floor %.1f mm", "; ".join(
                     f"chromaticity {np.round(t.chroma, 3)} (spread "
                     f"{np.round(t.chroma_scale, 3)}), brightness {np.exp(t.brightness):.0f} "
                     f"(log spread {t.brightness_scale:.2f})" for t in tones),
                 len(rgb), len(frames), noise * 1e3, floor * 1e3)
        return model

    def masks(self, depth: NDArray, rgb: NDArray, pose: NDArray,
              intrinsics: tuple[float, float, float, float]) -> TableMasks:
        """The table model's verdicts on one image, against its own table plane and, where
        it shows enough table, its own table colour."""
        h = capture_heights(depth, pose, intrinsics, self.height)
        known = np.isfinite(h)
        low = known & (np.nan_to_num(h, nan=np.inf) <= self.margin_m)
        floor = known & (np.nan_to_num(h, nan=np.inf) <= self.floor_m)
        table, not_actionable = low, low | floor
        tones: tuple[Tone, ...] = ()
        if self.tones:
            tones = tuple(table_tones(_near_plane_pixels(h, rgb)[0])) or self.tones
            lit, shadow = colour_distances(rgb, tones)
            # opened over everything measured, so the thin low rim of a tall object's side
            # stays joined to the rest of it and only lone pixels are cleared
            kernel = np.ones((SPECKLE_PX, SPECKLE_PX), np.uint8)
            off_lit, off_shadow = (
                cv2.morphologyEx((known & (d > MAX_COLOUR_DISTANCE)).astype(np.uint8),
                                 cv2.MORPH_OPEN, kernel).astype(bool) for d in (lit, shadow))
            # the table in shadow lies on the plane itself: an object's rim of the table's
            # tint a few millimetres up, darker than the table, stays off the table
            table = low & (~off_lit | (~off_shadow & floor))
            # within the noise of the plane only the colour tells a flat thing: one the
            # table cannot be even in shadow stays open to a mode
            not_actionable = table | (floor & ~off_shadow)
        return TableMasks(table, known & ~table, not_actionable, tones)

    def is_table(self, heights: NDArray, rgb: NDArray,
                 tones: Sequence[Tone] | None = None) -> NDArray[np.bool_]:
        """Where points of known `heights` above the plane (NaN: unknown) are the table top:
        within the margin and of a table tone (`tones`, default the scan's), lit or in
        shadow; by height alone with no tones. For surface the capture has no depth for,
        which `masks` cannot judge: the field's own geometry in a depth hole along an
        object's edge. Unlike `masks`, shadow is not held to `floor_m`: that is the
        capture's depth noise, and these heights are the field's, not measured; the ring
        round an object lies mostly in its shadow (of 821 such pixels on a generated
        material scene, 25 to 36 more are table this way), and a table-tinted cloth's rim a few
        millimetres up, lost here, is a rim of a surface whose inside still counts."""
        low = np.nan_to_num(np.asarray(heights, dtype=float), nan=np.inf) <= self.margin_m
        tones = tones or self.tones
        if not tones:
            return low
        lit, shadow = colour_distances(rgb, tones)
        return low & (np.minimum(lit, shadow) <= MAX_COLOUR_DISTANCE)

    def frame_masks(self, frame: RGBDFrame, stride: int = 1) -> TableMasks:
        """`masks` of a frame at full resolution, sampled every `stride`-th pixel as the
        loop's selection images are; kept for the frames asked about most recently."""
        k = frame.intrinsics
        full = self._cache.get(frame, lambda: self.masks(frame.depth, frame.rgb, frame.pose,
                                                         (k.fx, k.fy, k.cx, k.cy)))
        s = stride
        return TableMasks(full.table[::s, ::s], full.off_table[::s, ::s],
                          full.not_actionable[::s, ::s], full.tones)


def _near_plane(depth: NDArray, rgb: NDArray, pose: NDArray, intrinsics: Intrinsics,
                table_height: float) -> tuple[NDArray, NDArray[np.float64]]:
    """(colours, heights) of a capture's pixels within `FIT_BAND_M` of its own table
    plane, every `FIT_STRIDE`-th pixel."""
    k = intrinsics
    return _near_plane_pixels(capture_heights(depth, pose, (k.fx, k.fy, k.cx, k.cy),
                                              table_height), rgb)


def _near_plane_pixels(h: NDArray, rgb: NDArray) -> tuple[NDArray, NDArray[np.float64]]:
    """(colours, heights) of every `FIT_STRIDE`-th pixel whose height `h` (above the
    capture's own plane) is within `FIT_BAND_M`: the pixels a table colour is learned from."""
    s = FIT_STRIDE
    h = np.asarray(h)[::s, ::s]
    near = np.abs(np.nan_to_num(h, nan=np.inf)) < FIT_BAND_M
    return np.asarray(rgb)[::s, ::s][near], h[near]


def table_tones(rgb: NDArray) -> list[Tone]:
    """The tones of pixels that are mostly table (empty with fewer than `MIN_FIT_PIXELS`):
    the commonest colour, then the commonest of the pixels no tone so far explains, while
    those are at least `MIN_TONE_SHARE` of all and `MIN_FIT_PIXELS` many."""
    rgb = np.asarray(rgb)
    tones: list[Tone] = []
    rest = rgb
    while len(tones) < MAX_TONES and len(rest) >= max(MIN_FIT_PIXELS,
                                                       MIN_TONE_SHARE * len(rgb)):
        tones.append(_tone(rest))
        rest = rest[colour_distances(rest, tones[-1:])[1] > MAX_COLOUR_DISTANCE]
    return tones


def _tone(rgb: NDArray) -> Tone:
    """The commonest colour of `rgb` (median chromaticity, brightest quarter's brightness)
    and its robust spreads."""
    chroma, brightness = chroma_brightness(rgb)
    centre = np.median(chroma, axis=0)
    chroma_scale = np.maximum(1.4826 * np.median(np.abs(chroma - centre), axis=0),
                              MIN_CHROMA_SCALE)
    # the brightest share of the fit pixels is the lit table: the rest may be in shadow
    lit = float(np.quantile(brightness, 0.75))
    spread = max(1.4826 * float(np.median(np.abs(brightness - lit))), MIN_LOG_BRIGHTNESS_SCALE)
    return Tone((float(centre[0]), float(centre[1])),
                (float(chroma_scale[0]), float(chroma_scale[1])), lit, spread)
