"""A run never moves the arm blind: with no checked way back it stops as `stuck`, keeps the
reading, and goes on from the record once the way is clear; the simulator's contact log
and the motion count land in metrics.json."""

from __future__ import annotations

import numpy as np
import trimesh
from small_runs import IDEAL, small_run

from probefield.experiment.session import RunSession
from probefield.record.run_record import RunRecord


def _slab() -> trimesh.Trimesh:
    """A shelf through the arm's shoulder height: no configuration the arm can be in clears
    it, so nothing can be planned once it is there."""
    slab = trimesh.creation.box((3.0, 3.0, 0.02))
    slab.apply_translation((0.5, 0.0, 0.29))
    return slab


def test_no_checked_way_back_stops_the_run_as_stuck_and_resume_goes_on(tmp_path, monkeypatch):
    from probefield_poke.primitive import PokePrimitive

    original = PokePrimitive.execute
    where: list[np.ndarray] = []

    def then_blocked(self, robot, target, sensor):
        trace = original(self, robot, target, sensor)
        robot.world.add_mesh("shelf", _slab())  # appears while the arm is at the object
        where.append(robot.backend.joint_positions().copy())
        return trace

    backends = []
    keep = RunSession._backend
    monkeypatch.setattr(RunSession, "_backend",
                        lambda self, loaded, registry: backends.append(
                            keep(self, loaded, registry)) or backends[-1])
    with monkeypatch.context() as patch:
        patch.setattr(PokePrimitive, "execute", then_blocked)
        metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=2)
    assert metrics["status"] == "stuck"
    assert "no_clear_path" in metrics["stuck"] or "contact" in metrics["stuck"]
    entries = RunRecord.open(tmp_path / "run").interactions()
    assert len(entries) == 1
    stuck = entries[0]
    assert stuck.reason == "no_clear_path" and "no checked path back" in stuck.message
    assert stuck.success and stuck.label is not None  # the reading is not lost
    # the arm stayed where the shelf caught it: nothing moved it unchecked
    np.testing.assert_allclose(backends[0].joint_positions(), where[0], atol=0.02)
    assert metrics["motions"]["unplanned"] == 0 and metrics["motions"]["executed"] > 0
    # the simulator's contact log: nothing touched on the way (the shelf is the planner's)
    contacts = metrics["contacts"]
    assert contacts["over_5n"] == 0 and contacts["count"] == len(contacts["events"])

    resumed = RunSession.prepare(resume=tmp_path / "run").run()
    assert resumed["status"] == "finished"
    after = RunRecord.open(tmp_path / "run").interactions()
    assert [e.index for e in after] == [1, 2]
    assert resumed["motions"]["unplanned"] == 0
    assert resumed["motions"]["executed"] > metrics["motions"]["executed"]


def test_the_planner_keeps_clear_of_what_the_view_last_saw(tmp_path, monkeypatch):
    """Beside the field's mesh, a cell coarser than the planner's margin, the planner
    avoids the interaction view's latest capture: from the scan on, and renewed by each
    look after an interaction (not only after a push)."""
    from probefield.motion.collision_world import CollisionWorld

    events: list[tuple[str, int]] = []
    add = CollisionWorld.add_mesh

    def spy(self, name, mesh):
        events.append((name, len(mesh.faces)))
        return add(self, name, mesh)

    monkeypatch.setattr(CollisionWorld, "add_mesh", spy)
    metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=2)
    assert metrics["status"] == "finished"
    names = [name for name, _ in events]
    # the scan's: the view's capture, then the mesh that leaves out what it sees through
    assert names[:2] == ["capture", "scene"]
    assert names.count("capture") >= 3  # and a fresh one after each interaction
    assert all(faces > 100 for name, faces in events if name == "capture")
