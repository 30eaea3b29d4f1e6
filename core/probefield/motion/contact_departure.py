"""Leaving a contact, and straight stretches along the tool axis.

After a press, a push or a reading the tool touches or nearly touches what it measured, so
every joint path from there "collides" and a joint-space line would drag the tool sideways
across it. The tool leaves the way it came in: straight back along its own axis (to the
pre-contact pose it came down from when that is the goal, `straight_back_to`), else
straight up, executed as a few checked joint segments (`few_stops`). Only the tool links
may touch on the way out, and only until the last configuration that touches
(`way_out`). The planner (`planner`) plans the rest of a transfer from where this ends.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from probefield.motion.collision_world import TOOL_LINKS, CollisionWorld
from probefield.motion.differential_ik import DifferentialIK
from probefield.motion.kinematics import ArmKinematics
from probefield.motion.plan_types import LIFT_FRAME, NO_CLEAR_PATH, PlannerSettings, PlanningFailed
from probefield_sdk import Pose, angle_to

#: How far a tool in contact backs off along its own axis (the approach it came in on)
#: before the rest of a transfer is planned: more than any mode's standoff-plus-press.
RETRACT_M = 0.08
#: How far the tool rises straight up to leave a contact the retract cannot leave.
ESCAPE_LIFT_M = 0.08
#: Straight joint segments a Cartesian stretch along the tool axis is executed in.
AXIS_SEGMENTS = 4
#: How near the way back along the tool axis a goal must lie to be retracted to in a
#: straight line (`straight_back_to`): a pre-contact pose the tool came down from is on
#: it to within the press's sideways give (a tip that slid off an edge, a few mm).
BACK_SIDEWAYS_M = 0.005
BACK_TILT_DEG = 2.0


def travel_clear(world: CollisionWorld, q: NDArray, s: PlannerSettings) -> NDArray[np.bool_]:
    """Which configurations keep the full margin with every link, the tool's included."""
    return ~world.in_collision_batch(np.atleast_2d(q), margin=s.margin_m, tool_margin=s.margin_m)

def segments_free(world: CollisionWorld, chain: list[NDArray], s: PlannerSettings,
          tool_margin: float | None = None, measuring: str | None = None) -> bool:
    return not any(world.path_collides(a, b, s.max_step_rad, s.margin_m,
                                       tool_margin=tool_margin, measuring=measuring)
                   for a, b in itertools.pairwise(chain))

def straight_tool_path(kinematics: ArmKinematics, q: NDArray, s: PlannerSettings, *,
              back: float = 0.0, up: float = 0.0) -> NDArray:
    """Joint configurations moving the tool in a straight line from `q` (first row `q`),
    by differential IK: `back` metres back along its own axis, then `up` metres up."""
    hand = kinematics.link_transforms_numpy(q)[kinematics.frame_index[LIFT_FRAME], 0]
    goal = hand.copy()
    goal[:3, 3] -= back * hand[:3, 2]  # every tool frame's +z is the tool axis
    goal[2, 3] += up
    ik = DifferentialIK(kinematics, LIFT_FRAME)
    return np.concatenate([q[None], ik.cartesian_path(q, goal, s.act_steps)])

def few_stops(path: NDArray, segments: int = AXIS_SEGMENTS) -> list[NDArray]:
    """A few configurations along a fine Cartesian path (its ends included): the robot
    moves between them in straight joint lines, each one checked."""
    keep = np.unique(np.linspace(0, len(path) - 1, segments + 1).round().astype(int))
    return [path[k] for k in keep]

