"""The turn of a free-roll tool pose about its own axis: the one the wrist is already near.

A pose a mode marks `free_roll` (a round tip, a round sensor spot) fixes where the tool is
and which way it points, not how it is turned about that axis. The roll `Pose.approaching`
gives it by convention asks the wrist, coming from a camera view, for up to half a turn of
joint 7 each way; the roll nearest the tool's current one needs almost none. The
nearest roll can lie past joint 7's limit, so a few others a quarter turn apart come after
it as alternatives, and the caller keeps whichever the arm reaches soonest.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from probefield_sdk import Pose

#: Turns tried after the nearest roll, in order (rad): a quarter turn either way, then half.
FALLBACK_TURNS_RAD = (np.pi / 2, -np.pi / 2, np.pi)


def turned(pose: Pose, angle: float) -> Pose:
    """`pose` turned by `angle` about its own z axis (position and axis unchanged)."""
    c, s = np.cos(angle), np.sin(angle)
    about_z = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Pose(pose.position, pose.rotation @ about_z, pose.free_roll)


def nearest_roll(pose: Pose, current: NDArray) -> Pose:
    """A free-roll `pose` turned so its x axis lies as close as it can to the x axis of
    `current` (the tool's rotation now, 3x3); any other pose as it is."""
    if not pose.free_roll:
        return pose
    z = pose.rotation[:, 2]
    x_now = np.asarray(current, dtype=float)[:, 0]
    x_wanted = x_now - z * (x_now @ z)
    if np.linalg.norm(x_wanted) < 1e-6:  # the tool points across the new axis: keep it
        return pose
    x, y = pose.rotation[:, 0], pose.rotation[:, 1]
    return turned(pose, float(np.arctan2(x_wanted @ y, x_wanted @ x)))


def roll_choices(pose: Pose, current: NDArray) -> list[Pose]:
    """The rolls to try for `pose`, preferred first: the nearest and its fallbacks for a
    free-roll pose, else the pose alone."""
    if not pose.free_roll:
        return [pose]
    nearest = nearest_roll(pose, current)
    return [nearest, *(turned(nearest, a) for a in FALLBACK_TURNS_RAD)]


def same_but_roll(a: Pose, b: Pose, atol: float = 1e-6) -> bool:
    """Whether two poses put the tool at the same point along the same axis; for free-roll
    poses that is the same target, whatever either's roll."""
    return bool(np.allclose(a.position, b.position, atol=atol)
                and np.allclose(a.rotation[:, 2], b.rotation[:, 2], atol=atol))
