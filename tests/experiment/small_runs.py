"""Small, fast runs of the experiment loop on the tiny scene, for the tests here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: A run small enough for the default suite: a few interactions, seconds of training,
#: counted in steps so that a busy CI machine trains these runs as much as an idle one.
SMALL = {
    "scene": "tiny-test", "interactions": 4, "scan.geometry_s": 8.0, "scan.views": 6,
    "training.per_interaction_s": 0.5, "training.steps_per_second": 30.0,
    "selection.confident_below": None,
}


def small_run(out: Path, on_event: Any = None, **overrides: Any) -> tuple[dict, Any]:
    """(metrics, session) of an in-process run writing to `out`."""
    from probefield.experiment.session import RunSession

    session = RunSession.prepare(overrides={**SMALL, **overrides}, out=out)
    return session.run(on_event=on_event), session
