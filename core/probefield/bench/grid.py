"""The scenes x strategies x seeds grid of `probefield bench`, run as separate processes.

Each cell is an ordinary `probefield run --quiet` into its own record folder, so a bench is
as resumable and inspectable as any run, and `--workers` processes share the CPU cores
between them. A cell whose record already finished is read, not rerun, and one killed
earlier is continued, but only when the record was made by the same config, scene and
code (`cell_key`); any other record is moved aside to `OUT/stale/` and the cell runs
afresh.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from probefield.bench.cell_key import (
    cell_inputs,
    code_identity,
    key_of,
    recorded_key,
    write_key,
)
from probefield.bench.executors import RECORD, LocalExecutor

log = logging.getLogger(__name__)

#: Which built-in mode measures a scene's property, when the scene does not say.
MODE_FOR_PROPERTY = {"rigidity": "poke", "material": "spectro", "stiction": "push",
                     "temperature_c": "temperature"}


class BenchError(RuntimeError):
    """A bench cannot run: no mode for a scene, or a cell left no record."""


@dataclass(frozen=True)
class Cell:
    scene: str
    strategy: str
    seed: int
    mode: str
    #: The swept run-config fields of this cell (`--set KEY=V1,V2`), as (key, value text).
    settings: tuple[tuple[str, str], ...] = ()

    @property
    def name(self) -> str:
        swept = "".join(f"-{key}={value}" for key, value in self.settings)
        scene = self.scene.replace(":", "-")  # gen:material:3 -> gen-material-3
        return f"{scene}-{self.strategy}-s{self.seed}{swept}"


def sweep_values(text: str) -> tuple[str, list[str]]:
    """`KEY=V1,V2,...` of `bench --set` as (key, value texts); commas inside brackets
    belong to a value (`--set scan.views=[4],[8]` is not a list sweep: it sweeps two
    lists)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or not raw.strip():
        raise BenchError(f"--set {text!r}: give KEY=V1,V2,... (a dotted run-config field and "
                         "the values to sweep), e.g. --set preset=default,paper")
    values, depth, current = [], 0, ""
    for char in raw:
        depth += char in "[{"
        depth -= char in "]}"
        if char == "," and depth == 0:
            values.append(current.strip())
            current = ""
        else:
            current += char
    values.append(current.strip())
    if any(not v for v in values):
        raise BenchError(f"--set {text!r}: an empty value")
    return key.strip(), values


def sweep(settings: list[str]) -> list[tuple[tuple[str, str], ...]]:
    """Every combination of the `--set` sweeps (one empty combination without any)."""
    import itertools

    axes = [sweep_values(text) for text in settings]
    keys = [key for key, _ in axes]
    if len(set(keys)) != len(keys):
        raise BenchError(f"--set: a field is swept twice ({', '.join(keys)})")
    return [tuple(zip(keys, combo, strict=True))
            for combo in itertools.product(*(values for _, values in axes))]


def mode_for(scene: str, registry: Any) -> str:
    """The mode that maps the scene's first property a usable mode measures."""
    from probefield.scenes.loading import load_scene

    properties = list(load_scene(scene).scene.properties)
    usable = registry.modes()
    for prop in properties:
        preferred = MODE_FOR_PROPERTY.get(prop)
        if preferred in usable:
            return preferred
        for mode_id, entry in sorted(usable.items()):
            if entry.manifest.property == prop:
                return mode_id
    raise BenchError(f"scene {scene!r}: no installed mode measures any of its properties "
                     f"{properties}")


#: The status of a cell that left no metrics (its run could not start or died at once).
FAILED = "failed"

#: Statuses of runs that stopped by themselves before their interaction count (a confident
#: map, nothing left to try: every segment of the baseline read); read back, not resumed.
ENDED_EARLY = ("confident", "no_target")


def cells(scenes: list[str], strategies: list[str], seeds: list[int], registry: Any,
          settings: list[tuple[tuple[str, str], ...]] | None = None) -> list[Cell]:
    modes = {scene: mode_for(scene, registry) for scene in scenes}
    return [Cell(scene, strategy, seed, modes[scene], swept)
            for scene in scenes for strategy in strategies for swept in (settings or [()])
            for seed in seeds]


