"""Joint waypoints for one interaction: transfer to a pre-contact pose, act, retreat.

The transfer is the only free-space motion, so it is the one that needs planning: a straight
joint-space line when the collision world says it is free (the common case on a tabletop),
otherwise a short sampling fallback through via configurations (lift above the start and the
target, then random vias). That is far simpler than a full RRT and enough for a tabletop
scene; when it fails the candidate point is masked and the selector picks another.

The act phase is the robot's own guarded move (force and travel limited), so the plan gives its
direction and travel; its joint waypoints come from differential IK, for previews and for the
collision check, in which the tool links may touch the scene (they are meant to). Retreat
runs the act path back to the pre-contact pose.

A path flagged in collision is never returned: every returned transfer segment was checked by
`CollisionWorld.path_collides` (swept densely, see there) and found free. Transfers keep the
arm's full margin with every link, the tool's included; only close to a surface, where a
reading or a press happens, does the tool get its capped clearance, and there it moves only
along its own axis: a transfer into a pose near a surface ends with a straight approach
along the tool axis, and one that starts near or in contact (after a reading, a press or a
push) first retracts the tool `RETRACT_M` along its axis, the way it came in. When neither
that nor a lift clears a contact, or no free transfer exists, planning refuses with reason
`no_clear_path` and the arm stays where it is. Nothing here ever falls back to an
unchecked motion.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field

import numpy as np
import torch
from numpy.typing import NDArray

from probefield.motion.collision_world import TOOL_LINKS, CollisionWorld
from probefield.motion.contact_departure import (
    RETRACT_M,
    depart,
    few_stops,
    segments_free,
    straight_back_to,
    straight_tool_path,
    travel_clear,
)
from probefield.motion.differential_ik import DifferentialIK
from probefield.motion.kinematics import ArmKinematics, ArrayOrTensor
from probefield.motion.plan_types import LIFT_FRAME, NO_CLEAR_PATH, PlannerSettings, PlanningFailed
from probefield_sdk import Pose, unit

__all__ = ["NO_CLEAR_PATH", "RETRACT_M", "InteractionPlan", "PlannerSettings", "PlanningFailed",
           "act_path", "plan_interaction", "plan_joint_path", "plan_transfer"]

log = logging.getLogger(__name__)

#: How far back along the tool axis the straight last stretch into a goal near a surface
#: starts: further than a reading's standoff, so that it begins clear by the full margin.
APPROACH_M = 0.06


@dataclass(frozen=True)
class InteractionPlan:
    """Everything the executor needs: joint waypoints and the guarded move's parameters."""

    tool: str
    transfer: NDArray[np.float64]  # (k, dof): q_current ... q_pre, collision-free
    pre_contact_pose: Pose
    act_direction: NDArray[np.float64]  # (3,) unit, base frame
    act_travel_m: float  # travel limit of the guarded move from the pre-contact pose
    act: NDArray[np.float64]  # (m, dof) preview of the full-travel act motion
    retreat: NDArray[np.float64]  # (m, dof) back to the pre-contact pose
    vias: tuple[NDArray[np.float64], ...] = field(default_factory=tuple)

    @property
    def pre_contact_q(self) -> NDArray[np.float64]:
        """The configuration at the pre-contact pose (end of the transfer)."""
        return self.transfer[-1]


def plan_interaction(
    kinematics: ArmKinematics,
    world: CollisionWorld,
    q_current: ArrayOrTensor,
    point: NDArray,
    normal: NDArray,
    tool: str = "poke_tip",
    standoff_m: float = 0.05,
    act_distance_m: float = 0.02,
    act_direction: NDArray | None = None,
    settings: PlannerSettings | None = None,
) -> InteractionPlan:
    """Plan transfer, act and retreat for touching `point` (surface `normal`) with `tool`.

    The tool's z axis points along `act_direction` (default: into the surface, -normal); the
    pre-contact pose sits `standoff_m` back along it, and the act travel is standoff plus
    `act_distance_m` (reach the surface, then press or push that far).
    """
    s = settings or PlannerSettings()
    q0 = _numpy(q_current).reshape(-1)
    if world.in_collision(q0):
        raise PlanningFailed("collision", "the current configuration is in collision")
    approach = unit(-np.asarray(normal, float) if act_direction is None
                    else np.asarray(act_direction, float))
    pre = Pose.approaching(np.asarray(point, float) - standoff_m * approach, approach)
    q_pre = _solve(kinematics, pre.matrix, q0, tool)
    if q_pre is None:
        raise PlanningFailed("no_ik", f"pre-contact pose at {pre.position} unreachable")
    if world.in_collision(q_pre, margin=s.margin_m, measuring=tool):
        raise PlanningFailed("collision", "the pre-contact configuration collides")
    vias = _transfer_vias(kinematics, world, q0, q_pre, tool, s, measuring=tool)
    transfer = _waypoints(world, [q0, *vias, q_pre], s.max_step_rad)
    travel = standoff_m + act_distance_m
    act = act_path(kinematics, world, q_pre, pre, approach, travel, tool, s)
    return InteractionPlan(tool, transfer, pre, approach, travel, act, act[::-1].copy(),
                           tuple(vias))


