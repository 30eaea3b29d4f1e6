"""Recorded traces back as `Trace` objects, for converter regression tests.

A run record keeps every interaction's raw channels in `traces/NNNN.npz` and, in that
interaction's line of `interactions.jsonl`, the mode id, each channel's unit and the
trace's `meta`. Reading both gives the trace the converter saw, so a reading that once
broke (or fooled) a converter can be replayed against every later version of it. The
SDK reads the files itself: it must not import the probefield core.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from probefield_sdk.parts import Trace

INTERACTIONS = "interactions.jsonl"


def _entry(root: Path, index: int) -> dict[str, Any]:
    path = root / INTERACTIONS
    if not path.is_file():
        raise FileNotFoundError(
            f"{root} is not a run record (no {INTERACTIONS}); give the --out folder of a "
            "`probefield run`"
        )
    seen: list[int] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            data = json.loads(line)
        except json.JSONDecodeError:
            break  # a line torn by a kill ends the record, as the host reads it
        if data.get("index") == index:
            return data
        seen.append(int(data.get("index", 0)))
    span = f"it holds interactions {seen[0]}..{seen[-1]}" if seen else "it holds none yet"
    raise LookupError(f"{path} has no interaction {index}; {span}")


def load_trace(record: str | Path, index: int) -> Trace:
    """The trace of interaction `index` (1-based, as in the record) of run folder `record`.

    Channels come back as float arrays with their units, `meta` as the record wrote it
    (JSON: tuples as lists, non-finite numbers as None), `mode` as the mode's id.
    """
    root = Path(record)
    entry = _entry(root, index)
    trace_file = entry.get("trace_file")
    if not trace_file:
        why = entry.get("reason") or "unknown"
        raise LookupError(
            f"interaction {index} of {root} kept no trace: it failed before its primitive "
            f"returned ({why}); pick an interaction whose line has a trace_file"
        )
    path = root / trace_file
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing; the record names it for interaction {index}")
    reading = entry.get("reading") or {}
    trace = Trace(mode=str(entry.get("mode", "")), meta=dict(reading.get("meta") or {}))
    with np.load(path, allow_pickle=False) as stored:
        for name in stored.files:
            unit = (reading.get(name) or {}).get("unit", "")
            trace.add(name, stored[name], unit)
    return trace
