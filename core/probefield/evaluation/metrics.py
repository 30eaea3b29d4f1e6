"""The numbers a run is judged by; `docs/metrics.md` defines each one precisely.

All take per-pixel images of one view. Pixels without ground truth (background, the robot:
class -1, or NaN for continuous properties) and pixels the map did not render are left out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

#: Probability at or above which a wrong prediction counts as falsely confident.
CONFIDENT = 0.9
#: Ground-truth magnitudes below this are left out of the relative error (no division by ~0).
RELATIVE_FLOOR = 1e-6


def class_index_map(scene_classes: Sequence[str], head_classes: Sequence[str]) -> NDArray:
    """For each scene class index, the head's index of the same name (-1 if the head has none).

    The scene and the mode may list classes in different orders (`poke` has
    table/rigid/soft, a scene may say table/soft/rigid); names are what must agree.
    """
    return np.array([list(head_classes).index(c) if c in head_classes else -1
                     for c in scene_classes], dtype=int)


def to_head_classes(truth: NDArray, mapping: NDArray) -> NDArray:
    """Ground-truth class image (scene indices, -1 none) in head indices (-1 none)."""
    truth = np.asarray(truth)
    out = np.full(truth.shape, -1, dtype=int)
    ok = truth >= 0
    out[ok] = mapping[truth[ok]]
    return out


def miou(predicted: NDArray, truth: NDArray) -> float:
    """Mean over the ground-truth classes present of |pred = c and truth = c| / |either|.

    Only pixels with ground truth count (predictions elsewhere cannot be wrong), and a class
    the view does not contain is not averaged in.
    """
    predicted, truth = np.asarray(predicted), np.asarray(truth)
    scored = truth >= 0
    classes = np.unique(truth[scored])
    if classes.size == 0:
        return float("nan")
    ious = []
    for c in classes:
        hit = predicted[scored] == c
        true = truth[scored] == c
        ious.append((hit & true).sum() / max((hit | true).sum(), 1))
    return float(np.mean(ious))


def false_confidence(predicted: NDArray, confidence: NDArray, truth: NDArray,
                     threshold: float = CONFIDENT) -> float:
    """Share of scored pixels predicted wrongly with probability >= `threshold`.

    The paper's point: a map can look right on average and still be sure of wrong things;
    those are the pixels entropy-driven queries never revisit.
    """
    scored = np.asarray(truth) >= 0
    if not scored.any():
        return float("nan")
    wrong = (np.asarray(predicted) != truth) & (np.asarray(confidence) >= threshold)
    return float((wrong & scored).sum() / scored.sum())


def continuous_errors(predicted: NDArray, truth: NDArray) -> dict[str, float]:
    """Mean absolute error (the property's unit) and mean relative error over scored pixels."""
    predicted, truth = np.asarray(predicted, float), np.asarray(truth, float)
    scored = np.isfinite(truth) & np.isfinite(predicted)
    if not scored.any():
        return {"l1": float("nan"), "relative_error": float("nan")}
    error = np.abs(predicted[scored] - truth[scored])
    big = np.abs(truth[scored]) > RELATIVE_FLOOR
    relative = float((error[big] / np.abs(truth[scored][big])).mean()) if big.any() else float(
        "nan")
    return {"l1": float(error.mean()), "relative_error": relative}


def first_reaching(curve: Sequence[Mapping[str, float]], key: str, level: float
                   ) -> Mapping[str, float] | None:
    """The first curve point whose `key` reaches `level` (None: never)."""
    for point in curve:
        value = point.get(key)
        if value is not None and np.isfinite(value) and value >= level:
            return point
    return None


def interactions_to(curve: Sequence[Mapping[str, float]], key: str, level: float
                    ) -> int | None:
    """NoI@level: the first interaction count whose `key` reaches `level` (None: never)."""
    point = first_reaching(curve, key, level)
    return None if point is None else int(point["interactions"])


def robot_time_to(curve: Sequence[Mapping[str, float]], key: str, level: float
                  ) -> float | None:
    """Robot seconds (`RunState.robot_s`, scan included) until `key` first reaches `level`
    (None: never, or a record from before robot time was kept)."""
    point = first_reaching(curve, key, level)
    return None if point is None or "robot_s" not in point else float(point["robot_s"])