def plan_transfer(
    kinematics: ArmKinematics, world: CollisionWorld, q_current: ArrayOrTensor, pose: Pose,
    tool: str, settings: PlannerSettings | None = None, goal_q: NDArray | None = None,
) -> list[NDArray[np.float64]]:
    """Joint configurations to move through (vias, then the goal) to put `tool` at `pose`.

    Every straight joint segment between consecutive configurations has passed the path
    check; raises PlanningFailed('no_ik' or 'collision') otherwise, so a colliding transfer
    is never returned to be executed. `goal_q`, an IK solution found earlier for this pose
    (the selection's), is used instead of solving again.
    """
    s = settings or PlannerSettings()
    q0 = _numpy(q_current).reshape(-1)
    goal = (_numpy(goal_q).reshape(-1) if goal_q is not None
            else _solve(kinematics, pose.matrix, q0, tool))
    if goal is None:
        raise PlanningFailed("no_ik", f"{tool} pose at {np.round(pose.position, 3)} unreachable")
    if world.in_collision(goal, margin=s.margin_m, measuring=tool):
        raise PlanningFailed("collision", f"{tool} at {np.round(pose.position, 3)} collides")
    back = straight_back_to(kinematics, world, q0, pose, tool, s)
    if back is not None:
        return back
    departed = depart(world, q0, s, kinematics)
    return _from_start(kinematics, world, q0, departed, goal, tool, s, measuring=tool)


def plan_joint_path(
    kinematics: ArmKinematics, world: CollisionWorld, q_current: ArrayOrTensor,
    goal: ArrayOrTensor, settings: PlannerSettings | None = None,
    measuring: str | None = None,
) -> list[NDArray[np.float64]]:
    """Joint configurations (vias, then `goal`) of a checked transfer to a joint goal.

    The scan's views and the experiment loop's return to its view are joint goals; like
    `plan_transfer`, every returned segment passed the path check. `measuring`: the tool
    that measures at `goal` (the selection's check of a target's joint solution): the
    capped clearance is then the probe's alone, for a press or a push (`CONTACT_LINKS`);
    None caps every tool link (the way back to a view: its fallback, when no transfer keeps
    the full margin, caps the sensors too).
    """
    s = settings or PlannerSettings()
    q0 = _numpy(q_current).reshape(-1)
    q_goal = _numpy(goal).reshape(-1)
    departed = depart(world, q0, s, kinematics)
    if world.in_collision(q_goal, margin=s.margin_m, measuring=measuring):
        raise PlanningFailed("collision", "the joint goal collides")
    return _from_start(kinematics, world, q0, departed, q_goal, LIFT_FRAME, s, measuring)


def _from_start(kinematics: ArmKinematics, world: CollisionWorld, q0: NDArray,
                departed: tuple[NDArray, list[NDArray]], goal: NDArray, tool: str,
                s: PlannerSettings, measuring: str | None = None
                ) -> list[NDArray[np.float64]]:
    """The departure (`depart`'s), then the transfer to `goal`. A start just clear of a
    surface (a pre-contact pose the arm came back to, a hair away from where it was
    planned) is left along the tool axis too when no transfer is found from where it is:
    the mirror of the straight approach it came in on."""
    start, departure = departed
    try:
        return [*departure, *_travel_to(kinematics, world, start, goal, tool, s,
                                        bool(departure), measuring)]
    except PlanningFailed:
        if departure:
            raise
        start, departure = depart(world, q0, s, kinematics, always=True)
        if not departure:
            raise
        return [*departure, *_travel_to(kinematics, world, start, goal, tool, s, True,
                                        measuring)]


