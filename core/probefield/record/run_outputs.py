"""What a run leaves in its record besides the interactions: the metrics summary, an image
strip per interaction with the final montage, and the meshes coloured by each property.

Kept apart from the loop so that what a record holds can be read in one place; the
loop calls these with its state and never reads back what they wrote.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from probefield.evaluation.first_label import summary as first_label_summary
from probefield.evaluation.metrics import interactions_to, robot_time_to
from probefield.evaluation.scoring import truth_for_head
from probefield.field.geometry import colour_mesh
from probefield.field.heads import HeadSpec
from probefield.maps.view_maps import ViewMaps
from probefield.record import images
from probefield.record.run_record import RunRecord, atomic_write
from probefield.scenes.schema import Scene

#: The plain (unprefixed) metrics of `metrics.json`: the first head's.
SUMMARY_KEYS = ("miou", "false_confidence", "l1", "relative_error", "propagated_miou")


def alias(point: dict[str, Any], scores: Mapping[str, Mapping[str, float]]) -> None:
    """Per-head metrics into `point` as 'head.metric', the first head's also plain."""
    for head, values in scores.items():
        for key, value in values.items():
            point[f"{head}.{key}"] = value
            point.setdefault(key, value)


def run_metrics(run: Mapping[str, Any], curve: Sequence[Mapping[str, Any]],
                heads: Mapping[str, HeadSpec],
                heldout: Mapping[str, Any] | None) -> dict[str, Any]:
    """`metrics.json`: `run` (status, counts, timings), the last curve point's metrics,
    per head and for the first head plainly, NoI@0.9 per categorical head, the held-out
    scores and the whole curve."""
    last = curve[-1] if curve else {}
    out: dict[str, Any] = dict(run)
    for key in SUMMARY_KEYS:
        if key in last:
            out[key] = last[key]
    out["heads"] = {h: {k.split(".", 1)[1]: v for k, v in last.items()
                        if k.startswith(f"{h}.")} for h in heads}
    out["noi_0.9"] = {h: interactions_to(curve, f"{h}.miou", 0.9)
                      for h, spec in heads.items() if spec.kind == "categorical"}
    out["robot_s_0.9"] = {h: robot_time_to(curve, f"{h}.miou", 0.9)
                          for h, spec in heads.items() if spec.kind == "categorical"}
    out["first_label"] = {h: first_label_summary(p[f"{h}.first_label_iou"] for p in curve
                                                 if f"{h}.first_label_iou" in p)
                          for h, spec in heads.items() if spec.kind == "categorical"}
    if heldout:
        out["heldout"] = dict(heldout)
    out["curve"] = list(curve)
    return out


class ImageStrips:
    """Writes `images/NAME.png` per interaction and keeps each prediction panel for the
    final montage."""

    def __init__(self, record: RunRecord, scene: Scene, width: int) -> None:
        self.record, self.scene, self.width = record, scene, width
        self.thumbnails: list[np.ndarray] = []

    def write(self, name: str, caption: str, head: HeadSpec, chosen: ViewMaps,
              after: ViewMaps, pixel: tuple[int, int] | None) -> np.ndarray:
        """The strip of the maps chosen on (`chosen`) with the prediction of `after`; the
        strip, as written."""
        truth = None
        if chosen.view.truth is not None:
            truth = truth_for_head(self.scene, head, chosen.view.truth,
                                   chosen.view.step(self.width))
        strip = images.interaction_strip(
            chosen.rgb, pixel, chosen.heads[head.name].score,
            after.heads[head.name].prediction, truth, categorical=head.kind == "categorical",
            low=head.minimum, high=head.maximum, caption=caption, classes=head.classes,
            unit=head.unit)
        self.record.write_png(f"images/{name}.png", strip)
        self.thumbnails.append(_prediction_panel(strip))
        return strip

    def reload(self, count: int) -> None:
        """The prediction panels of interactions 1..`count` from their images, for a resumed
        run (an interaction recorded without its image, by an older version, is left out)."""
        for index in range(1, count + 1):
            strip = self.record.read_png(f"images/{index:04d}.png")
            if strip is not None:
                self.thumbnails.append(_prediction_panel(strip))

    def write_montage(self, final_strip: np.ndarray) -> None:
        """`montage.png`: the final strip over every earlier interaction's prediction."""
        self.record.write_png("montage.png", images.montage(final_strip, self.thumbnails[:-1]))


def _prediction_panel(strip: np.ndarray) -> np.ndarray:
    """The middle of a strip's five panels: the prediction after the interaction."""
    panel_w = strip.shape[1] // 5
    return strip[:, 2 * panel_w : 3 * panel_w]


def write_meshes(record: RunRecord, mesh: Any, field_net: Any, heads: Iterable[str]) -> None:
    """`mesh.ply` in the field's colours and `mesh_HEAD.ply` per property."""
    # whole or not at all, as every file of the record (a full disk, a kill)
    atomic_write(record.root / "mesh.ply", colour_mesh(mesh, field_net).export(file_type="ply"))
    for head in heads:
        atomic_write(record.root / f"mesh_{head}.ply",
                     colour_mesh(mesh, field_net, head).export(file_type="ply"))
