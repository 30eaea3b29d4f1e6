"""World-frame geometry shared by the host and modes, in plain numpy.

Conventions: metres, right-handed world frame with z up, the table top at `table_height`.
Normals point out of the surface. A tool pose's z axis is the tool's approach direction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.floating]
BoolArray = NDArray[np.bool_]

UP = np.array([0.0, 0.0, 1.0])


def unit(vector: FloatArray, eps: float = 1e-12) -> FloatArray:
    """Normalise the last axis; zero vectors stay zero instead of becoming NaN."""
    vector = np.asarray(vector, dtype=float)
    norm = np.linalg.norm(vector, axis=-1, keepdims=True)
    return np.where(norm > eps, vector / np.maximum(norm, eps), 0.0)


@dataclass(frozen=True)
class Pose:
    """A rigid transform: `position` (3,) and `rotation` (3, 3), world from local.

    `free_roll`, on a tool pose: what the tool does there does not depend on its turn about
    its own z axis (a round tip, a sensor with a round spot), so the host may turn it to
    whichever roll the arm reaches soonest. A rotation fixed by convention (`approaching`)
    can ask the wrist for a half turn or more between a camera view and a target: on the
    simulated Franka a poke's move out and its move back took about 7 s each with the
    convention and about 4 s with the roll the wrist was near.
    """

    position: FloatArray
    rotation: FloatArray = field(default_factory=lambda: np.eye(3))
    free_roll: bool = False

    def __post_init__(self) -> None:
        position = np.asarray(self.position, dtype=float).reshape(3)
        rotation = np.asarray(self.rotation, dtype=float).reshape(3, 3)
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-5) or not np.isclose(
            np.linalg.det(rotation), 1.0, atol=1e-5
        ):
            raise ValueError("Pose.rotation must be a proper rotation matrix (orthonormal, det +1)")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "rotation", rotation)

    @property
    def matrix(self) -> FloatArray:
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.position
        return out

    @classmethod
    def from_matrix(cls, matrix: FloatArray) -> Pose:
        matrix = np.asarray(matrix, dtype=float)
        if matrix.shape != (4, 4) or not np.allclose(matrix[3], [0, 0, 0, 1]):
            raise ValueError("expected a 4x4 homogeneous transform with last row [0, 0, 0, 1]")
        return cls(matrix[:3, 3], matrix[:3, :3])

    @classmethod
    def approaching(cls, position: FloatArray, approach: FloatArray, *,
                    free_roll: bool = False) -> Pose:
        """A tool pose at `position` whose z axis points along `approach`.

        The roll about the approach axis follows one convention so poses for nearby targets
        look alike and IK seeds transfer: for a side approach the tool x axis points as
        close to world up as possible (the wrist camera, mounted along tool +x, stays above
        the tool and clear of the table); for a near-vertical approach it follows world x.
        With `free_roll` that roll is only a default the host may turn away from.
        """
        z = unit(np.asarray(approach, dtype=float))
        if not np.any(z):
            raise ValueError("approach direction must be non-zero")
        ref = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.7 else np.array([1.0, 0.0, 0.0])
        x = unit(ref - z * (ref @ z))
        y = np.cross(z, x)
        return cls(position, np.stack([x, y, z], axis=1), free_roll)

    def offset(self, distance: float, along: FloatArray) -> Pose:
        """The same orientation (and `free_roll`) moved `distance` metres along world
        direction `along`."""
        return Pose(self.position + distance * unit(np.asarray(along, dtype=float)),
                    self.rotation, self.free_roll)


@dataclass(frozen=True)
class InteractionTarget:
    """Where the host asks a mode to act: a surface point chosen in a rendered view."""

    point: FloatArray
    normal: FloatArray
    pixel: tuple[int, int] = (0, 0)
    view: int = 0

    def __post_init__(self) -> None:
        point = np.asarray(self.point, dtype=float).reshape(3)
        normal = unit(np.asarray(self.normal, dtype=float).reshape(3))
        if not np.all(np.isfinite(point)) or not np.any(normal):
            raise ValueError("an interaction target needs a finite point and a non-zero normal")
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", normal)


@dataclass(frozen=True)
class SurfaceMaps:
    """Per-pixel geometry of one rendered view, the input of every feasibility rule.

    All arrays share the image shape (H, W). `points` and `normals` are in the world frame,
    `depth` in metres along the camera axis, `curvature` the magnitude of the surface's mean
    curvature in 1/m (0 on a plane, 1/r on a sphere of radius r). `valid` is False where
    nothing was hit or the depth is unreliable; rules must leave those pixels infeasible.
    """

    depth: FloatArray
    points: FloatArray
    normals: FloatArray
    curvature: FloatArray
    valid: BoolArray
    camera_position: FloatArray
    table_height: float = 0.0
    boundary: BoolArray | None = None

    def __post_init__(self) -> None:
        shape = np.shape(self.depth)
        if len(shape) != 2:
            raise ValueError(f"depth must be (H, W), got shape {shape}")
        checks = {
            "points": (*shape, 3),
            "normals": (*shape, 3),
            "curvature": shape,
            "valid": shape,
        }
        if self.boundary is not None:
            checks["boundary"] = shape
        for name, expected in checks.items():
            got = np.shape(getattr(self, name))
            if got != expected:
                raise ValueError(f"SurfaceMaps.{name} must have shape {expected}, got {got}")

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(np.shape(self.depth))  # type: ignore[return-value]

    @property
    def height(self) -> FloatArray:
        """Height of each point above the table top (m)."""
        return self.points[..., 2] - self.table_height

    @property
    def view_directions(self) -> FloatArray:
        """Unit vectors from the camera to each surface point."""
        return unit(self.points - np.asarray(self.camera_position, dtype=float))

    def usable(self) -> BoolArray:
        """Valid pixels that are not on an object boundary."""
        mask = np.asarray(self.valid, dtype=bool)
        if self.boundary is not None:
            mask = mask & ~np.asarray(self.boundary, dtype=bool)
        return mask


def angle_to(vectors: FloatArray, direction: FloatArray) -> FloatArray:
    """Angle (radians) between each vector of the last axis and one direction."""
    cos = np.clip(unit(vectors) @ unit(np.asarray(direction, dtype=float)), -1.0, 1.0)
    return np.arccos(cos)
