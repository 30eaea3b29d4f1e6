"""Sharpening a view's property map at the edges its capture shows (beyond the paper).

The field spreads labels by position, at the scale of its encoding (centimetres), so
where two regions of one colour meet, two sheets of the same cloth, its class boundary
falls somewhere between the readings. The capture itself shows where the surface breaks:
a step of a few millimetres in depth. Averaging the rendered class probabilities with
their neighbours, a few hundred times, but never across such a break, pulls each region's
probabilities together up to its visible outline, so a strip the field got wrong next to
a region it got right takes that region's class. Smooth surfaces with no break are only
smoothed, not changed in kind.

Break pixels themselves (a line one or two map pixels wide along every step) are where
the field is least right, blurred across the edge, and averaging leaves them as they are.
On the final fields of 13 bench runs two thirds of the remaining errors were on them. So
each then takes the average of the sharpened pixels around it whose measured depth is
within a few millimetres of its own: the surface it belongs to, on whichever side of the
step that is (`fill_breaks`). Re-scoring those runs, laundry-pile went from 0.912 to
0.950 on average, material-objects from 0.968 to 0.973 and rigidity-mix stayed at 0.994.

Colour edges are not breaks by default: re-scoring the final fields of 14 bench runs
(laundry-pile, material-objects, rigidity-mix, the segment baseline), depth steps alone
scored higher in 12, by 0.01 to 0.03 mIoU (two laundry runs lost 0.002 and 0.006). A
striped sheet's stripes each became a region of their own, and a stripe without a reading
kept whatever the cloth beside it was.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from probefield.camera.rgbd import RGBDFrame

#: Depth change (mm) between neighbouring native pixels, after a 5 px median, that is a
#: break. On the laundry pile seen from 0.5 m, 99 % of the pixel pairs inside a sheet
#: (wrinkles, noise) stay under it, and half of those across a sheet's edge go over it.
STEP_MM = 3.0
#: How far (map pixels) a break pixel looks for the surface it belongs to, and the depth
#: difference (m) and distance (map pixels) over which a neighbour's weight falls off.
FILL_RADIUS_PX, FILL_DEPTH_M, FILL_SPREAD_PX = 2, 0.003, 1.5
#: A colour change between neighbouring native pixels (CIE76 delta E, after a 3 px blur)
#: that separates two surfaces, for callers that ask for colour edges too.
EDGE_DELTA_E = 10.0


def surface_breaks(frame: RGBDFrame, step: int, step_mm: float = STEP_MM,
                   edge_delta_e: float | None = None) -> NDArray[np.bool_]:
    """Breaks at the map's resolution (native / `step`): a map pixel is a break when any
    native pixel of its block is a depth step, has no depth or, given `edge_delta_e`, is
    a colour edge."""
    depth = np.asarray(frame.depth, dtype=np.float32)
    smooth = cv2.medianBlur(depth, 5) * 1000.0
    jump = np.zeros_like(smooth)  # largest change to a 4-neighbour
    across, down = np.abs(np.diff(smooth, axis=1)), np.abs(np.diff(smooth, axis=0))
    jump[:, :-1] = across
    jump[:, 1:] = np.maximum(jump[:, 1:], across)
    jump[:-1] = np.maximum(jump[:-1], down)
    jump[1:] = np.maximum(jump[1:], down)
    native = (depth <= 0) | (jump >= step_mm)
    if edge_delta_e is not None:
        native |= colour_edges(frame) >= edge_delta_e
    h, w = native.shape[0] // step, native.shape[1] // step
    return native[: h * step, : w * step].reshape(h, step, w, step).any(axis=(1, 3))


def colour_edges(frame: RGBDFrame) -> NDArray[np.float32]:
    """Per native pixel, the CIE76 colour gradient (delta E per pixel, 3 px blur)."""
    lab = cv2.cvtColor(np.ascontiguousarray(np.asarray(frame.rgb)[..., :3]),
                       cv2.COLOR_RGB2LAB).astype(np.float32)
    lab[..., 0] *= 100.0 / 255.0
    lab[..., 1:] -= 128.0
    lab = cv2.GaussianBlur(lab, (3, 3), 0)
    return np.sqrt(sum(np.hypot(*np.gradient(lab[..., c])) ** 2 for c in range(3)))


def diffuse_within(probabilities: NDArray, breaks: NDArray[np.bool_], valid: NDArray[np.bool_],
                   iterations: int) -> NDArray[np.float64]:
    """`probabilities` (H, W, C) averaged over 4-neighbours `iterations` times, never across
    a break: a pixel gives to and takes from a neighbour only when neither is a break.

    Break pixels keep their own values. `valid` has the map's shape; `breaks` may be
    smaller (a native size not divisible by the step), the rest of the map counts as a
    break.
    One averaging step is a sparse (H*W)^2 matrix, applied `iterations` times.
    """
    p = np.asarray(probabilities, dtype=np.float64)
    h, w, c = p.shape
    free = np.zeros((h, w), bool)
    bh, bw = min(h, breaks.shape[0]), min(w, breaks.shape[1])
    free[:bh, :bw] = ~breaks[:bh, :bw]
    free &= np.asarray(valid, dtype=bool)
    if iterations <= 0 or not free.any():
        return p.copy()
    index = np.arange(h * w).reshape(h, w)
    down = free[:-1] & free[1:]
    right = free[:, :-1] & free[:, 1:]
    a = np.concatenate([index[:-1][down], index[:, :-1][right]])
    b = np.concatenate([index[1:][down], index[:, 1:][right]])
    rows = np.concatenate([a, b, np.arange(h * w)])
    cols = np.concatenate([b, a, np.arange(h * w)])
    links = sparse.csr_matrix((np.ones(len(rows), np.float32), (rows, cols)),
                              shape=(h * w, h * w))
    step = sparse.diags(1.0 / np.asarray(links.sum(axis=1)).ravel()) @ links
    flat = p.reshape(h * w, c).astype(np.float32)
    for _ in range(iterations):
        flat = step @ flat
    return flat.reshape(h, w, c).astype(np.float64)


def fill_breaks(probabilities: NDArray, breaks: NDArray[np.bool_], valid: NDArray[np.bool_],
                depth: NDArray, side: NDArray[np.bool_] | None = None,
                radius: int = FILL_RADIUS_PX, depth_m: float = FILL_DEPTH_M,
                spread_px: float = FILL_SPREAD_PX) -> NDArray[np.float64]:
    """Each valid break pixel with depth takes the weighted average of the non-break valid
    pixels within `radius`, weighted by exp(-(dz / depth_m)^2) exp(-d^2 / 2 spread_px^2);
    one with no such neighbour keeps its own value.

    `depth` is the capture's measured depth at the map's pixels. Given `side` (the table
    model's off-table mask), a neighbour counts only on the same side of it: where a box
    stands on the table, its foot and the table top meet at one depth.
    """
    p = np.asarray(probabilities, dtype=np.float64)
    h, w, _ = p.shape
    cut = np.zeros((h, w), bool)
    bh, bw = min(h, breaks.shape[0]), min(w, breaks.shape[1])
    cut[:bh, :bw] = breaks[:bh, :bw]
    z = np.nan_to_num(np.asarray(depth, dtype=np.float64)[:h, :w], nan=0.0, posinf=0.0)
    measured = np.asarray(valid, dtype=bool) & (z > 0)
    donors, targets = measured & ~cut, measured & cut
    if not targets.any():
        return p.copy()
    same = np.zeros((h, w), bool) if side is None else np.asarray(side, dtype=bool)[:h, :w]
    total, weights = np.zeros_like(p), np.zeros((h, w))
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dy == 0 and dx == 0:
                continue
            # target (y, x) in `to`, its neighbour (y + dy, x + dx) in `frm`
            frm = (slice(max(dy, 0), h + min(dy, 0)), slice(max(dx, 0), w + min(dx, 0)))
            to = (slice(max(-dy, 0), h + min(-dy, 0)), slice(max(-dx, 0), w + min(-dx, 0)))
            usable = donors[frm] & targets[to] & (same[frm] == same[to])
            weight = usable * np.exp(-((z[frm] - z[to]) / depth_m) ** 2
                                     - (dy * dy + dx * dx) / (2.0 * spread_px**2))
            total[to] += weight[..., None] * p[frm]
            weights[to] += weight
    out = p.copy()
    filled = targets & (weights > 1e-9)
    out[filled] = total[filled] / weights[filled][:, None]
    return out
