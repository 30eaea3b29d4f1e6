"""The run record on disk, written so that a kill at any moment loses at most one interaction.

Every whole-file write goes to a temporary file in the same folder and is renamed over
the target (atomic on POSIX), so `metrics.json`, images and the checkpoint are either the
old or the new version, never half. `interactions.jsonl` is append-only, one line per
finished interaction, flushed and fsynced; a line torn by a kill is dropped (and cut off
the file) when the record is read back for `--resume`. The JSONL is the source of truth:
labels and query history are rebuilt from it, the checkpoint only saves training time.
"""

from __future__ import annotations

import errno
import io
import json
import logging
import os
import shutil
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
#: The field's weights after each interaction (no optimiser state): what `probefield view`
#: replays. About 0.1 MB each at the default preset.
SNAPSHOTS = "snapshots"


#: Free space a record needs before a run starts: the checkpoint (written beside the old
#: one), meshes and images, plus each interaction's strip and trace (about 0.2-0.7 MB at
#: the built-in scenes' resolutions, rounded up). A run that would fill the disk mid-way is
#: refused before the scan instead.
BASE_BYTES = 32 * 2**20
PER_INTERACTION_BYTES = 2**20

#: What a full or read-only disk raises while the record is written.
STORAGE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES,
                            errno.EPERM})


class RecordError(RuntimeError):
    """The output folder cannot be used (not empty, not a record, unreadable, not
    writable, too little free space)."""


def needed_bytes(interactions: int) -> int:
    """Free space a record of `interactions` interactions is asked to have."""
    return BASE_BYTES + PER_INTERACTION_BYTES * max(interactions, 0)


def _existing_parent(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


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


def _remove_made(root: Path, existing: Path) -> None:
    """Remove the empty folders `create` made below `existing`, and a temporary file."""
    for leftover in root.glob(".*.tmp"):
        leftover.unlink(missing_ok=True)
    path = root
    while path != existing and path.is_relative_to(existing):
        try:
            path.rmdir()
        except OSError:
            return
        path = path.parent


class RunRecord:
    """One run's folder: config, interactions, metrics, images, traces, mesh, checkpoint."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def create(cls, root: str | Path, config_yaml: str, interactions: int = 0) -> RunRecord:
        """A new record; refuses a folder that already holds files (use --resume), one it
        cannot write to and a disk without room for `interactions` (`needed_bytes`), so
        the run stops before the scan and leaves nothing behind."""
        record = cls(root)
        if record.root.exists() and not record.root.is_dir():
            raise RecordError(f"output folder {record.root} is a file, not a folder; choose "
                              "another --out")
        if record.root.exists() and any(record.root.iterdir()):
            raise RecordError(f"output folder {record.root} is not empty; choose another --out "
                              "or continue it with --resume")
        record.check_free_space(interactions)
        made = _existing_parent(record.root)
        try:
            record.root.mkdir(parents=True, exist_ok=True)
            atomic_write(record.root / CONFIG, config_yaml.encode())
        except OSError as exc:
            if record.root.exists() and record.root.absolute() != made:
                _remove_made(record.root.absolute(), made)
            raise record.storage_error(exc, "cannot be created") from None
        return record

    def check_free_space(self, interactions: int, new: bool = True) -> None:
        """Refuse a disk without room for the record (`needed_bytes`); `new`: the record
        is not made yet, so another --out is a way out."""
        where = _existing_parent(self.root)
        free = shutil.disk_usage(where).free
        need = needed_bytes(interactions)
        if free < need:
            raise RecordError(
                f"output folder {self.root}: only {free / 2**20:.1f} MiB free on its disk, a "
                f"record of {interactions} interactions needs about {need / 2**20:.0f} MiB; "
                "free some space" + (" or choose another --out" if new else ""))

    def storage_error(self, exc: OSError, doing: str, new: bool = True) -> RecordError:
        """The record's folder could not be written: what happened and what to do (`new`:
        before the record exists, when another --out is a way out)."""
        what = exc.strerror or type(exc).__name__
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            todo = "free some space" + (" or choose another --out" if new else "")
        elif exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
            todo = ("choose a folder you can write to with --out, or fix its permissions"
                    if new else "make it writable again")
        else:
            todo = "check the folder and its disk" + (", or choose another --out" if new
                                                      else "")
        where = f" ({exc.filename})" if exc.filename else ""
        return RecordError(f"output folder {self.root} {doing}: {what}{where}; {todo}")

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
        """One whole line, or (a full disk) none: a part written is cut off again."""
        line = memoryview(entry.to_json_line().encode())
        fd = os.open(self.root / INTERACTIONS, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            size = os.lseek(fd, 0, os.SEEK_END)
            try:
                while line:
                    line = line[os.write(fd, line):]
                os.fsync(fd)
            except OSError:
                os.ftruncate(fd, size)  # needs no space; a torn line would be dropped anyway
                raise
        finally:
            os.close(fd)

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

    def save_snapshot(self, index: int, field_state: dict[str, Any]) -> str:
        """The field's weights after interaction `index` (0: after the scan); its path in
        the record."""
        import torch

        buffer = io.BytesIO()
        torch.save(field_state, buffer)
        relative = f"{SNAPSHOTS}/{index:04d}.pt"
        atomic_write(self.root / relative, buffer.getvalue())
        return relative

    def snapshots(self) -> list[int]:
        """The interaction indices with a saved snapshot, in order (empty for a record
        from before snapshots, or one run with `snapshots: false`)."""
        folder = self.root / SNAPSHOTS
        if not folder.is_dir():
            return []
        return sorted(int(p.stem) for p in folder.glob("*.pt") if p.stem.isdigit())

    def load_snapshot(self, index: int) -> dict[str, Any]:
        import torch

        return torch.load(self.root / SNAPSHOTS / f"{index:04d}.pt", map_location="cpu",
                          weights_only=True)