def depart(world: CollisionWorld, q0: NDArray, s: PlannerSettings,
            kinematics: ArmKinematics, always: bool = False
            ) -> tuple[NDArray, list[NDArray]]:
    """(where planning starts, waypoints to get there) when the tool starts near or in
    contact with something.

    After a press or a push the tool touches (or nearly touches) the object or the table,
    so every path from there "collides"; after a reading it hovers a centimetre over the
    surface. The tool leaves the way it came in: a straight Cartesian retract of
    `RETRACT_M` along its own axis, else straight up (a tool that came in sideways under an
    overhang). Only the tool links may touch on the way, only until the last configuration
    that touches, and the whole retract is taken: where the model first says "clear" is
    where the mesh is least sure (the tool beside an edge it slid down). A joint path that
    drags the touching tool towards the goal is never taken: it sweeps the tool across
    whatever it touches. A tool near (not touching) a surface with no straight way back
    plans from where it is, with the tool's cap. `always`: retract even from a start clear
    by the full margin.
    """
    if not always and travel_clear(world, q0, s)[0]:
        return q0, []
    touching = world.in_collision(q0, margin=s.margin_m)
    if touching and world.in_collision(q0, allowed=TOOL_LINKS):
        raise PlanningFailed(NO_CLEAR_PATH, "the arm (not only its tool) is in contact: it "
                             "stays where it is")
    for path in escape_paths(q0, s, kinematics):
        chain = way_out(world, path, s)
        if chain is not None:
            return path[-1], chain
    if not touching:
        return q0, []
    raise PlanningFailed(NO_CLEAR_PATH, "no way out of the contact: neither retracting the "
                         f"tool {RETRACT_M * 100:.0f} cm along its axis nor lifting it "
                         f"{ESCAPE_LIFT_M * 100:.0f} cm gets it clear")

def way_out(world: CollisionWorld, path: NDArray, s: PlannerSettings
             ) -> list[NDArray] | None:
    """The waypoints (start left out) of a straight `path` out of a contact, or None where
    it is no way out: only the tool links may touch, and only until the last configuration
    that touches; clear from just after it. The retract runs back along the way the tool
    came in, which was checked clear when it came: what it crosses now is what the tool
    touches, or the old place of an object the act itself moved, still in the mesh and the
    last capture. A tool wholly inside such a place reads as free to FCL until it crosses
    the surface on its way out."""
    hits = np.flatnonzero(world.in_collision_batch(path, margin=s.margin_m))
    first = int(hits[-1]) + 1 if len(hits) else 0
    if first >= len(path) or world.in_collision_batch(path[:first], allowed=TOOL_LINKS).any():
        return None
    chain = few_stops(path)
    if first == 0 and not segments_free(world, chain, s):
        return None  # near, not touching: every segment must keep the cap
    return chain[1:]

def escape_paths(q0: NDArray, s: PlannerSettings, kinematics: ArmKinematics
                  ) -> list[NDArray]:
    """Straight tool motions out of a contact: back along the tool axis, then up."""
    return [straight_tool_path(kinematics, q0, s, back=RETRACT_M),
            straight_tool_path(kinematics, q0, s, up=ESCAPE_LIFT_M)]

def straight_back_to(kinematics: ArmKinematics, world: CollisionWorld, q0: NDArray,
                      pose: Pose, tool: str, s: PlannerSettings) -> list[NDArray] | None:
    """A straight line to `pose` where it lies back along the tool's own axis from a tool
    near or in contact (a press or a reading returning to its pre-contact pose): the
    retract stops there, instead of going `RETRACT_M` and coming back down to it. None:
    the goal is elsewhere, or that line is not clear (then `depart` and a transfer)."""
    if travel_clear(world, q0, s)[0]:
        return None
    frames = kinematics.link_transforms_numpy(q0)
    now = frames[kinematics.frame_index[tool], 0]
    lift = frames[kinematics.frame_index[LIFT_FRAME], 0]
    axis = now[:3, 2]
    offset = now[:3, 3] - pose.position  # straight back: a positive multiple of the axis
    distance = float(offset @ axis)
    sideways = float(np.linalg.norm(offset - distance * axis))
    tilt = np.radians(BACK_TILT_DEG)
    if not (0.0 < distance <= RETRACT_M and sideways <= BACK_SIDEWAYS_M
            and angle_to(axis, pose.rotation[:, 2]) <= tilt
            and angle_to(axis, lift[:3, 2]) <= tilt):
        return None
    if not pose.free_roll and angle_to(now[:3, 0], pose.rotation[:, 0]) > tilt:
        return None
    goal = now.copy()  # the tool's rotation now: the goal's, or a free roll kept
    goal[:3, 3] = pose.position
    path = np.concatenate([q0[None], DifferentialIK(kinematics, LIFT_FRAME).cartesian_path(
        q0, goal @ np.linalg.inv(now) @ lift, s.act_steps)])
    reached = kinematics.link_transforms_numpy(path[-1])[kinematics.frame_index[tool], 0]
    if np.linalg.norm(reached[:3, 3] - pose.position) > BACK_SIDEWAYS_M:
        return None
    # a way out of the contact, as `depart`'s, that ends where the goal's own check passes
    if world.in_collision(path[-1], margin=s.margin_m, measuring=tool):
        return None
    return way_out(world, path, s)
