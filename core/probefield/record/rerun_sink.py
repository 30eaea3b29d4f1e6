"""Optional live view of a run in rerun (`pip install 'probefield[rerun]'`).

Logged per interaction: the interaction view's camera image, the uncertainty map, the
prediction and the chosen 3D point with its label, so a person can scrub through the run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from probefield.record import images
from probefield.record.interaction import Interaction
from probefield.record.run_observer import RunObserver


class RerunUnavailable(RuntimeError):
    """`--rerun` was asked for without the rerun-sdk package."""


class RerunSink(RunObserver):
    def __init__(self, path: Path, name: str) -> None:
        try:
            import rerun as rr
        except ImportError:
            raise RerunUnavailable("--rerun needs the rerun-sdk package: "
                                   "pip install 'probefield[rerun]'") from None
        self.rr = rr
        self.stream = rr.RecordingStream(f"probefield/{name}")
        self.stream.save(str(path))
        self.points: list[list[float]] = []

    def interaction(self, entry: Interaction, maps: Any, head: str,
                    record_root: Any = None) -> None:
        rr, s = self.rr, self.stream
        s.set_time("interaction", sequence=entry.index)
        s.log("view/rgb", rr.Image(np.ascontiguousarray(maps.rgb)))
        s.log("view/uncertainty", rr.Image(images._viridis(maps.heads[head].score)))
        prediction = maps.heads[head].prediction
        if maps.heads[head].probabilities is not None:
            s.log("view/prediction", rr.Image(images.classes_image(prediction)))
        self.points.append(list(entry.point))
        colour = [40, 170, 60] if entry.success else [210, 40, 40]
        s.log("scene/interactions", rr.Points3D(self.points, radii=0.005))
        s.log("scene/last", rr.Points3D([list(entry.point)], colors=[colour], radii=0.01,
                                        labels=[entry.label.name if entry.label
                                                else str(entry.reason)]))
