"""The live viewer's meshing, in a process of its own at the lowest CPU priority.

Meshing the field and colouring its vertices is most of what the live viewer costs, and a
thread cannot be kept off the loop's CPU: torch runs it on the process's shared thread
pool, whatever the calling thread's niceness. A process at nice 19 with one torch thread
gets only the CPU the loop leaves idle (the arm moving, the renders, the record), so with
a browser connected the run takes as long as without one; the maps arrive later instead.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

#: The mesher process's niceness: the lowest priority, so the loop never waits for it.
MESHER_NICE = 19

#: What a finished job hands back: ("layers", MapLayers, index) or ("empty", why, index).
Result = tuple[str, Any, int]


def _serve(connection: Connection, config: dict[str, Any], resolution: int) -> None:
    """The process: load each job's weights into a CPU field and mesh it, until None."""
    with contextlib.suppress(OSError):
        os.nice(MESHER_NICE)
    import torch

    from probefield.experiment.run_config import RunConfig
    from probefield.viewer.map_layers import map_layers
    from probefield.viewer.record_field import empty_field

    torch.set_num_threads(1)
    field_net = empty_field(RunConfig.model_validate(config))
    while True:
        try:
            job = connection.recv()
        except EOFError:  # the run's process went away
            return
        if job is None:
            return
        weights, low, high, index = job
        field_net.load_state_dict(weights)
        try:
            connection.send(("layers", map_layers(field_net, low, high, resolution), index))
        except ValueError as exc:  # a young field with no surface yet
            connection.send(("empty", str(exc), index))


class MesherProcess:
    """Meshes one map at a time in the background process; `on_result` gets each result
    on a thread of this process. `submit` refuses (False) while a job is running, so the
    caller keeps only the newest map waiting."""

    def __init__(self, config: Any, resolution: int, on_result: Callable[[Result], None]
                 ) -> None:
        context = multiprocessing.get_context("spawn")  # fork would copy torch's threads
        self._connection, child = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(child, config.model_dump(mode="json"), resolution),
            name="probefield-viewer-mesher", daemon=True)
        self._process.start()
        child.close()
        self._on_result = on_result
        self._busy = threading.Event()
        self._receiver = threading.Thread(target=self._receive, daemon=True,
                                          name="probefield-viewer-meshes")
        self._receiver.start()

    @property
    def busy(self) -> bool:
        return self._busy.is_set()

    def submit(self, weights: dict[str, Any], low: np.ndarray, high: np.ndarray,
               index: int) -> bool:
        if self._busy.is_set() or not self._process.is_alive():
            return False
        self._busy.set()
        try:
            self._connection.send((weights, np.asarray(low), np.asarray(high), index))
        except (OSError, ValueError):
            self._busy.clear()
            return False
        return True

    def _receive(self) -> None:
        while True:
            try:
                result = self._connection.recv()
            except (EOFError, OSError):
                if self._process.exitcode not in (None, 0):
                    log.warning("viewer: the mesher process ended (exit %s); the map is no "
                                "longer updated", self._process.exitcode)
                return
            self._busy.clear()
            try:
                self._on_result(result)
            except Exception:  # a viewer bug must not end the run
                log.exception("viewer: showing a mesh failed")

    def close(self, timeout: float = 10.0) -> None:
        with contextlib.suppress(OSError, ValueError):
            self._connection.send(None)
        self._process.join(timeout)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(5.0)
        self._connection.close()
        self._receiver.join(5.0)
