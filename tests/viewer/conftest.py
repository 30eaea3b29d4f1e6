"""A small finished record for the viewer's tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "experiment"))

from small_runs import small_run


@pytest.fixture(scope="package")
def viewer_record(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two pokes on tiny-test, snapshots and all, logged to rerun too (where rerun-sdk is
    installed: the test extra has it)."""
    import importlib.util

    rerun = importlib.util.find_spec("rerun") is not None
    out = tmp_path_factory.mktemp("viewer") / "record"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PROBEFIELD_CONFIG_DIR", str(tmp_path_factory.mktemp("config")))
        metrics, _ = small_run(out, interactions=2, rerun=rerun)
    assert metrics["status"] == "finished"
    return out