def _travel_to(kinematics: ArmKinematics, world: CollisionWorld, start: NDArray,
               goal: NDArray, tool: str, s: PlannerSettings, departed: bool,
               measuring: str | None = None) -> list[NDArray]:
    """The vias and the goal of a transfer from `start` (free of contact).

    The tool links travel with the arm's full margin; only the last stretch into a goal
    near a surface (`_final_approach`, straight along the tool axis) uses the tool's capped
    clearance. When no transfer keeps the full margin, one that keeps the tool's cap (as
    close as a reading pose itself) is taken: still checked, only closer. A refusal after
    a departure from a contact is `no_clear_path`: the arm, still close to what it touched,
    has no checked way anywhere from there. With `measuring`, the cap is the probe's only,
    when it is the measuring tool.
    """
    approach = _final_approach(kinematics, world, goal, s, measuring)
    tries = [(approach, s.margin_m)]
    if not np.array_equal(world.margins(s.margin_m, s.margin_m, measuring),
                          world.margins(s.margin_m, None, measuring)):
        tries.append((approach, None))  # a cap that differs from the full margin
    if len(approach) > 1:
        tries.append(([goal], None))
    refused: PlanningFailed | None = None
    for ending, tool_margin in tries:
        try:
            vias = _transfer_vias(kinematics, world, start, ending[0], tool, s, tool_margin,
                                  measuring)
        except PlanningFailed as exc:
            refused = exc
            continue
        return [*vias, *ending]
    assert refused is not None
    if not departed:
        raise refused
    raise PlanningFailed(NO_CLEAR_PATH, f"{refused} after leaving the contact") from refused


def _final_approach(kinematics: ArmKinematics, world: CollisionWorld, goal: NDArray,
                    s: PlannerSettings, measuring: str | None = None) -> list[NDArray]:
    """[goal] for a goal clear by the full margin; else the configurations of a straight
    approach along the tool axis, from `APPROACH_M` back (clear by the full margin) to the
    goal, each segment checked with the tool's cap.

    A joint-space line into a pose a centimetre over a surface sweeps the tool sideways
    across whatever is next to it; the field's mesh is least exact at edges, where that
    sideways sweep grazes. Coming in along the axis, the tool meets only what lies ahead.
    When no such approach exists, [goal] (the transfer then keeps the tool's cap).
    """
    if travel_clear(world, goal, s)[0]:
        return [goal]
    back = straight_tool_path(kinematics, goal, s, back=APPROACH_M)[::-1]
    chain = few_stops(back)
    if not travel_clear(world, chain[0], s)[0] or not segments_free(world, chain, s,
                                                             measuring=measuring):
        return [goal]
    return chain


def _solve(kinematics: ArmKinematics, pose: NDArray, seed: NDArray, tool: str
           ) -> NDArray | None:
    q, ok = kinematics.solve_ik(pose[None], seeds=torch.as_tensor(seed), tool=tool)
    return q[0].double().cpu().numpy() if bool(ok[0]) else None


