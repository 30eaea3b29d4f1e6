"""Where a bench cell's `probefield run` process runs: here, or as a task on a Ray cluster.

The bench driver decides everything about a cell (its key, whether its record is reused,
continued or run afresh) and reads its metrics back; an executor only runs the command and
makes sure the record ends up in the driver's `OUT/runs/<cell>`. The command names its
record folder as `RECORD`, replaced where it runs.

On Ray each cell is one task declaring the CPUs its run uses (its torch threads) and the
memory it needs. When the driver's `--out` is on storage every node sees (a shared
filesystem, or a laptop's single node), the task writes the record there directly. When it
is not, the task runs into a folder of its own node and returns the record as a tar
archive, which the driver unpacks into `--out`; a cell being continued is shipped to the
task the same way. A task finds out which case it is in by looking for a marker file the
driver wrote into `--out`.
"""

from __future__ import annotations

import io
import logging
import os
import shutil
import subprocess
import tarfile
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from probefield.bench.cell_lifetime import cell_environment

log = logging.getLogger(__name__)

#: Stands for the record folder in a cell's command.
RECORD = "{record}"
#: What one cell's run declares to Ray besides its CPUs.
CELL_MEMORY_BYTES = 3 * 2**30
#: Environment a cell's run needs wherever it runs (the driver's own values travel).
CELL_ENVIRONMENT = ("PYTHONPATH", "MUJOCO_GL", "PROBEFIELD_CONFIG_DIR", "PROBEFIELD_PLUGINS",
                    "PROBEFIELD_STRICT_PLUGINS")


class ExecutorError(RuntimeError):
    """The executor cannot start (Ray missing, no cluster at the address)."""


class Executor(Protocol):
    name: str

    def run(self, command: list[str], record: Path) -> tuple[int, str]:
        """Run `command` (`RECORD` standing for `record`) to its end: (exit code, stderr).
        Afterwards whatever record it made is at `record`."""

    def close(self) -> None: ...


def _environment() -> dict[str, str]:
    return {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
            **cell_environment()}


def _run_here(command: list[str], record: Path) -> tuple[int, str]:
    done = subprocess.run([part.replace(RECORD, str(record)) for part in command],
                          capture_output=True, text=True, env=_environment())
    return done.returncode, done.stderr


class LocalExecutor:
    """Each cell a subprocess of this machine (the driver's threads run them side by side)."""

    name = "local"

    def run(self, command: list[str], record: Path) -> tuple[int, str]:
        return _run_here(command, record)

    def close(self) -> None:
        """Nothing to release: each cell's process has ended with its run."""


def _archive(folder: Path) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        tar.add(folder, arcname=".")
    return buffer.getvalue()


def _unpack(data: bytes, folder: Path) -> None:
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")


def cell_task(command: list[str], record: str, marker: str, shipped: bytes | None
              ) -> tuple[int, str, bytes | None, str]:
    """The Ray task of one cell: (exit code, stderr, the record as an archive when the
    driver's folder is not visible here, the node's id)."""
    node = _node_id()
    if Path(marker).exists():  # the driver's --out is visible from this node
        code, stderr = _run_here(command, Path(record))
        return code, stderr, None, node
    with tempfile.TemporaryDirectory(prefix="probefield-cell-") as tmp:
        local = Path(tmp) / Path(record).name
        if shipped is not None:
            _unpack(shipped, local)
        code, stderr = _run_here(command, local)
        return code, stderr, _archive(local) if local.exists() else None, node


def _node_id() -> str:
    """The Ray node running this task; "local" outside a Ray worker (a test calling the
    task directly). Asking Ray's runtime context outside one would start a Ray here."""
    try:
        import ray
    except ImportError:
        return "local"
    if not ray.is_initialized():
        return "local"
    return str(ray.get_runtime_context().get_node_id())


@dataclass
class RayExecutor:
    """Each cell a Ray task with `cpus` CPUs; `address`: None starts a local Ray here,
    'auto' joins the cluster this machine is part of, 'ray://HOST:PORT' a remote one."""

    out: Path
    cpus: int
    address: str | None = None
    name: str = "ray"
    #: Which node ran each cell (by record folder name), for the bench's report.
    placement: dict[str, str] = field(default_factory=dict)
    #: The cluster's nodes when the bench began: id -> its role ('head' or 'worker') and CPUs.
    nodes: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            import ray
        except ImportError:
            raise ExecutorError("--executor ray needs Ray, an optional extra: "
                                "pip install -e \".[ray]\" (or pip install 'ray>=2.9')"
                                ) from None
        self._ray = ray
        env = {k: os.environ[k] for k in CELL_ENVIRONMENT if k in os.environ}
        env.setdefault("MUJOCO_GL", "egl")
        # Ray runs its workers at nice 15, and a cell's run inherits it: on a machine with
        # anything else busy the cells then crawl (a bench under a loaded test suite
        # looked hung). A local Ray started here runs them at the driver's priority, as
        # the local executor does; a cluster's own setting stands (`ray start
        # --system-config='{"worker_niceness": 0}'`).
        local = {"_system_config": {"worker_niceness": 0}} if self.address is None else {}
        try:
            ray.init(address=self.address, runtime_env={"env_vars": env},
                     include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING,
                     **local)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise ExecutorError(f"--executor ray: cannot reach a Ray cluster at "
                                f"{self.address or 'a new local instance'}: {exc}") from None
        self.out.mkdir(parents=True, exist_ok=True)
        self._marker = self.out / f".probefield-bench-{uuid.uuid4().hex}"
        self._marker.write_text("the bench driver's --out; Ray tasks that see it write here\n")
        self._task = ray.remote(cell_task).options(num_cpus=self.cpus,
                                                   memory=CELL_MEMORY_BYTES)
        for node in ray.nodes():
            if node.get("Alive"):
                resources = node.get("Resources", {})
                self.nodes[str(node["NodeID"])] = {
                    "role": "head" if "node:__internal_head__" in resources else "worker",
                    "cpus": resources.get("CPU", 0.0)}
        log.info("ray: %s CPUs in the cluster, %d per cell",
                 ray.cluster_resources().get("CPU"), self.cpus)

    def run(self, command: list[str], record: Path) -> tuple[int, str]:
        shipped = _archive(record) if record.exists() else None
        code, stderr, archive, node = self._ray.get(
            self._task.remote(command, str(record), str(self._marker), shipped))
        if archive is not None:
            _unpack(archive, record)
        self.placement[record.name] = node
        return code, stderr

    def close(self) -> None:
        self._marker.unlink(missing_ok=True)
        self._ray.shutdown()


def make_executor(kind: str, out: Path, cpus: int, address: str | None) -> Any:
    if kind == "local":
        if address is not None:
            raise ExecutorError("--address is for --executor ray")
        return LocalExecutor()
    if kind == "ray":
        return RayExecutor(out, cpus, address)
    raise ExecutorError(f"unknown executor {kind!r}: local or ray")
