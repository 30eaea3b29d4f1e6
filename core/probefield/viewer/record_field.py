"""A record's field back in memory: the run's heads and preset, a snapshot's weights.

The viewer replays a record without the robot, the scene's simulator or the plugins'
parts: the heads come from the modes' manifests, the weights from `snapshots/` (one per
interaction) or, for a record from before snapshots, from its final checkpoint.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from probefield.experiment.active_mode import manifest_head
from probefield.experiment.run_config import RunConfig, load_run_config
from probefield.field.config import preset
from probefield.field.network import PropertyField
from probefield.plugin_host import shared_registry
from probefield.record.reading_plots import declared_plot
from probefield.record.run_record import RecordError, RunRecord
from probefield_sdk.registry import UnknownMode

#: Margin (m) around the record's mesh when its box bounds the replayed surfaces.
MARGIN_M = 0.03


class ReplayError(RuntimeError):
    """The record cannot be replayed (not a record, no weights, a mode not installed)."""


@dataclass
class RecordField:
    """The run's config, an empty field of its heads and the box its surface lies in."""

    record: RunRecord
    config: RunConfig
    field: PropertyField
    low: np.ndarray
    high: np.ndarray

    @property
    def snapshots(self) -> list[int]:
        return self.record.snapshots()

    def load(self, index: int | None) -> str:
        """The weights after interaction `index` (None: the final checkpoint) into `field`;
        what was loaded, in words."""
        if index is not None and index in self.snapshots:
            self.field.load_state_dict(self.record.load_snapshot(index))
            return f"map after interaction {index}" if index else "map after the scan"
        checkpoint = self.record.load_checkpoint()
        if checkpoint is None:
            raise ReplayError(f"{self.record.root}: no checkpoint.pt and no snapshot "
                              f"{index}; the run ended before its first interaction "
                              f"was recorded")
        self.field.load_state_dict(checkpoint["field"])
        done = checkpoint.get("interactions", "?")
        return f"final map (after {done} interactions)"


def open_record_field(root: str | Path) -> RecordField:
    """The record at `root` ready to replay; ReplayError names what is missing."""
    try:
        record = RunRecord.open(root)
    except RecordError as exc:  # says which folder and what to give instead
        raise ReplayError(str(exc)) from None
    if not record.config_path.exists():
        raise ReplayError(f"{root}: no config.yaml; point probefield view at a run's "
                          f"output folder")
    config = load_run_config(record.config_path)
    try:
        field_net = empty_field(config)
    except KeyError as exc:
        raise ReplayError(f"{root}: the run used mode {exc.args[0]!r}, which is not "
                          f"installed here; install its plugin (probefield plugins) to "
                          f"replay it") from None
    low, high = _surface_box(record, config)
    return RecordField(record, config, field_net, low, high)


def empty_field(config: RunConfig) -> PropertyField:
    """A CPU field of the run's preset and heads (from the modes' manifests), to load
    weights into; KeyError names a mode that is not installed."""
    registry = shared_registry()
    heads = []
    for mode in config.modes:
        try:
            heads.append(manifest_head(registry.get(mode).manifest))
        except UnknownMode:
            raise KeyError(mode) from None
    field_net = PropertyField(preset(config.preset, device="cpu"), heads)
    field_net.eval()
    return field_net


def reading_plots(config: RunConfig) -> dict[str, tuple[str, str] | None]:
    """Each mode's `reading_plot`, by mode id (None where not declared or not installed)."""
    return {mode: declared_plot(mode) for mode in config.modes}


def _surface_box(record: RunRecord, config: RunConfig) -> tuple[np.ndarray, np.ndarray]:
    """The box the run's final mesh fills (plus a margin), else the scene's workspace."""
    mesh_path = record.root / "mesh.ply"
    if mesh_path.exists():
        mesh = trimesh.load(mesh_path, process=False)
        low, high = np.asarray(mesh.bounds, float)
        return low - MARGIN_M, high + MARGIN_M
    from probefield.scenes.loading import load_scene

    scene = load_scene(config.scene).scene
    r, table = scene.robot, scene.table
    return (np.array([r.workspace_low[0], r.workspace_low[1], table.height - 0.02]),
            np.array([r.workspace_high[0], r.workspace_high[1], table.height + 0.35]))

