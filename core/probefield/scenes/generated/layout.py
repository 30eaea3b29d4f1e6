"""Where generated objects stand: footprints on the table that keep a drawn gap (down to
touching), and now and then one object stacked on a rigid box.

A footprint is the convex polygon of the object's outline seen from above, so two boxes
can stand face to face with no gap, which circles around them could never show. Placement
is rejection sampling from the scene's own random stream: same seed, same layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: The part of the table objects are placed in (world x, y; m): in front of the robot,
#: inside its reach and the scan ring's view, as the hand-written scenes are.
AREA_X, AREA_Y = (0.36, 0.66), (-0.24, 0.24)
TRIES = 200


@dataclass
class Footprint:
    """An object's outline from above: a convex polygon (N, 2) about its centre."""

    outline: NDArray[np.float64]

    def at(self, centre: NDArray[np.float64], yaw: float) -> NDArray[np.float64]:
        c, s = np.cos(yaw), np.sin(yaw)
        return self.outline @ np.array([[c, s], [-s, c]]) + centre

    @property
    def radius(self) -> float:
        return float(np.linalg.norm(self.outline, axis=1).max())


def rectangle(size_x: float, size_y: float) -> Footprint:
    hx, hy = size_x / 2, size_y / 2
    return Footprint(np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]))


def disc(radius: float, sides: int = 16) -> Footprint:
    angles = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    # circumscribed polygon: the disc lies inside it, so a drawn gap is never undercut
    r = radius / np.cos(np.pi / sides)
    return Footprint(np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1))


def hull(points: NDArray[np.float64]) -> Footprint:
    """The convex hull (monotone chain) of 2D points, as a footprint about their centre."""
    pts = sorted(map(tuple, np.round(points, 6)))

    def half(seq: list) -> list:
        out: list = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    poly = np.array(lower[:-1] + upper[:-1], dtype=float)
    return Footprint(poly - (poly.min(0) + poly.max(0)) / 2)


def _cross(o: tuple, a: tuple, b: tuple) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def separation(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The largest gap between the two polygons' shadows on any edge normal (separating
    axis test): negative when they overlap; a lower bound of their distance otherwise."""
    best = -np.inf
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        pa, pb = a @ normals.T, b @ normals.T
        best = max(best, float(np.max(np.maximum(pb.min(0) - pa.max(0),
                                                 pa.min(0) - pb.max(0)))))
    return best


def polygons_gap(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The distance between two convex polygons; negative when they overlap (by how much,
    along the axis that separates them least)."""
    apart = separation(a, b)
    if apart <= 0:
        return apart
    # disjoint: the closest pair has a vertex of one polygon on the other's boundary
    return min(_points_to_boundary(a, b), _points_to_boundary(b, a))


def _points_to_boundary(points: NDArray[np.float64], poly: NDArray[np.float64]) -> float:
    """The smallest distance from any of `points` to the polygon's boundary."""
    a, ab = poly[None], (np.roll(poly, -1, axis=0) - poly)[None]
    rel = points[:, None, :] - a
    t = np.clip(np.sum(rel * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-12), 0, 1)
    return float(np.min(np.linalg.norm(rel - t[..., None] * ab, axis=2)))


@dataclass
class Placed:
    centre: NDArray[np.float64]
    yaw: float
    polygon: NDArray[np.float64]
    radius: float


def _clear(poly: NDArray[np.float64], centre: NDArray[np.float64], radius: float,
           other: Placed, wanted: float) -> bool:
    """At least `wanted` apart; the bounding circles settle most pairs without polygons."""
    if float(np.linalg.norm(centre - other.centre)) >= radius + other.radius + wanted:
        return True
    apart = separation(poly, other.polygon)
    if apart <= 0 or apart >= wanted:  # overlapping; or apart by at least that bound
        return apart > 0
    return polygons_gap(poly, other.polygon) >= wanted


def place(footprints: list[Footprint], gaps: list[float], rng: np.random.Generator,
          fixed: list[Placed] | None = None) -> list[Placed] | None:
    """A centre and yaw for each footprint in the area, each at least its drawn gap from
    every one placed before it; None when the area cannot take them all. `fixed`: those
    already placed (the first footprints), kept where they are."""
    placed: list[Placed] = list(fixed or [])
    for footprint, wanted in list(zip(footprints, gaps, strict=True))[len(placed):]:
        r = footprint.radius
        for _ in range(TRIES):
            centre = np.array([rng.uniform(AREA_X[0] + r, AREA_X[1] - r),
                               rng.uniform(AREA_Y[0] + r, AREA_Y[1] - r)])
            yaw = float(rng.uniform(0, np.pi))
            poly = footprint.at(centre, yaw)
            if all(_clear(poly, centre, r, other, wanted) for other in placed):
                placed.append(Placed(centre, yaw, poly, r))
                break
        else:
            return None
    return placed
