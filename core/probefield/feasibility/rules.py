"""Small per-pixel feasibility rules the core adds to a mode's own rule.

Each rule is a callable `rule(maps) -> (H, W) bool` (the SDK's `FeasibilityRule`
protocol), vectorised over the image, with a `name` that is recorded as the reason a pixel
was rejected. Every rule leaves invalid pixels infeasible, so combining them never lets a
pixel with no geometry through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from probefield.maps.table_model import TABLE_MARGIN_M, above_table
from probefield_sdk.geometry import SurfaceMaps

BoolArray = NDArray[np.bool_]


def _finite_valid(maps: SurfaceMaps) -> BoolArray:
    """Valid pixels whose point is finite: the precondition of every geometric rule."""
    return np.asarray(maps.valid, dtype=bool) & np.all(np.isfinite(maps.points), axis=-1)


@dataclass(frozen=True)
class WorkspaceRule:
    """Points inside the robot's workspace box (world frame, metres).

    The box is configuration (issue 5, safety): targets outside it are never proposed,
    whatever IK would say, so a mis-calibrated scene cannot send the arm somewhere odd.
    """

    low: tuple[float, float, float]
    high: tuple[float, float, float]
    name: str = "workspace"

    def __call__(self, maps: SurfaceMaps) -> BoolArray:
        points = np.nan_to_num(np.asarray(maps.points, dtype=float))
        inside = np.all((points >= np.asarray(self.low)) & (points <= np.asarray(self.high)), -1)
        return _finite_valid(maps) & inside


@dataclass(frozen=True)
class ReachRule:
    """Points within `max_radius_m` horizontally of the robot base.

    A cheap pre-filter before batched IK: far pixels would only fail IK, at a cost.
    """

    base_xy: tuple[float, float]
    max_radius_m: float = 0.8
    name: str = "reach"

    def __call__(self, maps: SurfaceMaps) -> BoolArray:
        xy = np.nan_to_num(np.asarray(maps.points, dtype=float)[..., :2])
        radius = np.linalg.norm(xy - np.asarray(self.base_xy, dtype=float), axis=-1)
        return _finite_valid(maps) & (radius <= self.max_radius_m)


@dataclass(frozen=True)
class OffTablePlane:
    """Points more than `margin_m` above the table top, by rendered height alone.

    For a mode's own rule or a scene without a table model; the experiment loop leaves the
    table out of its query masks from the table model instead (measured depth and colour),
    since rendered height alone would also take in a flat cloth.
    """

    margin_m: float = TABLE_MARGIN_M
    name: str = "table"

    def __call__(self, maps: SurfaceMaps) -> BoolArray:
        return _finite_valid(maps) & above_table(np.asarray(maps.height, dtype=float),
                                                 margin=self.margin_m)

    def on_table(self, maps: SurfaceMaps) -> BoolArray:
        """Valid pixels on the table plane: the ones to auto-label `table`."""
        return _finite_valid(maps) & ~self(maps)


@dataclass(frozen=True)
class OffBoundaries:
    """Valid pixels away from depth/normal discontinuities (`maps.usable()`).

    Boundaries are where a poke slips off an edge and where entropy peaks for the wrong
    reason; the renderer marks them, this rule keeps them out.
    """

    name: str = "boundary"

    def __call__(self, maps: SurfaceMaps) -> BoolArray:
        return np.asarray(maps.usable(), dtype=bool)