def _transfer_vias(kinematics: ArmKinematics, world: CollisionWorld, q0: NDArray,
                   q_pre: NDArray, tool: str, s: PlannerSettings,
                   tool_margin: float | None = None, measuring: str | None = None
                   ) -> list[NDArray]:
    """Via configurations of a free transfer: none if the straight line is free.

    Tries, in order: the straight line; lifting the tool (then the probe tip) to
    `safe_height_m` above the start and above the target (same orientations); then
    `random_tries` random vias around the midpoint, alone and combined with the lifts.
    Raises PlanningFailed('collision').
    `tool_margin` is the tool links' clearance (default: the world's cap; with `measuring`,
    as in `CollisionWorld.in_collision_batch`).
    """
    if segments_free(world, [q0, q_pre], s, tool_margin, measuring):
        return []
    lift_sets: list[list[NDArray]] = []
    # the tool's own frame lifted, and the probe tip's (what the selection's check lifts:
    # a push tool pitched down may have no IK at the safe height where the tip has one)
    for frame in dict.fromkeys((tool, LIFT_FRAME)):
        lifts: list[NDArray] = []
        for q_end in (q0, q_pre):
            lifted = _lifted(kinematics, q_end, frame, s.safe_height_m)
            if lifted is not None and not world.in_collision(
                    lifted, margin=s.margin_m, tool_margin=tool_margin, measuring=measuring):
                lifts.append(lifted)
        if lifts:
            lift_sets.append(lifts)
    candidates: list[list[NDArray]] = list(lift_sets)
    lifts = lift_sets[0] if lift_sets else []
    rng = np.random.default_rng(s.seed)
    lower = kinematics.lower.double().cpu().numpy()
    upper = kinematics.upper.double().cpu().numpy()
    middle = [0.5 * (lifts[0] + lifts[-1])] if lifts else []
    middle.append(0.5 * (q0 + q_pre))
    for k in range(s.random_tries):
        centre = middle[k % len(middle)]
        via = np.clip(centre + s.via_noise_rad * rng.standard_normal(len(q0)), lower, upper)
        candidates.append([via] if not lifts else [lifts[0], via, lifts[-1]])
    for vias in candidates:
        if any(world.in_collision(v, margin=s.margin_m, tool_margin=tool_margin,
                                  measuring=measuring) for v in vias):
            continue
        if segments_free(world, [q0, *vias, q_pre], s, tool_margin, measuring):
            log.debug("transfer found with %d vias", len(vias))
            return vias
    raise PlanningFailed("collision", "no collision-free transfer found")


#: Lift solutions by (kinematics, frame, configuration, height): IK restarts are random, so
#: the selection's check and the transfer it admitted would otherwise lift to different
#: configurations, and the transfer could fail where the check found a way.
_LIFTS: dict[tuple[int, str, bytes, float], NDArray | None] = {}


def _lifted(kinematics: ArmKinematics, q_end: NDArray, frame: str, height: float
            ) -> NDArray | None:
    """`q_end` with `frame` raised to `height` (same orientation), or None without IK."""
    key = (id(kinematics), frame, np.asarray(q_end, np.float64).round(9).tobytes(), height)
    if key not in _LIFTS:
        if len(_LIFTS) > 512:
            _LIFTS.clear()
        pose = kinematics.link_transforms_numpy(q_end)[kinematics.frame_index[frame], 0].copy()
        pose[2, 3] = max(pose[2, 3], height)
        _LIFTS[key] = _solve(kinematics, pose, q_end, frame)
    return _LIFTS[key]


def _waypoints(world: CollisionWorld, chain: list[NDArray], max_step: float) -> NDArray:
    """Dense joint waypoints along a chain of configurations, each joint junction once."""
    parts = [world.interpolate(a, b, max_step) for a, b in itertools.pairwise(chain)]
    return np.concatenate([parts[0], *[p[1:] for p in parts[1:]]])


def act_path(kinematics: ArmKinematics, world: CollisionWorld, q_pre: NDArray, pre: Pose,
             approach: NDArray, travel: float, tool: str, s: PlannerSettings) -> NDArray:
    """Joint waypoints of the full-travel act from `q_pre` (`tool` at `pre`) along
    `approach`; the arm behind the tool must stay free of everything, the tool may touch.

    A guarded move stops on force, not on the model: a press beside a taller object drives
    the hand down with the tip, and what the hand meets on the way is only felt once it is
    hit. Refused before it runs instead."""
    end = pre.offset(travel, approach).matrix
    ik = DifferentialIK(kinematics, tool)
    path = np.concatenate([q_pre[None], ik.cartesian_path(q_pre, end, s.act_steps)])
    hits = world.in_collision_batch(path, allowed=TOOL_LINKS, margin=0.0)
    if hits.any():
        first = int(np.argmax(hits))
        raise PlanningFailed("collision", f"the arm behind the {tool} would meet the scene "
                             f"{travel * first / max(len(path) - 1, 1) * 100:.1f} cm into "
                             f"the {travel * 100:.1f} cm act move")
    return path


def _numpy(x: ArrayOrTensor) -> NDArray[np.float64]:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().double().numpy()
    return np.asarray(x, dtype=np.float64)
