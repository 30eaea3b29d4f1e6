"""Is a configuration, or a joint-space path, free of collisions with the table, the scene and
the arm itself?

The robot is the URDF's collision capsules placed by batched FK. Two kinds of pairs, two tools:
- robot vs environment (table box, scene meshes) goes to FCL, but only for the capsules whose
  bounding box meets an obstacle's bounding box: that prefilter is vectorised over every
  configuration of a batch, so most configurations never call FCL at all;
- robot vs robot is a capsule-capsule test, i.e. a segment-segment distance, which numpy does
  for every pair and every configuration at once.

Pairs that touch by construction are never checked: capsules on one rigid body (links joined
by fixed joints: link7, hand and the tool frames), bodies joined by a joint (adjacent links),
pairs already overlapping at the ready pose, and the base link against the table it stands on.
A named `allowed` set of links is not checked against the environment, so the poke tip may
touch the object it pokes during the act phase (it is still checked against the arm).

All geometry is in the robot base frame. A mesh is an FCL BVHModel, which reports surface
crossings only: a capsule wholly inside a closed mesh is not a collision. So a path is
checked swept, not sampled at fixed joint steps: `path_collides` subdivides it until no
point of any capsule moves more than that capsule's own (inflated) radius between two
checked configurations, so consecutive capsules overlap and cover the volume the link
sweeps. A path from a free start cannot then enter an object without one checked
configuration meeting its surface, however thin the object or fast the link. A lone
configuration deep inside an object is still not detected; every motion starts from a
checked one.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import fcl
import numpy as np
import trimesh
from jaxtyping import Bool, Float
from numpy.typing import NDArray

from probefield.motion.kinematics import ArmKinematics, ArrayOrTensor
from probefield.robot_model import Capsule, load_capsules
from probefield.robot_model.franka_parameters import READY_Q

log = logging.getLogger(__name__)

TABLE = "table"
#: Links of the tool that touch or hover close over what the robot measures.
TOOL_LINKS = frozenset({"poke_tip", "spectrometer", "thermometer", "wrist_camera"})
#: Tool frames that have no capsules of their own, and the link that carries them.
CARRIER = {"push_tip": "poke_tip"}
#: Links made to touch what they measure (the probe's rod and tip): the only ones a query
#: that names the measuring tool still caps, and only when that tool is theirs.
CONTACT_LINKS = frozenset({"poke_tip"})
#: Their clearance is capped at this by default: a spectrometer reads 5.5 cm from a surface,
#: where the probe tip passes within a centimetre of it by design. The arm keeps the full
#: margin; the planner asks for the full margin for the tool too (`tool_margin`) except on
#: the straight stretches along the tool axis into and out of such a pose. A query that names
#: the tool that measures (`measuring`) caps only the probe, and only for a press or a push
#: (`CONTACT_LINKS`): a reading tool stands 5 cm off its surface and nothing brings the
#: other links close by design (the probe tip brushing a mug's rim beside a spectrometer
#: reading did, and the spectrometer's body a box's edge beside the mug it read).
TOOL_MARGIN_M = 0.004


@dataclass(frozen=True)
class TableBox:
    """The table as a box whose top face is at z = `height`; defaults match the scene schema."""

    size: tuple[float, float] = (1.2, 0.9)
    center: tuple[float, float] = (0.5, 0.0)
    height: float = 0.0
    thickness: float = 0.04

    @classmethod
    def of(cls, table: Any) -> TableBox:
        """The box of a scene's (or a real cell's) table: anything with `size`, `center`,
        `height` and `thickness`."""
        return cls(tuple(table.size), tuple(table.center), table.height, table.thickness)


@dataclass
class _Obstacle:
    name: str
    obj: fcl.CollisionObject
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]


def _capsule_frame(capsule: Capsule) -> NDArray[np.float64]:
    """Pose of FCL's capsule frame (z along the segment, origin at its middle) in the link."""
    p0, p1 = np.asarray(capsule.p0), np.asarray(capsule.p1)
    frame = np.eye(4)
    frame[:3, 3] = 0.5 * (p0 + p1)
    axis = p1 - p0
    if np.linalg.norm(axis) > 1e-9:
        z = axis / np.linalg.norm(axis)
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        frame[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return frame


def segment_distances(p0: NDArray, p1: NDArray, q0: NDArray, q1: NDArray) -> NDArray:
    """Distance between segments p0-p1 and q0-q1, elementwise over leading axes (..., 3).

    Ericson's closest-point clamping, written with `where` so zero-length segments (spheres)
    and parallel segments need no branches.
    """
    eps = 1e-12
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    a_safe, e_safe = np.maximum(a, eps), np.maximum(e, eps)
    denom = a * e - b * b
    s = np.where(denom > eps, np.clip((b * f - c * e) / np.maximum(denom, eps), 0.0, 1.0), 0.0)
    t = np.where(e > eps, (b * s + f) / e_safe, 0.0)
    s = np.where(t < 0.0, np.clip(-c / a_safe, 0.0, 1.0), s)
    s = np.where(t > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    s = np.where(a > eps, s, 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest_p = p0 + s[..., None] * d1
    closest_q = q0 + t[..., None] * d2
    return np.linalg.norm(closest_p - closest_q, axis=-1)


class CollisionWorld:
    """The arm's capsules against a table, scene meshes and themselves."""

    def __init__(
        self,
        kinematics: ArmKinematics | None = None,
        table: TableBox | None = TableBox(),
        scene_mesh: trimesh.Trimesh | None = None,
        base_links: tuple[str, ...] = ("link0",),
        tool_margin: float = TOOL_MARGIN_M,
    ) -> None:
        self.kinematics = kinematics or ArmKinematics()
        self.capsules = load_capsules()
        self.base_links = frozenset(base_links)
        self.links = np.array([c.link for c in self.capsules])
        self._frame_idx = np.array([self.kinematics.frame_index[c.link] for c in self.capsules])
        self._local = np.stack([_capsule_frame(c) for c in self.capsules])  # (C, 4, 4)
        self._p0 = np.array([(*c.p0, 1.0) for c in self.capsules])  # (C, 4) homogeneous
        self._p1 = np.array([(*c.p1, 1.0) for c in self.capsules])
        self.radii = np.array([c.radius for c in self.capsules])
        self.tool_margin = float(tool_margin)
        self._is_tool = np.isin(self.links, list(TOOL_LINKS))
        self._objects: dict[tuple[float, ...], list[fcl.CollisionObject]] = {}
        self._obstacles: dict[str, _Obstacle] = {}
        self._env_masks: dict[tuple[str, frozenset[str]], NDArray[np.bool_]] = {}
        if table is not None:
            self.set_table(table)
        if scene_mesh is not None:
            self.add_mesh("scene", scene_mesh)
        self.self_pairs = self._self_collision_pairs()

    # ----------------------------------------------------------------- environment
    def set_table(self, table: TableBox) -> None:
        """Put the table box in the world (replacing any previous table)."""
        half = np.array([table.size[0] / 2, table.size[1] / 2, table.thickness / 2])
        centre = np.array([*table.center, table.height - table.thickness / 2])
        obj = fcl.CollisionObject(fcl.Box(*(2 * half)), fcl.Transform(centre))
        self._obstacles[TABLE] = _Obstacle(TABLE, obj, centre - half, centre + half)

    def add_mesh(self, name: str, mesh: trimesh.Trimesh) -> None:
        """Add (or replace) an obstacle mesh, e.g. the field's marching-cubes mesh."""
        model = fcl.BVHModel()
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int32)
        model.beginModel(len(vertices), len(faces))
        model.addSubModel(vertices, faces)
        model.endModel()
        obj = fcl.CollisionObject(model, fcl.Transform())
        self._obstacles[name] = _Obstacle(name, obj, vertices.min(0), vertices.max(0))
        log.debug("obstacle %s: %d faces", name, len(faces))

    def remove(self, name: str) -> None:
        """Drop an obstacle by name (no error if absent)."""
        self._obstacles.pop(name, None)

    @property
    def obstacles(self) -> tuple[str, ...]:
        """Names of the obstacles in the world."""
        return tuple(self._obstacles)

    def margins(self, margin: float, tool_margin: float | None = None,
                measuring: str | None = None) -> NDArray[np.float64]:
        """Per capsule clearance: `margin`, but at most `tool_margin` (default: the world's
        cap) for the tool links; with `measuring`, a tool frame, only for the probe when it
        is that tool's (`CONTACT_LINKS`)."""
        cap = self.tool_margin if tool_margin is None else tool_margin
        link = CARRIER.get(measuring, measuring)
        capped = self._is_tool if measuring is None else (
            (self.links == link) & (link in CONTACT_LINKS))
        return np.where(capped, min(margin, cap), margin)

    def _fcl_capsules(self, margins: NDArray[np.float64]) -> list[fcl.CollisionObject]:
        """FCL objects of the capsules inflated by their margins, cached per margins."""
        key = tuple(np.round(margins, 6).tolist())
        if key not in self._objects:
            objects = []
            for capsule, grow in zip(self.capsules, margins, strict=True):
                radius = capsule.radius + grow
                geometry = (fcl.Capsule(radius, capsule.length) if capsule.length > 1e-9
                            else fcl.Sphere(radius))
                objects.append(fcl.CollisionObject(geometry, fcl.Transform()))
            self._objects[key] = objects
        return self._objects[key]

    def _env_checked(self, obstacle: str, allowed: frozenset[str]) -> NDArray[np.bool_]:
        """Which capsules are tested against `obstacle` (cached: asked on every check)."""
        key = (obstacle, allowed)
        if key not in self._env_masks:
            skip = set(allowed) | (set(self.base_links) if obstacle == TABLE else set())
            self._env_masks[key] = ~np.isin(self.links, list(skip))
        return self._env_masks[key]

    def robot_points(self, points: NDArray, q: ArrayOrTensor, padding: float = 0.02
                     ) -> NDArray[np.bool_]:
        """Which world points (..., 3) lie on the arm itself at configuration `q`.

        A point within `padding` of any capsule counts: the robot's self-filter. Cameras on
        and around the arm see its links; left in, they would be mapped as objects and then
        planned around as obstacles wherever the arm happened to be.
        """
        _, p0, p1 = self._placed(np.asarray(q, dtype=float)[None])
        a, b = p0[0], p1[0]  # (C, 3)
        flat = np.asarray(points, dtype=float).reshape(-1, 3)
        ab = b - a
        length2 = np.maximum((ab * ab).sum(-1), 1e-12)
        on = np.zeros(len(flat), bool)
        for c in range(len(a)):
            t = np.clip(((flat - a[c]) @ ab[c]) / length2[c], 0.0, 1.0)
            nearest = a[c] + t[:, None] * ab[c]
            on |= ((flat - nearest) ** 2).sum(-1) <= (self.radii[c] + padding) ** 2
        return on.reshape(np.shape(points)[:-1])

    # ----------------------------------------------------------------- robot geometry
    def _placed(self, q: ArrayOrTensor) -> tuple[NDArray, NDArray, NDArray]:
        """World capsule frames (N, C, 4, 4) and segment ends (N, C, 3) x 2."""
        frames = self.kinematics.link_transforms_numpy(q)[self._frame_idx]
        links = frames.transpose(1, 0, 2, 3)  # (N, C, 4, 4)
        p0 = np.einsum("ncij,cj->nci", links, self._p0)[..., :3]
        p1 = np.einsum("ncij,cj->nci", links, self._p1)[..., :3]
        return links @ self._local, p0, p1

    def _self_collision_pairs(self) -> NDArray[np.int64]:
        """Capsule pairs (P, 2) worth checking for self-collision.

        Links joined by fixed joints form one rigid body; pairs on one body or on bodies joined
        by a joint are skipped, and so are pairs that already overlap at the ready pose (they
        overlap by design, e.g. around a compact wrist, and would make every pose collide).
        """
        body: dict[str, str] = {}
        parent_body: dict[str, str] = {}

        def walk(frame: object, current: str | None) -> None:
            name = frame.name  # type: ignore[attr-defined]
            fixed = frame.joint.joint_type == "fixed"  # type: ignore[attr-defined]
            body[name] = current if (fixed and current is not None) else name
            if body[name] != current and current is not None:
                parent_body[body[name]] = current
            for child in frame.children:  # type: ignore[attr-defined]
                walk(child, body[name])

        walk(self.kinematics.chain._root, None)
        bodies = [body[link] for link in self.links]
        pairs = []
        for i in range(len(bodies)):
            for j in range(i + 1, len(bodies)):
                a, b = bodies[i], bodies[j]
                if a == b or parent_body.get(a) == b or parent_body.get(b) == a:
                    continue
                pairs.append((i, j))
        candidate = np.array(pairs, dtype=np.int64)
        _, p0, p1 = self._placed(np.asarray(READY_Q))
        gap = self._pair_gaps(p0, p1, candidate)[0]
        touching = gap <= 0.0
        for i, j in candidate[touching]:
            log.debug("self pair %s/%s overlaps at READY_Q: not checked", self.links[i],
                      self.links[j])
        return candidate[~touching]

    def _pair_gaps(self, p0: NDArray, p1: NDArray, pairs: NDArray) -> NDArray:
        """Surface gap (N, P) of capsule pairs: segment distance minus both radii."""
        i, j = pairs[:, 0], pairs[:, 1]
        distance = segment_distances(p0[:, i], p1[:, i], p0[:, j], p1[:, j])
        return distance - self.radii[i] - self.radii[j]

    # ----------------------------------------------------------------- queries
    def in_collision_batch(
        self,
        q: ArrayOrTensor,
        allowed: frozenset[str] | set[str] = frozenset(),
        margin: float = 0.0,
        tool_margin: float | None = None,
        measuring: str | None = None,
    ) -> Bool[np.ndarray, " n"]:
        """Whether each configuration collides; capsules grow by `margin` [m] for the
        environment (a clearance; for the tool links at most `tool_margin`, by default the
        world's cap; with `measuring`, a tool frame, only for the probe and only when it is
        that tool's), while self-collision uses the true radii."""
        allowed = frozenset(allowed)
        frames, p0, p1 = self._placed(q)
        hit = (self._pair_gaps(p0, p1, self.self_pairs) < 0.0).any(axis=1)
        if not self._obstacles:
            return hit
        margins = self.margins(margin, tool_margin, measuring)
        radius = self.radii + margins
        lo = np.minimum(p0, p1) - radius[:, None]  # (N, C, 3)
        hi = np.maximum(p0, p1) + radius[:, None]
        objects = self._fcl_capsules(margins)
        request = fcl.CollisionRequest()
        for obstacle in self._obstacles.values():
            near = ((lo <= obstacle.hi).all(-1) & (hi >= obstacle.lo).all(-1)
                    & self._env_checked(obstacle.name, allowed) & ~hit[:, None])
            for n, c in zip(*np.nonzero(near), strict=True):
                if hit[n]:
                    continue
                obj = objects[c]
                obj.setTransform(fcl.Transform(frames[n, c, :3, :3], frames[n, c, :3, 3]))
                if fcl.collide(obj, obstacle.obj, request, fcl.CollisionResult()):
                    hit[n] = True
        return hit

    def in_collision(self, q: ArrayOrTensor, allowed: frozenset[str] | set[str] = frozenset(),
                     margin: float = 0.0, tool_margin: float | None = None,
                     measuring: str | None = None) -> bool:
        """Whether one configuration (7,) collides (see `in_collision_batch`)."""
        return bool(self.in_collision_batch(np.asarray(q)[None], allowed, margin,
                                            tool_margin, measuring)[0])

    def min_distance(self, q: ArrayOrTensor,
                     allowed: frozenset[str] | set[str] = frozenset()) -> float:
        """Smallest surface gap [m] of one configuration over checked pairs; <= 0 in contact.

        Slower than `in_collision` (every pair goes to FCL's distance query); meant for
        reporting clearance, not for the inner loop.
        """
        allowed = frozenset(allowed)
        frames, p0, p1 = self._placed(np.asarray(q)[None] if np.ndim(q) == 1 else q)
        best = float(self._pair_gaps(p0, p1, self.self_pairs).min(initial=math.inf))
        objects = self._fcl_capsules(self.margins(0.0))
        for obstacle in self._obstacles.values():
            for c in np.nonzero(self._env_checked(obstacle.name, allowed))[0]:
                obj = objects[c]
                obj.setTransform(fcl.Transform(frames[0, c, :3, :3], frames[0, c, :3, 3]))
                gap = fcl.distance(obj, obstacle.obj, fcl.DistanceRequest(),
                                   fcl.DistanceResult())
                best = min(best, max(gap, 0.0))  # FCL answers -1 when they overlap
        return best

    def interpolate(self, q_from: ArrayOrTensor, q_to: ArrayOrTensor,
                    max_step_rad: float = 0.05) -> Float[np.ndarray, "steps dof"]:
        """Straight joint-space waypoints, ends included, no joint moving more than a step."""
        a = np.asarray(q_from, dtype=np.float64).reshape(-1)
        b = np.asarray(q_to, dtype=np.float64).reshape(-1)
        steps = max(1, math.ceil(float(np.abs(b - a).max()) / max_step_rad))
        return a + np.linspace(0.0, 1.0, steps + 1)[:, None] * (b - a)

    def swept(self, q_from: ArrayOrTensor, q_to: ArrayOrTensor, max_step_rad: float = 0.05,
              margin: float = 0.0, tool_margin: float | None = None,
              measuring: str | None = None) -> Float[np.ndarray, "steps dof"]:
        """Waypoints of the straight joint path, ends included, dense enough that between
        two consecutive ones no capsule moves more than its radius plus its `margin`.

        A rigid motion moves the points of a segment by an affine function of their place
        on it, so the ends bound every point of the capsule (up to the curvature of the
        path between two waypoints, which `max_step_rad` keeps small).
        """
        coarse = self.interpolate(q_from, q_to, max_step_rad)
        if len(coarse) < 2:
            return coarse
        _, p0, p1 = self._placed(coarse)
        moved = np.maximum(np.linalg.norm(np.diff(p0, axis=0), axis=-1),
                           np.linalg.norm(np.diff(p1, axis=0), axis=-1))  # (N-1, C)
        reach = self.radii + self.margins(margin, tool_margin, measuring)
        splits = np.maximum(1, np.ceil((moved / reach).max(axis=1))).astype(int)
        parts = [coarse[:1]]
        for k, a, b in zip(splits, coarse[:-1], coarse[1:], strict=True):
            parts.append(a + np.linspace(0.0, 1.0, k + 1)[1:, None] * (b - a))
        return np.concatenate(parts)

    def path_collides(
        self,
        q_from: ArrayOrTensor,
        q_to: ArrayOrTensor,
        max_step_rad: float = 0.05,
        margin: float = 0.01,
        allowed: frozenset[str] | set[str] = frozenset(),
        tool_margin: float | None = None,
        measuring: str | None = None,
    ) -> bool:
        """Whether the straight joint path collides anywhere along its swept volume
        (`swept`), with `margin` [m] of clearance to the environment (`tool_margin` and
        `measuring` as in `in_collision_batch`); all waypoints go through one batched
        check."""
        waypoints = self.swept(q_from, q_to, max_step_rad, margin, tool_margin, measuring)
        return bool(self.in_collision_batch(waypoints, allowed, margin, tool_margin,
                                            measuring).any())
