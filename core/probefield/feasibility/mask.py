"""Combining feasibility rules into one mask, remembering what was tried, and checking IK.

Data flows one way: the selector proposes pixels, this module says which can be acted on
(geometry rules, then batched IK and a collision-free path), and every rejection is
remembered with its reason so no pixel is tested twice and a run can report why targets
were refused.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from probefield_sdk.geometry import SurfaceMaps

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int_]
Rule = Callable[[SurfaceMaps], BoolArray]

#: Reason code of a pixel nothing has rejected.
FEASIBLE = -1


def rule_name(rule: Rule) -> str:
    """A rule's recorded name: its `name` attribute, else the function or class name."""
    name = getattr(rule, "name", None)
    if isinstance(name, str):
        return name
    return getattr(rule, "__name__", type(rule).__name__)


class FeasibilityMask:
    """Several per-pixel rules combined into one mask, with the first rejecting rule kept.

    Rules are evaluated in order; a pixel's reason is the index of the first rule that
    rejected it, which is what a user wants to see ("why was nothing picked on the box?").
    """

    def __init__(self, rules: Sequence[Rule]) -> None:
        self.rules = list(rules)
        self.names = [rule_name(rule) for rule in self.rules]

    def evaluate(self, maps: SurfaceMaps) -> tuple[BoolArray, IntArray]:
        """(feasible (H, W) bool, reasons (H, W) int: first rejecting rule's index or -1)."""
        reasons = np.full(maps.shape, FEASIBLE, dtype=int)
        for index, rule in enumerate(self.rules):
            ok = np.asarray(rule(maps), dtype=bool)
            if ok.shape != maps.shape:
                raise ValueError(
                    f"feasibility rule {self.names[index]!r} returned shape {ok.shape}, "
                    f"expected {maps.shape}"
                )
            reasons[(reasons == FEASIBLE) & ~ok] = index
        return reasons == FEASIBLE, reasons

    def summary(self, reasons: IntArray) -> dict[str, int]:
        """Pixel count per rejecting rule name (and 'feasible'), for logs and reports."""
        counts = {"feasible": int((reasons == FEASIBLE).sum())}
        for index, name in enumerate(self.names):
            counts[name] = int((reasons == index).sum())
        return counts


class QueryMask:
    """Pixels already tried or found infeasible, each with the reason recorded.

    The first reason recorded for a pixel is kept: later marks only add new pixels, so a
    pixel refused for 'no_ik' is not relabelled 'tried' by a neighbour's disc.
    """

    def __init__(self, shape: tuple[int, int]) -> None:
        self.shape = (int(shape[0]), int(shape[1]))
        self.codes = np.full(self.shape, FEASIBLE, dtype=int)
        self.reason_names: list[str] = []
        self._rows, self._cols = np.ogrid[: self.shape[0], : self.shape[1]]

    def _code(self, reason: str) -> int:
        if reason not in self.reason_names:
            self.reason_names.append(reason)
        return self.reason_names.index(reason)

    def mark(self, row: int, col: int, reason: str = "tried", radius_px: int = 0) -> None:
        """Exclude the pixel and a disc of `radius_px` around it, recording `reason`.

        A radius > 0 keeps the next query from landing next to a failed one, where IK or
        the path would almost surely fail the same way.
        """
        disc = (self._rows - row) ** 2 + (self._cols - col) ** 2 <= radius_px**2
        self.mark_mask(disc, reason)

    def mark_mask(self, mask: BoolArray, reason: str) -> None:
        """Exclude every pixel of a boolean mask (e.g. a rule's rejections) with `reason`."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != self.shape:
            raise ValueError(f"mask shape {mask.shape} does not match {self.shape}")
        self.codes[mask & (self.codes == FEASIBLE)] = self._code(reason)

    @property
    def allowed(self) -> BoolArray:
        """Pixels not yet tried nor found infeasible."""
        return self.codes == FEASIBLE

    def reason_at(self, row: int, col: int) -> str | None:
        """Why a pixel is excluded, or None if it is still allowed."""
        code = int(self.codes[row, col])
        return None if code == FEASIBLE else self.reason_names[code]

    def summary(self) -> dict[str, int]:
        """Excluded pixel count per reason."""
        return {name: int((self.codes == i).sum()) for i, name in enumerate(self.reason_names)}


class Kinematics(Protocol):
    """What find_feasible needs of `probefield.motion.kinematics.ArmKinematics`."""

    def solve_ik(self, target_poses: Any, seeds: Any = None, tool: str = "poke_tip"
                 ) -> tuple[Any, Any]: ...


class PathChecker(Protocol):
    """What find_feasible needs of `probefield.motion.collision_world.CollisionWorld`."""

    def path_collides(self, q_from: Any, q_to: Any) -> bool: ...


def _numpy(value: Any) -> np.ndarray:
    """Torch tensors (any device) or arrays as numpy, without importing torch here."""
    if hasattr(value, "detach"):
        value = value.detach().cpu().numpy()
    return np.asarray(value)


def find_feasible(
    candidates: Sequence[tuple[int, int]],
    maps: SurfaceMaps,
    kinematics: Kinematics,
    world: PathChecker,
    pose_for_target: Callable[[np.ndarray, np.ndarray], np.ndarray],
    q_current: np.ndarray,
    query_mask: QueryMask | None = None,
    batch: int = 32,
    tool: str = "poke_tip",
    mark_radius_px: int = 0,
) -> tuple[int, np.ndarray] | None:
    """(index, joint solution) of the first candidate with IK and a free path, else None.

    Candidates are checked best-first in batches: one batched IK call per batch (the
    expensive part, amortised), then path checks from `q_current` in order for the IK
    successes only, stopping at the first free one. Rejected candidates are marked in
    `query_mask` as 'invalid', 'no_ik' or 'collision'; candidates after the winner are left
    untouched since they were never fully checked.

    `pose_for_target` gives one tool pose (4x4) or several alternatives for the same
    target (k x 4 x 4, a free-roll tool's rolls): every alternative goes into the same IK
    batch, and of those solved the one the arm reaches soonest from `q_current` (the
    largest joint change, the duration of a joint move) is tried first.
    """
    q_current = _numpy(q_current).astype(float).reshape(-1)
    valid = np.asarray(maps.valid, dtype=bool)

    def reject(row: int, col: int, reason: str) -> None:
        if query_mask is not None:
            query_mask.mark(row, col, reason, mark_radius_px)

    for start in range(0, len(candidates), batch):
        chunk = [(int(r), int(c)) for r, c in candidates[start : start + batch]]
        usable = [k for k, (r, c) in enumerate(chunk) if valid[r, c]]
        for r, c in chunk:
            if not valid[r, c]:
                reject(r, c, "invalid")
        if not usable:
            continue
        choices = [np.asarray(pose_for_target(maps.points[chunk[k]], maps.normals[chunk[k]]),
                              float).reshape(-1, 4, 4) for k in usable]
        owner = np.repeat(np.arange(len(usable)), [len(c) for c in choices])
        q, success = kinematics.solve_ik(np.concatenate(choices), seeds=q_current, tool=tool)
        q, success = _numpy(q), _numpy(success).astype(bool).reshape(-1)
        travel = np.abs(q - q_current).max(axis=-1)
        for j, k in enumerate(usable):
            r, c = chunk[k]
            solved = np.flatnonzero((owner == j) & success)
            if not len(solved):
                reject(r, c, "no_ik")
                continue
            for row in solved[np.argsort(travel[solved], kind="stable")]:
                if not world.path_collides(q_current, q[row]):
                    return start + k, q[row]
            reject(r, c, "collision")
    return None
