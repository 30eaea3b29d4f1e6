"""The modes of a run: each mode's built parts, its field head, its feasibility rules,
strategy and query masks, and the checks that refuse a mode before the robot moves."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from probefield.experiment.run_config import RunConfig, RunConfigError
from probefield.feasibility.mask import FeasibilityMask, QueryMask
from probefield.feasibility.rules import OffBoundaries, ReachRule, WorkspaceRule
from probefield.field.heads import HeadSpec
from probefield.scenes.schema import Scene
from probefield.selection.strategies import make_strategy
from probefield.selection.strategy_hooks import StrategyHooks
from probefield_sdk import CategoricalLabels, InteractionTarget, Pose
from probefield_sdk.mode_parts import ModeParts, build_mode
from probefield_sdk.sensor_guard import GuardedSensor

#: Candidates checked with the fallback pre-contact pose when a primitive gives none.
FALLBACK_STANDOFF_M = 0.05


class RunRefused(RuntimeError):
    """The run cannot start (missing capability, unusable scene); nothing has moved."""


@dataclass
class ActiveMode:
    parts: ModeParts
    head: HeadSpec
    feasibility: FeasibilityMask
    strategy: StrategyHooks
    queries: dict[int, QueryMask] = field(default_factory=dict)
    background: int | float | None = None
    #: The sensor as the primitive gets it: time-limited and checked against its spec.
    sensor: GuardedSensor = field(init=False)

    def __post_init__(self) -> None:
        self.sensor = GuardedSensor.for_mode(self.parts)

    @property
    def id(self) -> str:
        return self.parts.manifest.id

    def approach(self, point: np.ndarray, normal: np.ndarray) -> tuple[Pose, str]:
        """Where the primitive will first put its tool for a target here."""
        primitive = self.parts.primitive
        target = InteractionTarget(point, normal)
        if hasattr(primitive, "approach_pose"):
            return primitive.approach_pose(target)
        return Pose.approaching(target.point + FALLBACK_STANDOFF_M * target.normal,
                                -target.normal), "poke_tip"


def head_spec(parts: ModeParts) -> HeadSpec:
    return manifest_head(parts.manifest)


def manifest_head(m: Any) -> HeadSpec:
    """The field head a mode's manifest declares (its property and label space)."""
    space = m.label_space
    if isinstance(space, CategoricalLabels):
        return HeadSpec(m.property, "categorical", tuple(space.classes))
    return HeadSpec(m.property, "continuous", unit=space.unit, minimum=space.minimum,
                    maximum=space.maximum)


def label_name(parts: ModeParts, value: float) -> str:
    space = parts.manifest.label_space
    if isinstance(space, CategoricalLabels):
        return space.classes[int(value)]
    return f"{float(value):.3g} {space.unit}"


def activate(mode_id: str, config: RunConfig, registry: Any, backend: Any, scene: Scene,
             parts: ModeParts | None = None) -> ActiveMode:
    """The mode as this run drives it, from its `parts` (built here when not given), refused
    (before anything moves) when the robot lacks a capability it needs or another mode of
    the run maps the same property."""
    if parts is None:
        parts = build_mode(registry, mode_id, config.mode_settings.get(mode_id))
    missing = sorted(set(parts.manifest.needs) - set(backend.capabilities))
    if missing:
        raise RunRefused(f"mode {mode_id!r} needs {missing}, which this robot does not "
                         f"offer (it has {sorted(backend.capabilities)}); nothing moved")
    head = head_spec(parts)
    others = [m for m in config.modes if m != mode_id and
              registry.get(m).manifest.property == head.name]
    if others:
        raise RunRefused(f"modes {mode_id!r} and {others[0]!r} both map property "
                         f"{head.name!r}; run them separately")
    robot = scene.robot
    # the table is left out in each view's query mask, from the table model (measured depth
    # and colour): a height rule on the rendered geometry would also take in flat cloth
    rules = [parts.feasibility, WorkspaceRule(tuple(robot.workspace_low),
                                              tuple(robot.workspace_high)),
             ReachRule((0.0, 0.0), config.selection.reach_m), OffBoundaries()]
    try:
        strategy = StrategyHooks(make_strategy(config.strategy, registry,
                                               **config.strategy_options))
    except TypeError as exc:
        raise RunConfigError(f"strategy_options do not fit strategy "
                             f"{config.strategy!r}: {exc}") from None
    strategy.for_mode(parts.manifest)
    space = parts.manifest.label_space
    background = None
    if space.background is not None:
        background = (space.classes.index(space.background)
                      if isinstance(space, CategoricalLabels) else float(space.background))
    return ActiveMode(parts, head, FeasibilityMask(rules), strategy, background=background)
