"""Faults during a run: failed interactions, a knocked-over object, missing capabilities."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from small_runs import IDEAL, small_run

from probefield.experiment.experimenter import FAILED_RADIUS_PX, Experimenter, RunRefused
from probefield.experiment.run_config import load_run_config
from probefield.plugin_host import shared_registry
from probefield.record.run_record import RunRecord
from probefield.scenes.loading import load_scene
from probefield_sdk import SensorTimeout


def _poke_times_out(monkeypatch, on_call: int) -> None:
    """The `on_call`-th poke of the run loses its wrench stream (a sensor fault)."""
    from probefield_poke.primitive import PokePrimitive

    calls = {"n": 0}
    original = PokePrimitive.execute

    def flaky(self, robot, target, sensor):
        calls["n"] += 1
        if calls["n"] == on_call:
            raise SensorTimeout("the wrench stream stopped")
        return original(self, robot, target, sensor)

    monkeypatch.setattr(PokePrimitive, "execute", flaky)


def test_a_failed_interaction_is_recorded_masked_and_the_run_goes_on(tmp_path, monkeypatch):
    _poke_times_out(monkeypatch, on_call=2)
    metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=3)
    entries = RunRecord.open(tmp_path / "run").interactions()
    assert len(entries) == 3 and metrics["status"] == "finished"
    assert not entries[1].success and entries[1].label is None
    assert entries[1].reason == "timeout" and "stopped" in entries[1].message
    assert metrics["failures"].get("timeout") == 1
    # the failed pixel and a disc around it are masked: the next pick lands elsewhere
    gap = np.hypot(*np.subtract(entries[2].pixel, entries[1].pixel))
    assert gap > FAILED_RADIUS_PX


def test_with_count_failed_off_the_run_goes_on_until_enough_succeed(tmp_path, monkeypatch):
    _poke_times_out(monkeypatch, on_call=1)
    metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=2, count_failed=False)
    entries = RunRecord.open(tmp_path / "run").interactions()
    assert metrics["status"] == "finished"
    # the injected timeout first; then as many tries as two successes take (a press of the
    # run's own may slip off an edge, which the run counts as a failure of its own), and
    # the run stops at the second success
    assert not entries[0].success and entries[0].reason == "timeout"
    assert sum(e.success for e in entries) == 2 and entries[-1].success
    assert metrics["successes"] == 2 and metrics["interactions"] == len(entries) >= 3


def _knock_over(backend, name: str) -> None:
    """Slide an object 12 cm away from the robot, as if the arm had shoved it (sim state only)."""
    model, data = backend.model, backend.data
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    address = model.jnt_qposadr[model.body_jntadr[body]]
    data.qpos[address : address + 3] += [0.12, 0.0, 0.0]
    mujoco.mj_forward(model, data)


def _knocking_after_first(patch: pytest.MonkeyPatch) -> tuple[list, object]:
    """(the run's backends, an on_event that slides the box away after interaction 1),
    with the session patched to keep its simulator backend where the test can reach it."""
    from probefield.experiment import session as session_module

    backends: list = []
    original = session_module.RunSession._backend

    def keep(self, loaded, registry):
        backends.append(original(self, loaded, registry))
        return backends[-1]

    def on_event(event):
        if event.index == 1:
            _knock_over(backends[0], "rigid-box")

    patch.setattr(session_module.RunSession, "_backend", keep)
    return backends, on_event


@pytest.mark.slow  # about 20 s: .ci/run runs it after the default suite
def test_with_no_rescan_left_a_disturbance_is_reported_once(tmp_path):
    """The change is flagged where it happened, not again on every later interaction."""
    with pytest.MonkeyPatch.context() as patch:
        _, on_event = _knocking_after_first(patch)
        metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=4, on_event=on_event,
                               **{"disturbance.max_rescans": 0})
    entries = RunRecord.open(tmp_path / "run").interactions()
    assert metrics["rescans"] == 0
    assert [e.disturbance for e in entries] == [False, True, False, False]


@pytest.mark.slow  # about 20 s: .ci/run runs it after the default suite
def test_a_knocked_over_object_triggers_a_rescan(tmp_path):
    from probefield.experiment import scene_changes

    replayed = []

    def spy(trainer, views, modes, entries):
        replayed.append([e.point for e in entries])
        return replay(trainer, views, modes, entries)

    from probefield.experiment.survey import Survey
    from probefield.sim.ground_truth import pixel_owners

    scans = []  # (interaction view's joints, its pixel owners, its share of arm pixels)
    keep_scan = Survey.scan_and_fit

    def scan_and_fit(self, state, refit_s=None):
        keep_scan(self, state, refit_s)
        first = state.views[0]
        owners = pixel_owners(first.frame.segmentation, backends[0].world.geom_owner)
        scans.append((first.q.copy(), owners, first.robot_fraction))

    replay = scene_changes.replay_labels
    with pytest.MonkeyPatch.context() as patch:
        backends, on_event = _knocking_after_first(patch)
        patch.setattr(scene_changes, "replay_labels", spy)
        patch.setattr(Survey, "scan_and_fit", scan_and_fit)
        metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=3, on_event=on_event)
    entries = RunRecord.open(tmp_path / "run").interactions()
    assert metrics["rescans"] == 1
    assert [e.disturbance for e in entries] == [False, True, False]
    # the re-scan put back the readings so far, the one it followed included
    assert replayed == [[e.point for e in entries[:2]]]
    # and it sees, and scores, the scene as the first scan did: the same interaction
    # view, every object the first saw, as much of the scene, no more of the arm
    (q0, before, arm0), (q1, after, arm1) = scans
    np.testing.assert_allclose(q1, q0, atol=1e-6)
    objects = set(np.unique(before[before >= 0]).tolist())
    assert objects and objects <= set(np.unique(after[after >= 0]).tolist())
    scene_px = lambda owners: int(((owners >= 0) | (owners == -2)).sum())  # noqa: E731
    assert scene_px(after) >= 0.9 * scene_px(before)
    assert arm1 <= arm0 + 0.02


class _NoWrenchRobot:
    capabilities = frozenset({"rgbd"})

    def __init__(self) -> None:
        self.moved = False

    def move_joints(self, goal) -> None:
        self.moved = True


def test_a_mode_the_robot_cannot_run_is_refused_before_moving(tmp_path):
    config = load_run_config(scene="tiny-test", modes=["poke"])
    robot = _NoWrenchRobot()
    with pytest.raises(RunRefused, match="needs \\['wrench'\\]"):
        Experimenter(config, RunRecord(tmp_path), robot, load_scene("tiny-test").scene,
                     registry=shared_registry())
    assert not robot.moved


@pytest.mark.parametrize(("flag", "value", "expected"), [
    ("--scene", "no-such-scene", "built-in scenes: "),
    ("--mode", "no-such-mode", "known modes: "),
    ("--strategy", "no-such-strategy", "known: entropy"),
])
def test_unknown_names_exit_2_with_the_known_ones(run_cli, tmp_path, flag, value, expected):
    result = run_cli("run", "--quiet", "--out", str(tmp_path / "run"), flag, value,
                     "--scene" if flag != "--scene" else "--seed",
                     "tiny-test" if flag != "--scene" else "0")
    assert result.code == 2, result.stderr
    assert expected in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()  # refused before a record was made


def test_a_used_output_folder_is_refused(run_cli, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "keep.txt").write_text("mine")
    result = run_cli("run", "--quiet", "--out", str(tmp_path / "run"))
    assert result.code == 2 and "--resume" in result.stderr
    assert (tmp_path / "run" / "keep.txt").read_text() == "mine"


def test_a_bad_run_config_names_the_file_and_field(run_cli, tmp_path):
    config = tmp_path / "run.yaml"
    config.write_text("scene: tiny-test\ninteractions: -3\nscan: {views: 4, speed: 2}\n")
    result = run_cli("run", "--config", str(config), "--out", str(tmp_path / "run"))
    assert result.code == 2
    assert str(config) in result.stderr
    assert "interactions" in result.stderr and "scan.speed" in result.stderr
    assert not (tmp_path / "run").exists()


def test_rerun_without_its_package_is_refused_with_the_install_line(tmp_path, monkeypatch):
    import sys

    from probefield.experiment.session import RunSession, SessionError

    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    session = RunSession.prepare(overrides={"scene": "tiny-test", "rerun": True},
                                 out=tmp_path / "run")
    with pytest.raises(SessionError, match=r"pip install 'probefield\[rerun\]'"):
        session.run()


def test_a_part_that_raises_is_recorded_with_its_traceback_and_repeated_raising_stops_the_run(
        tmp_path, monkeypatch):
    """A bug in a mode is a failed interaction, not the end of the run; when it keeps
    raising, the run stops as `mode_failing`, naming the mode, and stays resumable."""
    from probefield_poke.primitive import PokePrimitive

    calls = {"n": 0}
    original = PokePrimitive.execute

    def buggy(self, robot, target, sensor):
        calls["n"] += 1
        if calls["n"] >= 2:
            return robot.no_such_method()  # what a third party's primitive may well do
        return original(self, robot, target, sensor)

    monkeypatch.setattr(PokePrimitive, "execute", buggy)
    metrics, _ = small_run(tmp_path / "run", **IDEAL, interactions=5, max_mode_errors=2)
    entries = RunRecord.open(tmp_path / "run").interactions()
    assert metrics["status"] == "mode_failing" and metrics["failing_mode"] == "poke"
    assert [e.success for e in entries] == [True, False, False]
    for entry in entries[1:]:
        assert entry.reason == "primitive_error" and "AttributeError" in entry.message
        assert "no_such_method" in entry.traceback
    assert metrics["failures"] == {"primitive_error": 2}


def test_a_mode_whose_property_the_scene_lacks_is_refused_before_a_record(run_cli, tmp_path):
    result = run_cli("run", "--quiet", "--scene", "tiny-test", "--mode", "temperature",
                     "--out", str(tmp_path / "run"))
    assert result.code == 2 and "Traceback" not in result.stderr
    assert "no ground truth of property 'temperature_c'" in result.stderr
    assert "rigidity" in result.stderr  # what the scene does have
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(("settings", "expected"), [
    ("{poke: {no_such_setting: 1}}", "no_such_setting"),
    ("{pokee: {}}", "'pokee', which this run does not run"),
])
def test_mode_settings_that_do_not_fit_are_refused_before_a_record(run_cli, tmp_path,
                                                                   settings, expected):
    config = tmp_path / "run.yaml"
    config.write_text(f"scene: tiny-test\nmodes: [poke]\nmode_settings: {settings}\n")
    result = run_cli("run", "--quiet", "--config", str(config), "--out", str(tmp_path / "run"))
    assert result.code == 2 and expected in result.stderr, result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()


def test_a_mode_whose_part_reference_is_wrong_is_refused_before_a_record(tmp_path,
                                                                        monkeypatch):
    """`probefield modes` only reads manifests, so it calls such a mode ok; the run builds
    every part before it records anything."""
    from probefield.experiment import session as session_module
    from probefield.plugin_host import discovery
    from probefield_sdk import hookimpl

    registry = discovery.load_plugins()
    typo = registry.get("poke").manifest.model_copy(update={
        "id": "poke-typo", "converter": "probefield_poke.converter:NoSuchConverter"})

    class Plugin:
        @hookimpl
        def register_modes(self, register):
            register(typo)

    registry.add_plugin("typo-plugin", Plugin())
    monkeypatch.setattr(discovery, "_shared", registry)
    with pytest.raises(session_module.SessionError, match=r"poke-typo.*typo-plugin.*"
                       r"NoSuchConverter"):
        session_module.RunSession.prepare(overrides={"scene": "tiny-test",
                                                     "modes": ["poke-typo"]},
                                          out=tmp_path / "run")
    assert not (tmp_path / "run").exists()
