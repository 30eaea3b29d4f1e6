"""A re-scan after a disturbance sees (and scores) the scene as the first scan did: the same
interaction view, not whichever view the re-scan happened to reach first."""

from __future__ import annotations

import mujoco
import numpy as np
from small_runs import small_run

from probefield.experiment import session as session_module
from probefield.experiment.survey import Survey
from probefield.sim.ground_truth import pixel_owners


def _knock(backend, name: str) -> None:
    model, data = backend.model, backend.data
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    address = model.jnt_qposadr[model.body_jntadr[body]]
    data.qpos[address : address + 3] += [0.12, 0.0, 0.0]
    mujoco.mj_forward(model, data)


def test_after_a_rescan_the_scored_view_covers_the_objects_the_first_did(tmp_path, monkeypatch):
    backends, scans = [], []
    keep_backend = session_module.RunSession._backend
    keep_scan = Survey.scan_and_fit

    def backend(self, loaded, registry):
        backends.append(keep_backend(self, loaded, registry))
        return backends[-1]

    def scan_and_fit(self, state, refit_s=None):
        keep_scan(self, state, refit_s)
        first = state.views[0]
        owners = pixel_owners(first.frame.segmentation, backends[0].world.geom_owner)
        scans.append((first.q.copy(), owners, first.robot_fraction))

    def on_event(event):
        if event.index == 1:
            _knock(backends[0], "rigid-box")

    monkeypatch.setattr(session_module.RunSession, "_backend", backend)
    monkeypatch.setattr(Survey, "scan_and_fit", scan_and_fit)
    metrics, _ = small_run(tmp_path / "run", interactions=2, on_event=on_event)
    assert metrics["rescans"] == 1 and len(scans) == 2
    (q0, before, arm0), (q1, after, arm1) = scans
    np.testing.assert_allclose(q1, q0, atol=1e-6)
    objects = set(np.unique(before[before >= 0]).tolist())
    assert objects and objects <= set(np.unique(after[after >= 0]).tolist())
    scene_px = lambda owners: int(((owners >= 0) | (owners == -2)).sum())  # noqa: E731
    assert scene_px(after) >= 0.9 * scene_px(before)
    assert arm1 <= arm0 + 0.02
