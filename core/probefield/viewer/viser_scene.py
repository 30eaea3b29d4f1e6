"""The browser side of the viewer: what `viser` is told to draw, and its controls.

Everything arrives here already computed (`MapLayers`, arm poses, `ReadingPlot`s), so a
call is quick and the caller (the live viewer's worker thread, or the replay's slider)
decides when. `sent` counts what was sent under each scene name, which is how a test
checks from the server side that the mesh, the arm and every marker went out.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from probefield.field.geometry import PALETTE, ramp_colours
from probefield.record.reading_plots import ReadingPlot
from probefield.viewer.arm_shapes import ArmShapes
from probefield.viewer.map_layers import MapLayers

log = logging.getLogger(__name__)

INSTALL_HINT = ("the viewer needs the viser package: pip install -e \".[viewer]\" "
                "(or pip install 'probefield[viewer]')")
FAILED_COLOUR = (200, 40, 40)
TARGET_COLOUR = (255, 0, 200)
MARKER_RADIUS_M = 0.008


class ViewerUnavailable(RuntimeError):
    """`--viewer` or `probefield view` without viser installed."""


@dataclass
class Marker:
    """One finished interaction as the viewer shows it."""

    index: int
    point: NDArray[np.float64]
    success: bool
    label: str
    colour: tuple[int, int, int]
    text: str
    plot: ReadingPlot | None = None


def require_viser() -> None:
    """ViewerUnavailable, saying how to install it, when viser is not importable."""
    import importlib.util

    if importlib.util.find_spec("viser") is None:
        raise ViewerUnavailable(INSTALL_HINT)


def marker_colour(entry: Any, head_kind: str, minimum: float = 0.0,
                  maximum: float = 1.0) -> tuple[int, int, int]:
    """A marker's colour by its label: the class colour, or the ramp colour of its value
    (the same colours the mesh uses), red for a failed interaction."""
    if not entry.success or entry.label is None:
        return FAILED_COLOUR
    value = float(entry.label.value)
    if head_kind == "categorical":
        return tuple(int(v) for v in PALETTE[int(value) % len(PALETTE)])
    t = (value - minimum) / max(maximum - minimum, 1e-12)
    return tuple(int(v) for v in ramp_colours(np.array([t]))[0])


def marker_text(entry: Any) -> str:
    """The side panel's text for a selected interaction."""
    lines = [f"**Interaction {entry.index}** ({entry.mode}, {entry.property})"]
    if entry.success and entry.label is not None:
        lines.append(f"label **{entry.label.name}**, confidence {entry.label.confidence:.2f}")
        detail = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                           for k, v in (entry.label.detail or {}).items()
                           if isinstance(v, (int, float, str)))
        if detail:
            lines.append(detail)
    else:
        lines.append(f"failed: {entry.reason} {entry.message or ''}".strip())
    if entry.timings:
        lines.append(", ".join(f"{k[:-2]} {v:.1f} s" for k, v in entry.timings.items()
                               if k.endswith("_s")))
    point = ", ".join(f"{v:.3f}" for v in entry.point)
    lines.append(f"at ({point}) m")
    return "  \n".join(lines)


def _wxyz(rotation: NDArray) -> NDArray:
    import viser.transforms as tf

    return tf.SO3.from_matrix(np.asarray(rotation, float)).wxyz


