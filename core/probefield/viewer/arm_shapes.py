"""The arm as the viewer draws it: the URDF's collision capsules, posed per configuration.

These are the shapes the planner checks and the simulator collides, so what a person sees
touching is what the planner thought was clear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from probefield.motion.kinematics import ArmKinematics
from probefield.robot_model.loading import Capsule, load_capsules


@dataclass(frozen=True)
class LinkShape:
    """One capsule as a mesh in its link's frame."""

    link: str
    mesh: trimesh.Trimesh


def _capsule_mesh(capsule: Capsule) -> trimesh.Trimesh:
    """A capsule p0-p1 of `radius` in its link's frame (a sphere when p0 == p1)."""
    p0, p1 = np.asarray(capsule.p0, float), np.asarray(capsule.p1, float)
    if capsule.length < 1e-9:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=capsule.radius)
        mesh.apply_translation(p0)
        return mesh
    mesh = trimesh.creation.capsule(height=capsule.length, radius=capsule.radius, count=[12, 12])
    # trimesh's capsule runs along +z from 0 to height
    axis = (p1 - p0) / capsule.length
    transform = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], axis)
    transform[:3, 3] = p0
    mesh.apply_transform(transform)
    return mesh


class ArmShapes:
    """The arm's capsules and their poses for a joint configuration."""

    def __init__(self, kinematics: ArmKinematics | None = None) -> None:
        self.kinematics = kinematics or ArmKinematics()
        self.links = [LinkShape(c.link, _capsule_mesh(c)) for c in load_capsules()
                      if c.link in self.kinematics.frame_index]

    def poses(self, q: NDArray) -> list[NDArray[np.float64]]:
        """The 4x4 pose of each of `links` at joints `q` (radians)."""
        transforms = self.kinematics.link_transforms_numpy(np.asarray(q, float).reshape(1, -1))
        index = self.kinematics.frame_index
        return [np.asarray(transforms[index[shape.link], 0], float) for shape in self.links]
