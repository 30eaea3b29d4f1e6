"""`probefield view RUN_DIR`: a record in the browser, with a slider over its interactions.

The map at each slider position is meshed from that interaction's snapshot when asked
for, once (about half a second at the default preset), and kept; a record from before
snapshots shows its final map only, and says so. A record still being written can be
opened: what was recorded when it was opened is shown (open it again for more).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from probefield.experiment.run_watch import VIEWS
from probefield.viewer.live_viewer import entry_marker
from probefield.viewer.map_layers import MapLayers, map_layers
from probefield.viewer.record_field import ReplayError, open_record_field, reading_plots
from probefield.viewer.viser_scene import ViewerScene

log = logging.getLogger(__name__)

#: Marching-cubes cells along the longest side of the replayed surface: the record's own.
REPLAY_RESOLUTION = 64


class Replay:
    """A record served to the browser."""

    def __init__(self, root: str | Path, port: int = 8080, host: str = "127.0.0.1",
                 resolution: int = REPLAY_RESOLUTION) -> None:
        self.source = open_record_field(root)
        self.root = Path(root)
        self.resolution = resolution
        record, config = self.source.record, self.source.config
        self.entries = record.interactions()
        self.markers = [entry_marker(e, self.root, self.source.field.specs,
                                     reading_plots(config)) for e in self.entries]
        self.cache: dict[int | None, tuple[MapLayers, str]] = {}
        self.scene = ViewerScene(port, host, title=f"probefield view: {self.root.name}")
        self.port = self.scene.port
        views = record.read_json(VIEWS)
        if views:
            self.scene.show_cameras([(np.asarray(c["pose"]), c["fov_rad"], c["aspect"])
                                     for c in views["cameras"]])
        self.snapshots = [i for i in record.snapshots() if i <= len(self.entries)]
        metrics = record.metrics() or {}
        self.status = metrics.get("status", "running")
        if self.snapshots:
            self.slider = self.scene.slider("interaction", self.snapshots, self.snapshots[-1],
                                            self.show)
            self.show(self.snapshots[-1])
        else:
            self.slider = None
            self.show(None)

    def layers(self, index: int | None) -> tuple[MapLayers, str]:
        """The surface after interaction `index` (None: the final checkpoint), meshed once."""
        if index not in self.cache:
            what = self.source.load(index)
            if index is None:
                what += ("; this record has no snapshots (recorded before they existed, or "
                         "with snapshots: false), so only the final map can be shown")
            try:
                layers = map_layers(self.source.field, self.source.low, self.source.high,
                                    self.resolution)
            except ValueError as exc:
                raise ReplayError(f"{self.root}: the map has no surface to show ({exc})"
                                  ) from None
            self.cache[index] = (layers, what)
        return self.cache[index]

    def show(self, index: int | None) -> None:
        """Everything as it stood after interaction `index` (None: the end)."""
        layers, what = self.layers(index)
        self.scene.show_layers(layers, what)
        done = len(self.entries) if index is None else index
        shown = self.markers[:done]
        self.scene.show_markers(shown)
        if done:
            entry = self.entries[done - 1]
            self.scene.show_target(np.asarray(entry.point), np.asarray(entry.normal), None,
                                   None, dict(entry.rejected), entry.index)
            if entry.joints is not None:
                self.scene.show_arm(np.asarray(entry.joints))
        curve = {e.index: e.metrics.get("miou") for e in self.entries}
        miou = curve.get(done)
        score = f", mIoU {miou:.3f}" if isinstance(miou, float) else ""
        self.scene.set_status(f"**replay** ({self.status})  \nafter interaction {done} of "
                              f"{len(self.entries)}{score}")

    def sent_summary(self) -> dict[str, Any]:
        return dict(self.scene.sent)

    def close(self) -> None:
        self.scene.close()
