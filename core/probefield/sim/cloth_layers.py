"""Stacking settled cloths so each lies on top of the ones dropped below it.

MuJoCo's flex contact acts between the sheets' vertices (spheres of half the thickness,
2.5 cm apart on a 12x12 grid of a 30 cm sheet), so thin sheets falling a few centimetres
pass through each other between vertices. Rendered as is, the lower sheet shows through
the upper one in blobs that no real pile has, and the ground truth (which sheet is seen)
follows those blobs instead of the sheets' outlines. Here each sheet is refined to a fine
grid and lifted, where needed, to rest on the table and on every sheet dropped below it:
its drape (the wrinkles the physics gave it) is kept, its interpenetration removed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

#: Largest vertex spacing (m) of a refined sheet: small against the few-mm steps that
#: separate sheets, so a lower sheet cannot poke through an upper one between vertices.
FINE_SPACING_M = 0.006
#: Extra gap (m) between one sheet's top face and the next sheet's bottom face.
CLEARANCE_M = 0.0005


@dataclass
class ClothSheet:
    """One sheet as a vertex grid (nx, ny, 3), MuJoCo's flex grid order (ix, iy)."""

    name: str
    vertices: NDArray[np.float64]
    thickness: float
    drop_height: float


def refine(grid: NDArray[np.float64], factor: int) -> NDArray[np.float64]:
    """Bilinear refinement of a vertex grid: (nx, ny, 3) -> ((nx-1)*f+1, (ny-1)*f+1, 3)."""
    if factor <= 1:
        return grid.copy()

    def along(a: NDArray, axis: int) -> NDArray:
        n = a.shape[axis]
        t = np.linspace(0.0, n - 1, (n - 1) * factor + 1)
        i0 = np.minimum(np.floor(t).astype(int), n - 2)
        w = (t - i0).reshape([-1 if k == axis else 1 for k in range(a.ndim)])
        return np.take(a, i0, axis) * (1 - w) + np.take(a, i0 + 1, axis) * w

    return along(along(grid, 0), 1)


def refinement_factor(size: tuple[float, float], grid: tuple[int, int],
                      spacing_m: float = FINE_SPACING_M) -> int:
    """How many fine cells per settled cell keep the spacing at or under `spacing_m`."""
    coarse = max(size[0] / (grid[0] - 1), size[1] / (grid[1] - 1))
    return max(1, math.ceil(coarse / spacing_m))


def smooth_lift(lift: NDArray[np.float64]) -> NDArray[np.float64]:
    """The lift spread over the neighbouring vertices, never below what each one needs.

    Lifting vertices one by one leaves dents between a lifted vertex and its neighbour
    just off the sheet below; a sheet drapes over an edge instead.
    """
    spread = cv2.GaussianBlur(cv2.dilate(lift, np.ones((3, 3), np.uint8)), (5, 5), 1.0)
    return np.maximum(spread, lift).ravel()


def stack(sheets: list[ClothSheet], table_height: float) -> dict[str, NDArray[np.float64]]:
    """Each sheet's (refined) vertex grid lifted to lie above the table and the sheets
    below it; a sheet dropped from higher lands later, so it goes on top (ties: file order).

    A vertex's support is the highest top face of the sheets already placed within three
    quarters of a fine cell's diagonal of it, so the gaps between their vertices are
    covered too.
    """
    placed_xy: list[NDArray] = []
    placed_top: list[NDArray] = []
    out: dict[str, NDArray[np.float64]] = {}
    for sheet in sorted(sheets, key=lambda s: s.drop_height):
        grid = sheet.vertices.copy()
        flat = grid.reshape(-1, 3)
        half = sheet.thickness / 2
        need = np.full(len(flat), table_height + half)
        if placed_xy:
            xy, top = np.concatenate(placed_xy), np.concatenate(placed_top)
            radius = FINE_SPACING_M * math.sqrt(2) * 0.75
            for k, hits in enumerate(cKDTree(xy).query_ball_point(flat[:, :2], radius)):
                if hits:
                    need[k] = max(need[k], float(top[hits].max()) + half + CLEARANCE_M)
        flat[:, 2] += smooth_lift(np.maximum(need - flat[:, 2], 0.0).reshape(grid.shape[:2]))
        placed_xy.append(flat[:, :2].copy())
        placed_top.append(flat[:, 2] + half)
        out[sheet.name] = grid
    return out