class ViewerScene:
    """A viser server showing one run: mesh, arm, cameras, target, markers, status."""

    def __init__(self, port: int = 8080, host: str = "127.0.0.1", title: str = "probefield"
                 ) -> None:
        try:
            import viser
        except ImportError:
            raise ViewerUnavailable(INSTALL_HINT) from None
        self.viser = viser
        self.server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
        self.port = self.server.get_port()
        self.sent: Counter[str] = Counter()
        self.layers: MapLayers | None = None
        self.markers: list[Marker] = []
        self.arm = ArmShapes()
        self._arm_frames: list[Any] = []
        gui = self.server.gui
        self.status = gui.add_markdown("**starting**")
        self.colouring = gui.add_dropdown("colour by", ["rgb"], initial_value="rgb")
        self.legend = gui.add_markdown("")
        self.map_note = gui.add_markdown("")
        self.selected = gui.add_markdown("click an interaction's marker to see its reading")
        self._plot_order = self.selected.order + 0.5  # the reading's plot, right below
        self.target_info = gui.add_markdown("")
        self._plot: Any = None
        self.colouring.on_update(lambda _: self._draw_mesh())
        self._add_axes()

    # -- the scene -----------------------------------------------------------------------

    def _add_axes(self) -> None:
        self.server.scene.add_frame("/world", show_axes=True, axes_length=0.1,
                                    axes_radius=0.003)
        self.sent["/world"] += 1

    def look_at(self, centre: NDArray) -> None:
        """Where a newly connected browser looks: at `centre` from in front of the table,
        the robot's base to its left, z up (the scene's own frame)."""
        centre = np.asarray(centre, float)
        camera = self.server.initial_camera
        camera.up = (0.0, 0.0, 1.0)
        camera.look_at = tuple(centre)
        camera.position = tuple(centre + np.array([1.1, -0.8, 0.8]))

    def show_layers(self, layers: MapLayers, note: str = "") -> None:
        """A new surface of the field; the colouring chosen stays chosen where it exists."""
        if self.layers is None and len(layers.vertices):
            self.look_at(layers.vertices.mean(0))
        self.layers = layers
        options = list(layers.colourings)
        current = self.colouring.value if self.colouring.value in options else "rgb"
        self.colouring.options = options
        self.colouring.value = current
        self.map_note.content = note
        self._draw_mesh()

    def _draw_mesh(self) -> None:
        if self.layers is None:
            return
        name = self.colouring.value
        colours = self.layers.colourings[name]
        mesh = trimesh.Trimesh(self.layers.vertices, self.layers.faces, process=False)
        alpha = np.full((len(colours), 1), 255, np.uint8)
        mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.hstack([colours,
                                                                                 alpha]))
        self.server.scene.add_mesh_trimesh("/map", mesh)
        self.sent["/map"] += 1
        legend = self.layers.legends.get(name)
        self.legend.content = f"**{name}**  \n{legend.markdown() if legend else ''}"

    def show_arm(self, q: NDArray) -> None:
        """The arm at joints `q`: capsules added once, their frames moved after that."""
        poses = self.arm.poses(q)
        if not self._arm_frames:
            for k, (shape, pose) in enumerate(zip(self.arm.links, poses, strict=True)):
                frame = self.server.scene.add_frame(f"/arm/{k}", show_axes=False,
                                                    wxyz=_wxyz(pose[:3, :3]),
                                                    position=pose[:3, 3])
                self.server.scene.add_mesh_simple(
                    f"/arm/{k}/capsule", np.asarray(shape.mesh.vertices, np.float32),
                    np.asarray(shape.mesh.faces, np.int32), color=(235, 235, 235),
                    opacity=0.85)
                self._arm_frames.append(frame)
        else:
            for frame, pose in zip(self._arm_frames, poses, strict=True):
                frame.wxyz, frame.position = _wxyz(pose[:3, :3]), pose[:3, 3]
        self.sent["/arm"] += 1

    def show_cameras(self, cameras: Sequence[tuple[NDArray, float, float]]) -> None:
        """Keyframe cameras as frustums: (camera-to-world 4x4, vertical fov rad, aspect)."""
        for k, (pose, fov, aspect) in enumerate(cameras):
            self.server.scene.add_camera_frustum(
                f"/cameras/{k}", fov=fov, aspect=aspect, scale=0.05, color=(60, 60, 200),
                wxyz=_wxyz(np.asarray(pose)[:3, :3]), position=np.asarray(pose)[:3, 3])
            self.sent["/cameras"] += 1

    def show_target(self, point: NDArray, normal: NDArray, approach: NDArray | None,
                    candidates: NDArray | None, rejected: dict[str, int],
                    index: int | None = None) -> None:
        """The chosen target with its normal, the tool's approach, and the kept candidates."""
        point, normal = np.asarray(point, float), np.asarray(normal, float)
        scene = self.server.scene
        scene.add_icosphere("/target/point", radius=0.012, color=TARGET_COLOUR,
                            position=point)
        segments = [[point, point + 0.08 * normal]]
        colours = [[TARGET_COLOUR, TARGET_COLOUR]]
        if approach is not None:
            segments.append([np.asarray(approach, float), point])
            colours.append([(255, 200, 0), (255, 200, 0)])
        scene.add_line_segments("/target/rays", np.asarray(segments, np.float32),
                                np.asarray(colours, np.uint8), thickness=0.004)
        if candidates is not None and len(candidates):
            scene.add_point_cloud("/target/candidates", np.asarray(candidates, np.float32),
                                  (255, 160, 220), point_size=0.006)
        self.sent["/target"] += 1
        refused = "  \n".join(f"{rule}: {count}" for rule, count in rejected.items()
                              if rule not in ("feasible", "tried"))
        kept = rejected.get("feasible")
        which = f" of interaction {index}" if index is not None else ""
        self.target_info.content = (
            f"**target{which}** (magenta; its normal magenta, the tool's approach yellow)"
            + (f"  \n{kept} feasible pixels (pink)" if kept is not None else "")
            + (f"  \npixels refused, per rule:  \n{refused}" if refused else ""))

    def show_markers(self, markers: Sequence[Marker]) -> None:
        """Every finished interaction, coloured by its label; a click shows its reading."""
        for old in self.markers[len(markers):]:
            self.server.scene.remove_by_name(f"/interactions/{old.index}")
        self.markers = list(markers)
        for marker in markers:
            handle = self.server.scene.add_icosphere(
                f"/interactions/{marker.index}", radius=MARKER_RADIUS_M, color=marker.colour,
                position=np.asarray(marker.point, float))
            handle.on_click(lambda _event, m=marker: self.select(m))
            self.sent["/interactions"] += 1

    def select(self, marker: Marker) -> None:
        """Show `marker`'s label, detail and reading in the side panel."""
        self.selected.content = marker.text
        if self._plot is not None:
            self._plot.remove()
            self._plot = None
        if marker.plot is not None:
            from viser import uplot

            plot = marker.plot
            series = [uplot.Series(label=f"{plot.x_name} ({plot.x_unit})")]
            series += [uplot.Series(label=plot.y_name if len(plot.ys) == 1
                                    else f"{plot.y_name} {k + 1}",
                                    stroke=["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                            "#9467bd"][k % 5], width=1.5)
                       for k in range(len(plot.ys))]
            self._plot = self.server.gui.add_uplot(
                data=(plot.x, *plot.ys), series=tuple(series), title=plot.title,
                scales={"x": uplot.Scale(time=False, auto=True)},  # not a calendar
                aspect=1.6, order=self._plot_order)
        self.sent["/selected"] += 1

    def set_status(self, text: str) -> None:
        self.status.content = text

    def on_clients(self) -> int:
        return len(self.server.get_clients())

    def slider(self, label: str, values: Sequence[int], initial: int,
               on_change: Callable[[int], None]) -> Any:
        """A slider over `values` (the replay's interactions)."""
        handle = self.server.gui.add_slider(label, min=min(values), max=max(values), step=1,
                                            initial_value=initial, order=-1)
        handle.on_update(lambda _: on_change(int(handle.value)))
        return handle

    def close(self) -> None:
        self.server.stop()
