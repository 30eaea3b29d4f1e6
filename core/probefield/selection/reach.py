"""`reach`: query where a reading would settle the most uncertain surface, not only where
the map is most uncertain.

The paper's rule takes the most uncertain pixel. But one label teaches the field about
everything its features tie to that pixel: the surface nearby in space and alike in
colour. A reading on a small uncertain patch settles little; one on a large uncertain
object of one look settles all of it. So each pixel is scored by the expected reduction of
the view's entropy a reading there would bring, approximated the way active learning's
information density does it (Settles & Craven 2008):

    score(p) = H'(p) * sum_q K(p, q) H(q) U(q) / N

where H is the map's normalised entropy (or a continuous head's ensemble spread), H' the
same after the mode's boundary suppression (so a reading is still taken where it is
clean), q runs over the pixels off the table (the host labels the table; its score is
the coverage term, which no reading settles) where the field renders a surface, the
capture's depth holes included (a metal sphere the depth camera misses is still surface a
reading on its few pixels of depth settles), and K a Gaussian kernel in 3D distance and
in CIELAB colour, the two things along which the field spreads a label. Its length scale
defaults to the field's own: the positional encoding (std 30 on x / 10) varies over about
5 cm. U(q) is the share of q's surface that no earlier reading of this head has reached
(`measured` in the maps): where the map stays unsure beside a reading, a second reading
there mostly repeats the first.

Travel: among candidates within `travel_tie` of the best score, the one nearest the arm's
tool is taken first (`tool_point` in the maps, when the loop gives it), since each metre
of travel is seconds of robot time that buy no information.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from probefield.selection.entropy_selector import pick_best
from probefield.selection.strategies import BoolArray, EntropyStrategy, Pixel, _as_uint8_rgb

#: Pixels of the map scored at once against the view's samples (bounds memory: ~10 MB).
CHUNK = 1024


def unread_share(points: NDArray, measured: NDArray, length_m: float) -> NDArray[np.float64]:
    """1 - max_r K(q, r) over the readings r taken (by 3D distance): how much of each
    pixel's surface no reading has yet reached. Where the map stays unsure next to a
    reading, another reading there would mostly repeat it (a spectrometer that reads
    wool 0.79 reads wool 0.79 again a centimetre away)."""
    share = np.ones(points.shape[:2])
    for r in np.asarray(measured, dtype=float).reshape(-1, 3):
        squared = ((points - r) ** 2).sum(-1) / length_m ** 2
        share = np.minimum(share, 1.0 - np.exp(-0.5 * np.nan_to_num(squared, nan=np.inf)))
    return share


def uncertain_mass(points: NDArray, lab: NDArray, entropy: NDArray, valid: NDArray,
                   length_m: float, colour_lab: float, stride: int,
                   sample_stride: int,
                   sources: NDArray | None = None) -> NDArray[np.float64]:
    """sum_q K(p, q) H(q) / N for every pixel p (NaN off `valid`), evaluated on a grid of
    `stride` and filled to full size; q runs over `sources` (default: the valid pixels;
    `points` must be finite on them) on a `sample_stride` grid."""
    h, w = entropy.shape
    # one feature per pixel whose squared distance is the kernel's exponent
    features = np.concatenate([points / length_m, lab / colour_lab], axis=-1).astype(np.float32)
    sample = np.zeros_like(valid)
    sample[::sample_stride, ::sample_stride] = True
    sample &= valid if sources is None else np.asarray(sources, dtype=bool)
    out = np.full((h, w), np.nan)
    if not sample.any():
        return out
    q, q_h = features[sample], entropy[sample].astype(np.float32)
    q_norm = (q ** 2).sum(-1)
    grid = np.zeros_like(valid)
    grid[::stride, ::stride] = True
    rows, cols = np.nonzero(grid & valid)
    mass = np.empty(rows.size)
    for start in range(0, rows.size, CHUNK):
        p = features[rows[start:start + CHUNK], cols[start:start + CHUNK]]
        squared = (p ** 2).sum(-1)[:, None] + q_norm[None] - 2.0 * (p @ q.T)
        mass[start:start + CHUNK] = np.exp(-0.5 * np.maximum(squared, 0.0)) @ q_h / q_h.size
    coarse = np.full((h, w), np.nan)
    coarse[rows, cols] = mass
    # fill every pixel from its grid cell's corner: the kernel is far wider than a cell
    filled = coarse[(np.arange(h) // stride * stride)[:, None], np.arange(w) // stride * stride]
    out[valid] = filled[valid]
    return out


@dataclass
class ReachStrategy(EntropyStrategy):
    """Entropy times the uncertain surface a reading would reach (see the module)."""

    length_m: float = 0.05
    colour_lab: float = 25.0
    travel_tie: float = 0.1
    stride: int = 2
    sample_stride: int = 3
    _cache: tuple[object, NDArray] | None = field(
        default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.length_m <= 0 or self.colour_lab <= 0:
            raise ValueError("length_m and colour_lab must be > 0")
        if not 0 <= self.travel_tie < 1:
            raise ValueError(f"travel_tie must be in [0, 1), got {self.travel_tie}")

    def scores(self, view_maps: Mapping[str, NDArray]) -> NDArray[np.float64]:
        """The score of every pixel of this view (cached: the ranking asks many times)."""
        entropy = view_maps.get("entropy", view_maps.get("uncertainty"))
        if self._cache is not None and self._cache[0] is entropy:
            return self._cache[1]
        raw = np.asarray(entropy, dtype=float)
        points = np.asarray(view_maps["points"], dtype=float)
        valid = np.isfinite(raw) & np.isfinite(points).all(-1)
        # the surface a reading settles includes what the capture's depth missed (a metal
        # sphere that is nearly all a specular hole): the map covers and is scored there,
        # though the arm can only act where the capture has depth
        surface = np.asarray(view_maps.get("field_points", points), dtype=float)
        surface = np.where(valid[..., None], points, surface)
        covered = np.isfinite(raw) & np.isfinite(surface).all(-1)
        lab = cv2.cvtColor(_as_uint8_rgb(view_maps["rgb"]), cv2.COLOR_RGB2LAB).astype(float)
        lab[..., 0] *= 100.0 / 255.0  # OpenCV's 8-bit L is scaled to 0..255
        lab[..., 1:] -= 128.0
        surface = np.where(covered[..., None], surface, 0.0)
        h = np.where(covered, raw, 0.0) * unread_share(surface, view_maps.get(
            "measured", np.zeros((0, 3))), self.length_m)
        # the table is labelled by the host, not by readings: its score (the coverage term
        # far from every reading) is no surface a reading would settle
        table = view_maps.get("table")
        sources = covered if table is None else covered & ~np.asarray(table, dtype=bool)
        # evaluated wherever the field has a surface: a pixel with depth fills from its
        # grid cell's corner, which may be a hole (the few pixels of depth on a specular
        # sphere all sat in cells whose corner was one, and scored nothing)
        mass = uncertain_mass(surface, lab, h, covered, self.length_m, self.colour_lab,
                              self.stride, self.sample_stride, sources)
        local = self.suppressed(raw)
        score = np.where(valid, local * np.nan_to_num(mass), np.nan)
        self._cache = (entropy, score)
        return score

    def choose(self, view_maps: Mapping[str, NDArray], allowed: BoolArray,
               rng: np.random.Generator) -> Pixel | None:
        score = self.scores(view_maps)
        allowed = np.asarray(allowed, dtype=bool) & np.isfinite(score)
        if not allowed.any():
            return None
        masked = np.where(allowed, score, -np.inf)
        best = float(masked.max())
        near_best = allowed & (masked >= best * (1.0 - self.travel_tie) - 1e-12)
        tool = view_maps.get("tool_point")
        if tool is None or self.travel_tie == 0:
            return pick_best(masked, near_best, rng)
        points = np.asarray(view_maps["points"], dtype=float)
        distance = np.linalg.norm(points - np.asarray(tool, dtype=float), axis=-1)
        return pick_best(np.where(near_best, -distance, -np.inf), near_best, rng)

