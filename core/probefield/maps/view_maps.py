"""One view of the field as the loop uses it: surface geometry and per-head maps.

For a categorical head the table prior applies (above the table plane the table class is
ruled out, and pixels the table model recognises are the table); its `score` is the
normalised entropy. For a continuous head `score` is the
ensemble spread divided by the head's range, so both kinds rank on a 0..1 scale.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from probefield.camera.rgbd import back_project
from probefield.camera.scan_view import ScanView
from probefield.field.geometry import surface_maps
from probefield.field.heads import HeadSpec
from probefield.field.network import PropertyField
from probefield.field.views import RenderedView, render_view
from probefield.maps.depth_holes import fill_depth_holes
from probefield.maps.edge_aware_map import diffuse_within, fill_breaks, surface_breaks
from probefield.maps.frame_cache import FrameCache
from probefield.maps.read_regions import unread_surfaces
from probefield.maps.table_model import (
    TABLE_MARGIN_M,
    TableMasks,
    TableModel,
    above_table,
    restrict_table_class,
    table_plane,
)
from probefield.maps.uncertainty import normalised_entropy
from probefield_sdk import SurfaceMaps

#: Distance (m) over which a measurement of a continuous property is trusted to spread.
COVERAGE_M = 0.05


@dataclass
class HeadMaps:
    """Per-pixel prediction of one head in one view (selection resolution)."""

    prediction: NDArray  # class index (-1 invalid) or value (NaN invalid)
    confidence: NDArray  # max class probability; 1 - normalised spread for continuous
    score: NDArray  # what selection ranks: 0..1 uncertainty
    probabilities: NDArray | None = None


@dataclass
class ViewMaps:
    view: ScanView
    rendered: RenderedView
    surface: SurfaceMaps
    rgb: NDArray[np.uint8]
    depth: NDArray
    heads: dict[str, HeadMaps] = field(default_factory=dict)
    #: pixels that are the table top (the table model's verdict, else the rendered plane)
    table: NDArray[np.bool_] | None = None
    #: the field's surface in world coordinates wherever it renders, the capture's depth
    #: holes included (NaN where it does not): what the map covers and is scored on
    field_points: NDArray | None = None
    #: where the field's surface is the table top outside the capture's valid surface (the
    #: edge dropout ringing every object): table the host labels, though `table` cannot say so
    hole_table: NDArray[np.bool_] | None = None

    def strategy_maps(self, head: str) -> dict[str, NDArray]:
        """The maps a selection strategy reads (`entropy`/`uncertainty`, `rgb`, `depth`,
        the surface's world `points`, NaN where the surface is not valid, `table` where
        known: the host labels those pixels itself, so no reading teaches them, the depth
        holes on the table top included, and `field_points`, the field's surface where the
        capture has depth holes too)."""
        maps = self.heads[head]
        key = "entropy" if maps.probabilities is not None else "uncertainty"
        points = np.where(self.surface.valid[..., None], self.surface.points, np.nan)
        out = {key: maps.score, "rgb": self.rgb, "depth": self.depth, "points": points}
        if self.table is not None:
            out["table"] = (self.table if self.hole_table is None
                            else self.table | self.hole_table)
        if self.field_points is not None:
            out["field_points"] = self.field_points
        return out


def render_view_maps(field_net: PropertyField, view: ScanView, width: int, table_height: float,
                     table_classes: dict[str, int],
                     measured: dict[str, NDArray] | None = None,
                     coverage_m: float = COVERAGE_M,
                     categorical_coverage: float = 0.0,
                     table: TableModel | None = None,
                     refine_iterations: int = 0,
                     coverage_surfaces: bool = False,
                     measured_normals: dict[str, NDArray] | None = None,
                     coverage_normal_deg: float | None = None) -> ViewMaps:
    """Render `view` at about `width` px, guided by its measured depth.

    `refine_iterations` > 0 sharpens categorical maps at the breaks the view's capture
    shows (`edge_aware_map`; the count is for a 160 px map, scaled with the square of the
    width so the reach in the scene stays the same).

    `table` tells the table top from the view's measured depth and colour; without it the
    table is whatever is low and faces up in the rendered geometry (`table_plane`), which
    also takes in anything lying flat on the table.

    `measured` holds, per head, the 3D points measured so far (N, 3); see `coverage`,
    which a continuous head's score always includes and a categorical head's with the
    weight `categorical_coverage` (0: off, the paper's pure entropy). With
    `coverage_surfaces` a categorical head's coverage counts only on surfaces (bounded by
    the capture's depth steps) that hold no measurement yet (`read_regions`). With
    `coverage_normal_deg` and `measured_normals` (per head, the surface normal at each
    measured point), a continuous head's measurement covers only surface turned less than
    that angle from its own (`coverage`).
    """
    intr = view.small_intrinsics(width)
    height_px, width_px = view.small_shape(width)
    depth = view.small(view.frame.depth, width)
    rendered = render_view(field_net, view.frame.pose, width_px, height_px, intr,
                           depth=fill_depth_holes(depth))
    # the surface the robot acts on keeps the capture's holes: a label chosen in one could
    # not be placed on its keyframe, and the boundary rule keeps its margin around them
    # (the ideal camera's edge dropout is what keeps pokes off the edges of tops)
    surface = surface_maps(np.where(rendered.valid & (depth > 0), rendered.depth, 0.0),
                           view.frame.pose, intr, table_height)
    heights = np.where(surface.valid, surface.height, np.nan)
    out = ViewMaps(view, rendered, surface, view.small(view.frame.rgb, width), depth)
    verdict = None
    if table is not None:
        verdict = table.frame_masks(view.frame, view.step(width))
        plane, off = verdict.table, verdict.off_table
    else:
        plane, off = table_plane(heights, surface.normals), None
    out.table = np.asarray(plane, dtype=bool) & surface.valid
    out.field_points = np.where(rendered.valid[..., None], back_project(
        np.where(rendered.valid, rendered.depth, 0.0), view.frame.pose, intr), np.nan)
    out.hole_table = hole_table(out.field_points, surface.valid, out.rgb, out.table,
                                table_height, table, verdict)
    breaks, iterations = None, 0
    if refine_iterations > 0 and any(s.kind == "categorical" for s in field_net.specs.values()):
        breaks = view_breaks(view.frame, view.step(width))
        iterations = round(refine_iterations * (width_px / 160) ** 2)
    for name, spec in field_net.specs.items():
        out.heads[name] = head_maps(rendered, spec, heights, table_classes.get(name), plane,
                                    off, breaks, iterations, depth)
        weight = 1.0 if spec.kind == "continuous" else categorical_coverage
        if measured is not None and weight > 0:
            facing = None
            if spec.kind == "continuous" and coverage_normal_deg is not None:
                facing = ((measured_normals or {}).get(name), surface.normals,
                          coverage_normal_deg)
            far = weight * coverage(surface.points, measured.get(name), coverage_m, facing)
            if coverage_surfaces and spec.kind == "categorical":
                # the table model's mask is the capture's; the rendered plane changes per render
                far = far * unread_surfaces(view, width, measured.get(name),
                                            plane if table is not None else None)
            out.heads[name].score = np.where(rendered.valid,
                                             np.maximum(out.heads[name].score, far), 0.0)
    return out


#: Fewest table pixels of a view whose field heights set the reference for its holes.
MIN_REFERENCE_PX = 50


def hole_table(field_points: NDArray, valid: NDArray[np.bool_], rgb: NDArray,
               table_px: NDArray[np.bool_] | None, table_height: float,
               table: TableModel | None, verdict: TableMasks | None = None
               ) -> NDArray[np.bool_]:
    """Where the field's surface (`field_points`, NaN where it renders none) lies outside
    the capture's `valid` surface (its depth holes, and the pixel round each that the
    surface maps drop) and is the table top (`ViewMaps.hole_table`).

    The table model and the surface maps judge measured depth only, so the hole a depth
    camera leaves along every object's edge was no one's table; counted as surface a
    reading settles, that ring held half of `reach`'s uncertain mass on a generated
    material scene and drew readings to the rims. The field's height there is taken from
    the view's own table pixels `table_px` (the field's table may sit a few millimetres off
    the nominal one under a hand-eye error) and judged with the capture's table colour
    (`verdict`'s)."""
    hole = np.isfinite(field_points).all(-1) & ~np.asarray(valid, dtype=bool)
    if not hole.any():
        return hole
    z = field_points[..., 2]
    reference = (float(np.median(z[table_px]))
                 if table_px is not None and table_px.sum() >= MIN_REFERENCE_PX
                 else table_height)
    heights = np.where(hole, z, np.nan) - reference
    if table is None:
        return hole & (np.nan_to_num(heights, nan=np.inf) <= TABLE_MARGIN_M)
    return hole & table.is_table(heights, rgb, None if verdict is None else verdict.tones)


_BREAKS: FrameCache[NDArray[np.bool_]] = FrameCache()


def view_breaks(frame: Any, step: int) -> NDArray[np.bool_]:
    """`surface_breaks` of a capture, computed once per capture and step: a view is
    rendered several times per interaction (selection, scoring, images)."""
    return _BREAKS.get(frame, lambda: surface_breaks(frame, step), key=step)


def scheduled_weight(start: float, end: float | None, done: int, total: int) -> float:
    """A weight falling linearly from `start` (first interaction) to `end` (the last of
    `total`), `done` interactions in; constant `start` when `end` is None."""
    if end is None:
        return start
    return start + (end - start) * min(done / max(total - 1, 1), 1.0)


def coverage(points: NDArray, measured: NDArray | None, scale_m: float,
             facing: tuple[NDArray | None, NDArray, float] | None = None) -> NDArray:
    """1 - exp(-(d / scale)^2), d the distance of each point to the nearest measurement.

    A continuous head's ensemble shares the trunk, so its members agree again a short way
    from any label and its spread says little about where nothing was measured; like a
    Gaussian process's variance, this term grows away from the measurements, so the next
    push goes where the map is interpolating furthest (beyond the paper).

    `facing` = (measured normals (N, 3), the points' normals (H, W, 3), angle in degrees):
    a measurement then covers only points whose surface is turned less than the angle from
    the measured one. A push on a box's end face reads the stiction of a push along the
    box, which says nothing about pushing its long side a few centimetres away round the
    corner; without this, the side near that corner counted as measured and was not pushed.
    """
    if measured is None or len(measured) == 0:
        return np.ones(points.shape[:2])
    flat = points.reshape(-1, 3)
    d2 = ((flat[:, None, :] - np.asarray(measured, float)[None]) ** 2).sum(-1)
    if facing is not None and facing[0] is not None:
        measured_normals, normals, angle_deg = facing
        cosine = normals.reshape(-1, 3) @ np.asarray(measured_normals, float).T
        d2 = np.where(cosine >= np.cos(np.radians(angle_deg)), d2, np.inf)
    d2 = d2.min(1)
    return (1.0 - np.exp(-d2 / scale_m**2)).reshape(points.shape[:2])


def head_maps(rendered: RenderedView, spec: HeadSpec, heights: NDArray,
              table_class: int | None, plane: NDArray[np.bool_] | None = None,
              off_table: NDArray[np.bool_] | None = None,
              breaks: NDArray[np.bool_] | None = None, refine_iterations: int = 0,
              depth: NDArray | None = None) -> HeadMaps:
    """One head's maps; with `breaks` and `refine_iterations`, a categorical head is
    sharpened (`edge_aware_map`), its break pixels filled from `depth` when given."""
    valid = rendered.valid
    if spec.kind == "categorical":
        probs = rendered.probabilities[spec.name]
        if breaks is not None and refine_iterations > 0:
            probs = diffuse_within(probs, breaks, valid, refine_iterations)
            if depth is not None:
                probs = fill_breaks(probs, breaks, valid, depth, above_table(heights, off_table))
        if table_class is not None:
            probs, entropy = restrict_table_class(probs, heights, table_class, plane=plane,
                                                  off_table=off_table)
        else:
            entropy = normalised_entropy(probs)
        prediction = np.where(valid, probs.argmax(-1), -1)
        return HeadMaps(prediction, probs.max(-1), np.where(valid, entropy, 0.0), probs)
    span = spec.maximum - spec.minimum
    spread = np.clip(rendered.uncertainty[spec.name] / span, 0.0, 1.0)
    prediction = np.where(valid, rendered.values[spec.name], np.nan)
    return HeadMaps(prediction, 1.0 - spread, np.where(valid, spread, 0.0))
