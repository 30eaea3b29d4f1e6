"""`probefield run --viewer`: the run as it happens, in the browser.

The loop's hooks only put small things on a bounded queue (a copy of the weights, a
point, a phase name) and return; a worker thread feeds viser, and a process at the lowest
priority meshes the field (`mesher_process.py`). When the queue is full the oldest update
is dropped, and of several maps waiting only the newest is meshed, so a slow or closed
browser, or a machine too busy to mesh, costs the run nothing but stale pictures.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from probefield.experiment.run_config import RunConfig
from probefield.record.reading_plots import reading_plot
from probefield.record.run_observer import RunObserver
from probefield.viewer.mesher_process import MesherProcess, Result
from probefield.viewer.record_field import empty_field, reading_plots
from probefield.viewer.viser_scene import Marker, ViewerScene, marker_colour, marker_text

log = logging.getLogger(__name__)

#: Updates waiting for the worker; beyond this the oldest goes.
QUEUE_SIZE = 32
#: Marching-cubes cells along the workspace's longest side for the live mesh (coarser
#: than the record's 64: it is redone after every interaction).
LIVE_RESOLUTION = 48
#: The worker thread's niceness (it only talks to viser; the meshing is a process).
WORKER_NICE = 10


class LiveViewer(RunObserver):
    """A `RunObserver` that shows the run in a `ViewerScene`."""

    wants_candidates = True

    def __init__(self, config: RunConfig, port: int = 8080, host: str = "127.0.0.1",
                 resolution: int = LIVE_RESOLUTION) -> None:
        self.config = config
        self.scene = ViewerScene(port, host, title=f"probefield run: {config.scene}")
        self.specs = empty_field(config).specs
        self.plots = reading_plots(config)
        self.queue: queue.Queue[tuple[Any, ...]] = queue.Queue(QUEUE_SIZE)
        self.dropped = 0
        self.markers: list[Marker] = []
        self.phase_text, self.index, self.miou = "starting", 0, None
        self._map_lock = threading.Lock()
        self._latest_map: tuple[Any, ...] | None = None
        self._shown_map: tuple[Any, ...] | None = None
        self.maps_shown = 0
        self._worker = threading.Thread(target=self._work, name="probefield-viewer",
                                        daemon=True)
        self._worker.start()
        self.mesher = MesherProcess(config, resolution, self._meshed)
        # a browser that connects later is shown the latest map at once
        self.scene.server.on_client_connect(lambda _client: self._put(("map",)))

    @property
    def active(self) -> bool:  # type: ignore[override]
        """A browser is connected: until one is, nothing is meshed or sent but the
        latest weights are kept (a closed browser costs the run nothing)."""
        return self.scene.on_clients() > 0

    @property
    def port(self) -> int:
        return self.scene.port

    # -- the loop's side: quick, never blocking -------------------------------------------

    def _put(self, item: tuple[Any, ...]) -> None:
        while True:
            try:
                self.queue.put_nowait(item)
                return
            except queue.Full:
                with contextlib.suppress(queue.Empty):  # the worker took one meanwhile
                    self.queue.get_nowait()
                    self.dropped += 1

    def phase(self, name: str, index: int) -> None:
        self._put(("phase", name, index))

    def scanned(self, cameras: Sequence[tuple[np.ndarray, float, float]],
                q: np.ndarray) -> None:
        self._put(("cameras", [(np.array(p), f, a) for p, f, a in cameras]))

    def mapped(self, field_state: dict[str, Any], low: np.ndarray, high: np.ndarray,
               index: int) -> None:
        with self._map_lock:
            self._latest_map = (field_state, np.array(low), np.array(high), index)
        if self.active:
            self._put(("map",))

    def selected(self, point: np.ndarray, normal: np.ndarray, approach: np.ndarray | None,
                 candidates: np.ndarray | None, rejected: dict[str, int], index: int) -> None:
        self._put(("target", point, normal, approach, candidates, rejected, index))

    def interaction(self, entry: Any, maps: Any, head: str, record_root: Any) -> None:
        self._put(("interaction", entry.model_copy(deep=True), Path(record_root)))

    def arm(self, q: np.ndarray) -> None:
        self._put(("arm", np.array(q, float)))

    def _meshed(self, result: Result) -> None:
        """From the mesher's thread: to the worker, which alone talks to viser."""
        self._put(("meshed", *result))

    def close(self) -> None:
        """Let the worker show what is queued (a few seconds at most), then stop serving."""
        self._put(("close",))
        self._worker.join(timeout=30.0)
        self.mesher.close()
        log.info("viewer: %d maps shown", self.maps_shown)
        if self.dropped:
            log.info("viewer: %d updates dropped while the browser or the mesher lagged",
                     self.dropped)
        self.scene.close()

    # -- the worker ------------------------------------------------------------------------

    def _work(self) -> None:
        # below the loop's priority (Linux nices threads one by one; the torch and marching
        # cubes threads this one starts inherit it): the viewer gets what the loop leaves
        with contextlib.suppress(AttributeError, OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), WORKER_NICE)
        while True:
            item = self.queue.get()
            try:
                if item[0] == "close":
                    return
                self._show(item)
            except Exception:  # a viewer bug must not end the run; it is logged once each
                log.exception("viewer: showing %s failed", item[0])

    def _status(self) -> None:
        total = self.config.interactions
        miou = f", mIoU {self.miou:.3f}" if self.miou is not None else ""
        self.scene.set_status(f"**{self.phase_text}**  \ninteraction {self.index} of "
                              f"{total}{miou}")

    def _show(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "phase":
            self.phase_text, self.index = item[1], max(self.index, int(item[2]))
            self._status()
        elif kind == "cameras":
            self.scene.show_cameras(item[1])
        elif kind == "arm":
            self.scene.show_arm(item[1])
        elif kind == "map":
            with self._map_lock:
                latest = self._latest_map
                if latest is None or self._shown_map is latest:
                    return  # nothing yet, or this one is already shown or being meshed
                if not self.mesher.submit(*latest):
                    return  # meshing an older one; its result asks again
                self._shown_map = latest
        elif kind == "meshed":
            outcome, payload, index = item[1:]
            if outcome == "layers":
                after = "the scan" if index == 0 else f"interaction {index}"
                self.scene.show_layers(payload, f"map after {after}")
                self.maps_shown += 1
            else:
                log.info("viewer: no mesh yet (%s)", payload)
            self._show(("map",))  # a newer map that came while this one was meshed
        elif kind == "target":
            point, normal, approach, candidates, rejected, index = item[1:]
            self.scene.show_target(point, normal, approach, candidates, rejected, index)
        elif kind == "interaction":
            entry, root = item[1], item[2]
            self.markers.append(entry_marker(entry, root, self.specs, self.plots))
            self.scene.show_markers(self.markers)
            self.miou = entry.metrics.get("miou", self.miou)
            self._status()


def entry_marker(entry: Any, root: Path, specs: dict[str, Any],
                 plots: dict[str, tuple[str, str] | None]) -> Marker:
    """An interaction as a marker: colour by its label, its text and its reading's plot."""
    spec = specs.get(entry.property)
    kind = spec.kind if spec is not None else "categorical"
    colour = (marker_colour(entry, kind, spec.minimum, spec.maximum)
              if spec is not None and kind == "continuous" else marker_colour(entry, kind))
    label = entry.label.name if entry.success and entry.label else str(entry.reason)
    return Marker(entry.index, np.asarray(entry.point, float), bool(entry.success), label,
                  colour, marker_text(entry), reading_plot(entry, root, plots.get(entry.mode)))