def cell_threads(workers: int) -> int:
    """Torch threads of each cell: this machine's cores shared by `workers` cells (on Ray
    too, so a cell is the same run, and has the same key, whichever executor runs it)."""
    return max(1, (os.cpu_count() or 2) // max(workers, 1))


def keyed(cell: Cell, interactions: int, workers: int, extra: list[str]
          ) -> tuple[list[str], str, dict[str, Any]]:
    """(the cell's `probefield run` arguments, its key, what the key hashes)."""
    threads = cell_threads(workers)
    arguments = ["--scene", cell.scene, "--mode", cell.mode, "--strategy", cell.strategy,
                 "--seed", str(cell.seed), "--interactions", str(interactions),
                 "--threads", str(threads), *extra]
    for key, value in cell.settings:
        arguments += ["--set", f"{key}={value}"]
    inputs = cell_inputs(arguments, code_identity())
    return arguments, key_of(inputs), inputs


@dataclass
class Reuse:
    """How the bench treated the records it found: read back, continued, set aside."""

    reused: list[str] = field(default_factory=list)
    continued: list[str] = field(default_factory=list)
    stale: list[str] = field(default_factory=list)  # moved to OUT/stale/, run afresh

    def summary(self, total: int) -> str:
        fresh = total - len(self.reused) - len(self.continued)
        text = (f"{len(self.reused)} of {total} cells reused (same config, scene and code), "
                f"{len(self.continued)} continued, {fresh} run")
        if self.stale:
            text += (f"; {len(self.stale)} earlier record(s) made by another config, scene "
                     f"or code moved to stale/ and rerun: {', '.join(self.stale)}")
        return text


def run_cells(grid: list[Cell], out: Path, *, interactions: int, workers: int,
              extra: list[str], on_done: Callable[[Cell, dict], None] | None = None,
              reuse: Reuse | None = None,
              on_start: Callable[[Cell], None] | None = None,
              executor: Any = None) -> dict[Cell, dict[str, Any]]:
    """Run every cell (up to `workers` at once here; on Ray as many as its CPUs take);
    returns each cell's metrics.json, or for a cell that left none
    `{"status": "failed", "error": ...}` (the others go on). What happened to records
    already there is added to `reuse`. `executor`: where the runs run (`executors`;
    default this machine)."""
    reuse = reuse if reuse is not None else Reuse()
    executor = executor if executor is not None else LocalExecutor()
    in_flight = max(workers, 1) if executor.name == "local" else max(1, min(len(grid), 256))

    def guarded(cell: Cell) -> tuple[Cell, dict[str, Any]]:
        try:
            return one(cell)
        except (BenchError, OSError, ValueError) as exc:
            log.error("bench cell %s failed: %s", cell.name, exc)
            return cell, {"status": FAILED, "error": str(exc)}

    def one(cell: Cell) -> tuple[Cell, dict[str, Any]]:
        record = out / "runs" / cell.name
        metrics_path = record / "metrics.json"
        arguments, key, inputs = keyed(cell, interactions, workers, extra)
        if record.exists() and recorded_key(out, cell.name) != key:
            reuse.stale.append(_set_aside(out, cell.name))
        if metrics_path.exists():
            done = json.loads(metrics_path.read_text())
            status = done.get("status")
            if status in ENDED_EARLY or (status != "running"
                                         and done.get("interactions", 0) >= interactions):
                reuse.reused.append(cell.name)
                return cell, done
        if (record / "config.yaml").exists():  # a cell killed earlier: continue it
            reuse.continued.append(cell.name)
            command = _resume_command(interactions)
        else:
            write_key(out, cell.name, key, inputs)
            command = [sys.executable, "-m", "probefield", "run", "--quiet", *arguments,
                       "--out", RECORD]
        if on_start is not None:
            on_start(cell)
        started = time.perf_counter()
        code, stderr = executor.run(command, record)
        if record.exists():
            (record / "stderr.log").write_text(stderr)
        if not metrics_path.exists():
            raise BenchError(f"bench cell {cell.name} failed (exit {code}): "
                             f"{stderr.strip()[-2000:]}")
        metrics = json.loads(metrics_path.read_text())
        if code not in (0, 1) or metrics.get("status") == "running":
            # the run died without closing its record: keep what it measured, say so
            log.error("bench cell %s crashed (exit %d); see %s", cell.name, code,
                      record / "stderr.log")
            metrics["status"] = "crashed"
        log.info("%s: %s in %.0f s", cell.name, metrics.get("miou", metrics.get("l1")),
                 time.perf_counter() - started)
        return cell, metrics

    finished: dict[Cell, dict[str, Any]] = {}
    with ThreadPoolExecutor(max_workers=in_flight) as pool:
        # reported as each finishes, not in grid order: on Ray every cell is in flight at
        # once, and one slow first cell would otherwise hold back every line after it
        for future in as_completed([pool.submit(guarded, cell) for cell in grid]):
            cell, metrics = future.result()
            finished[cell] = metrics
            if on_done is not None:
                on_done(cell, metrics)
    return {cell: finished[cell] for cell in grid}


def _set_aside(out: Path, name: str) -> str:
    """Move a cell's record (and its key) to OUT/stale/, under a name not yet taken."""
    stale = out / "stale"
    stale.mkdir(parents=True, exist_ok=True)
    target = stale / name
    n = 1
    while target.exists():
        n += 1
        target = stale / f"{name}.{n}"
    (out / "runs" / name).rename(target)
    key = out / "keys" / f"{name}.json"
    if key.exists():
        key.rename(target.with_name(target.name + ".key.json"))
    log.warning("bench cell %s: its record was made by another config, scene or code; "
                "moved to %s, running it afresh", name, target)
    return name


def _resume_command(interactions: int) -> list[str]:
    return [sys.executable, "-m", "probefield", "run", "--quiet", "--resume", RECORD,
            "--interactions", str(interactions)]
