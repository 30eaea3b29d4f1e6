"""Fixtures of the experiment-loop tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from small_runs import portable_small_run


@pytest.fixture(scope="module")
def small_record(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    """One finished small run shared by the record tests, under the pinned numerics."""
    out = tmp_path_factory.mktemp("run") / "record"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PROBEFIELD_CONFIG_DIR", str(tmp_path_factory.mktemp("config")))
        metrics = portable_small_run(out)
    return metrics, out
