"""Real runs in the simulator with faults injected into chosen interactions of the mode.

The mode's parts are wrapped by the SDK's `FaultInjector` (the kit's own, so the matrix
and a mode author's conformance check try the same faults); each fault goes off in its
own interaction, and the record says what the host made of it: the failed interaction's
reason, whether the run went on to its end, and whether the interaction after it
succeeded (the arm got back, the sensor guard was not blocked by a hung read).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from probefield_sdk.mode_parts import ModeParts
from probefield_sdk.testing.fault_checks import dry_run
from probefield_sdk.testing.faults import FAULTS, FaultInjector, MidMotion

#: The scene each built-in mode is tried on: one with ground truth of its property. Push
#: takes the three cylinders: a failed interaction masks a disc around its pixel, and the
#: heavy box's one pushable face ran out of targets (`no_target`) after two to four
#: interactions with faults in them.
SCENE_OF_MODE = {"poke": "tiny-test", "spectro": "tiny-test", "push": "push-cylinders"}
#: Faults per run where a scene offers few targets (a push run of five interactions).
FAULTS_PER_RUN = {"push": 2}
#: The sensor timeout (s) of a faulty run, so a hung read costs half a second, not ten.
RUN_TIMEOUT_S = 0.5
#: A short run: the scan and training cut to seconds (the map's quality is not the point).
SHORT_RUN = {
    "interactions": 3, "scan.geometry_s": 8.0, "scan.views": 6,
    "training.per_interaction_s": 0.5, "training.steps_per_second": 30.0,
    "selection.confident_below": None,
}
#: Per mode, what it needs beyond a short run. A scene-changing mode's field starts again
#: from one new frame after each interaction, and the planner's mesh is rebuilt from it:
#: with half a second of training that mesh is too rough to plan the next push against
#: (all but a dozen of some 500 feasible pixels were refused as `collision`), so push
#: keeps 2 s of training after a label (the default until it became 4 s) and the default
#: eight scan views.
MODE_RUN = {"push": {"training.per_interaction_s": 2.0, "scan.views": 8}}


@dataclass
class FaultRun:
    """What one faulty run recorded."""

    fault: str
    mode: str
    scene: str
    #: The interaction (1-based) the fault was armed for.
    interaction: int
    expected: str
    #: The reason recorded for the interaction the fault went off in (None: it succeeded).
    reason: str | None
    message: str | None
    status: str
    interactions: int
    #: Whether the interaction after the faulty one succeeded (None: there was none).
    next_succeeded: bool | None
    #: How often the fault went off (0: the mode never reached the faulty part).
    fired: int
    wall_s: float

    @property
    def ok(self) -> bool:
        return (self.reason == self.expected and self.status == "finished"
                and bool(self.next_succeeded))

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "ok": self.ok}


def mid_motion_of(parts: ModeParts) -> MidMotion:
    """Where the mode's primitive raises mid-motion, from a dry run on the kit's fake robot."""
    from probefield_sdk.testing.conformance import check_feasibility, fake_surfaces, pick_target
    from probefield_sdk.testing.synthetic_view import box_on_table_view

    maps = box_on_table_view()
    target = pick_target(parts, maps, check_feasibility(parts, maps))
    name = next(iter(fake_surfaces(parts, target)))
    return dry_run(parts, target, lambda: fake_surfaces(parts, target)[name]).mid_motion


def run_with_faults(out: Path, mode: str, faults: Mapping[int, str], *,
                    timeout_s: float = RUN_TIMEOUT_S, **overrides: Any
                    ) -> tuple[dict[str, Any], list[Any], list[FaultInjector]]:
    """Run `mode` on its scene (`SCENE_OF_MODE`) with `faults[n]` going off in interaction
    n; `overrides` change the run config (`SHORT_RUN` by default). Returns the run's
    metrics, its record's interactions and the injectors (how often each fault fired)."""
    from probefield.experiment.session import RunSession
    from probefield.record.run_record import RunRecord

    settings = {"scene": SCENE_OF_MODE.get(mode, "tiny-test"), "modes": [mode], **SHORT_RUN,
                **MODE_RUN.get(mode, {}), **overrides}
    session = RunSession.prepare(overrides=settings, out=out)
    injectors: list[FaultInjector] = []

    def inject(parts: ModeParts) -> ModeParts:
        wrapped = replace(parts, manifest=parts.manifest.model_copy(
            update={"sensor_timeout_s": timeout_s}))
        mid_motion = mid_motion_of(parts)
        for interaction, fault in sorted(faults.items()):
            injectors.append(FaultInjector(fault, on_interaction=interaction,
                                           mid_motion=mid_motion))
            wrapped = injectors[-1].wrap(wrapped)
        return wrapped

    session.wrap_parts(inject)
    try:
        metrics = session.run()
    finally:
        for injector in injectors:
            injector.release()
    return metrics, RunRecord.open(out).interactions(), injectors


def schedule(faults: list[str]) -> dict[int, str]:
    """Interaction -> fault: every other interaction from the 2nd, so each faulty one is
    preceded and followed by a clean one."""
    return {2 * (n + 1): fault for n, fault in enumerate(faults)}


def fault_batches(mode: str, faults: list[str] | None = None) -> list[list[str]]:
    """The faults of `mode` split into runs (`FAULTS_PER_RUN`; all in one by default)."""
    faults = list(FAULTS) if faults is None else faults
    size = FAULTS_PER_RUN.get(mode, len(faults)) or 1
    return [faults[i:i + size] for i in range(0, len(faults), size)]


def fault_matrix_run(out: Path, mode: str, faults: list[str] | None = None, *,
                     timeout_s: float = RUN_TIMEOUT_S, **overrides: Any) -> list[FaultRun]:
    """One run of `mode` with each of `faults` (default: all of `FAULTS`) in its own
    interaction (`schedule`), and one clean interaction after the last; a row per fault."""
    faults = list(FAULTS) if faults is None else faults
    planned = schedule(faults)
    started = time.perf_counter()
    metrics, entries, injectors = run_with_faults(
        out, mode, planned, timeout_s=timeout_s,
        **{**SHORT_RUN, **MODE_RUN.get(mode, {}), "interactions": 2 * len(faults) + 1,
           **overrides})
    wall_s = time.perf_counter() - started
    scene = str(overrides.get("scene", SCENE_OF_MODE.get(mode, "tiny-test")))
    rows = []
    for (interaction, fault), injector in zip(sorted(planned.items()), injectors, strict=True):
        faulty = entries[interaction - 1] if len(entries) >= interaction else None
        after = entries[interaction] if len(entries) > interaction else None
        rows.append(FaultRun(
            fault=fault, mode=mode, scene=scene, interaction=interaction,
            expected=FAULTS[fault].reason,
            reason=None if faulty is None or faulty.success else faulty.reason,
            message=None if faulty is None else faulty.message,
            status=str(metrics.get("status")), interactions=len(entries),
            next_succeeded=None if after is None else bool(after.success),
            fired=injector.fired, wall_s=wall_s,
        ))
    return rows
