"""The run record on disk, written so that a kill at any moment loses at most one interaction.

Every whole-file write goes to a temporary file in the same folder and is renamed over
the target (atomic on POSIX), so `metrics.json`, images and the checkpoint are either the
old or the new version, never half. `interactions.jsonl` is append-only, one line per
finished interaction, flushed and fsynced; a line torn by a kill is dropped (and cut off
the file) when the record is read back for `--resume`. The JSONL is the source of truth:
labels and query history are rebuilt from it, the checkpoint only saves training time.
"""

from __future__ import annotations

import io
import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from probefield.record.interaction import Interaction, to_jsonable

log = logging.getLogger(__name__)

CONFIG = "config.yaml"
INTERACTIONS = "interactions.jsonl"
METRICS = "metrics.json"
CHECKPOINT = "checkpoint.pt"
IMAGES = "images"
TRACES = "traces"


class RecordError(RuntimeError):
    """The output folder cannot be used (not empty, not a record, unreadable)."""


def atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide records from other users
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class RunRecord:
    """One run's folder: config, interactions, metrics, images, traces, mesh, checkpoint."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def create(cls, root: str | Path, config_yaml: str) -> RunRecord:
        """A new record; refuses a folder that already holds files (use --resume)."""
        record = cls(root)
        if record.root.exists() and any(record.root.iterdir()):
            raise RecordError(f"output folder {record.root} is not empty; choose another --out "
                              "or continue it with --resume")
        record.root.mkdir(parents=True, exist_ok=True)
        atomic_write(record.root / CONFIG, config_yaml.encode())
        return record

    @classmethod
    def open(cls, root: str | Path) -> RunRecord:
        record = cls(root)
        if not (record.root / CONFIG).is_file():
            raise RecordError(f"{record.root} is not a run record (no {CONFIG}); give the --out "
                              "folder of an earlier run")
        return record

    @property
    def config_path(self) -> Path:
        return self.root / CONFIG

    # -- interactions ---------------------------------------------------------------------

    def append_interaction(self, entry: Interaction) -> None:
        line = entry.to_json_line()
        with open(self.root / INTERACTIONS, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def interactions(self, repair: bool = False) -> list[Interaction]:
        """Finished interactions in order; a torn last line is dropped (and cut if `repair`)."""
        path = self.root / INTERACTIONS
        if not path.exists():
            return []
        raw = path.read_bytes()
        out: list[Interaction] = []
        good = 0
        for number, line in enumerate(raw.splitlines(keepends=True), start=1):
            if not line.endswith(b"\n"):
                break
            try:
                data = json.loads(line)
            except json.JSONDecodeError:
                break
            try:
                out.append(Interaction.from_json(data))
            except ValidationError as exc:
                raise RecordError(f"{path}:{number}: not an interaction line "
                                  f"({exc.error_count()} problem(s), first: "
                                  f"{exc.errors()[0]['loc']}: {exc.errors()[0]['msg']}); "
                                  "the record was written by another tool or edited") from None
            good += len(line)
        if good < len(raw):
            log.warning("%s: dropped a torn last line (%d bytes)", path, len(raw) - good)
            if repair:
                with open(path, "r+b") as fh:
                    fh.truncate(good)
        return out

    # -- whole files ----------------------------------------------------------------------

    def write_json(self, name: str, data: dict[str, Any]) -> None:
        atomic_write(self.root / name, json.dumps(to_jsonable(data), indent=2).encode())

    def read_json(self, name: str) -> dict[str, Any] | None:
        path = self.root / name
        return json.loads(path.read_text()) if path.exists() else None

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        self.write_json(METRICS, metrics)

    def metrics(self) -> dict[str, Any] | None:
        return self.read_json(METRICS)

    def write_png(self, relative: str, image: np.ndarray) -> Path:
        import cv2

        ok, encoded = cv2.imencode(".png", np.ascontiguousarray(image[..., ::-1]))
        if not ok:
            raise RecordError(f"could not encode {relative}")
        path = self.root / relative
        atomic_write(path, encoded.tobytes())
        return path

    def read_png(self, relative: str) -> np.ndarray | None:
        """An image of the record as RGB; None if it is not there or not readable."""
        import cv2

        image = cv2.imread(str(self.root / relative), cv2.IMREAD_COLOR)
        return None if image is None else np.ascontiguousarray(image[..., ::-1])

    def remove_temporaries(self) -> None:
        """Delete what a kill inside `atomic_write` left (`.NAME.*.tmp`, never renamed
        over its target); for `--resume`, when no other process writes the record."""
        for path in self.root.rglob(".*.tmp"):
            log.info("removing %s, left by a write that was cut off", path)
            path.unlink(missing_ok=True)

    def write_trace(self, index: int, channels: dict[str, np.ndarray]) -> str:
        """The raw trace of interaction `index` as .npz; returns its path in the record."""
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in channels.items()})
        relative = f"{TRACES}/{index:04d}.npz"
        atomic_write(self.root / relative, buffer.getvalue())
        return relative

    def save_checkpoint(self, state: dict[str, Any]) -> None:
        import torch

        buffer = io.BytesIO()
        torch.save(state, buffer)
        atomic_write(self.root / CHECKPOINT, buffer.getvalue())

    def load_checkpoint(self) -> dict[str, Any] | None:
        import torch

        path = self.root / CHECKPOINT
        if not path.exists():
            return None
        return torch.load(path, map_location="cpu", weights_only=False)
