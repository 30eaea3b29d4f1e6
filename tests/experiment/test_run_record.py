"""A small end-to-end run (scan -> interact -> label -> map) and the record it leaves."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import trimesh
import yaml

from probefield.record.report import write_report
from probefield.record.run_record import RunRecord
from probefield.scenes.loading import load_scene


def test_the_run_finishes_and_writes_every_part_of_the_record(small_record):
    metrics, out = small_record
    assert metrics["status"] == "finished"
    assert metrics["interactions"] == 4
    for name in ("config.yaml", "interactions.jsonl", "metrics.json", "checkpoint.pt",
                 "montage.png", "mesh.ply", "mesh_rigidity.ply", "images/final.png"):
        assert (out / name).is_file(), name
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["scene"] == "tiny-test" and config["modes"] == ["poke"]
    lines = (out / "interactions.jsonl").read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == [1, 2, 3, 4]
    assert all((out / "images" / f"{i:04d}.png").is_file() for i in range(1, 5))


def test_each_interaction_line_says_where_what_and_how_long(small_record):
    _, out = small_record
    for entry in RunRecord.open(out).interactions():
        assert len(entry.pixel) == 2 and len(entry.point) == 3
        assert np.isclose(np.linalg.norm(entry.normal), 1.0, atol=1e-3)
        assert entry.mode == "poke" and entry.property == "rigidity"
        assert set(entry.timings) >= {"select_s", "act_s", "return_s", "train_s"}
        if entry.success:
            assert entry.label.name in ("rigid", "soft")
            assert 0.0 <= entry.label.confidence <= 1.0
            assert entry.reading["force"]["unit"] == "N"
            trace = np.load(out / entry.trace_file)
            assert {"force", "displacement"} <= set(trace.files)
        else:
            assert entry.reason and entry.message


def _touched(scene, point: np.ndarray) -> str:
    """The rigidity of what a press at `point` met: an object's box (1 cm slack), else the
    table, which is rigid."""
    for obj in scene.objects:
        half = np.array(obj.shape.size) / 2 + 0.01
        if np.all(np.abs(point - np.array(obj.pose.position)) <= half):
            return "soft" if obj.physics.stiffness_n_per_m is not None else "rigid"
    return "rigid"


def test_measured_labels_match_what_the_robot_touched(small_record):
    """Each poke's label comes from the force it measured; it must be the truth there."""
    _, out = small_record
    scene = load_scene("tiny-test").scene
    entries = [e for e in RunRecord.open(out).interactions() if e.success]
    assert entries, "no interaction succeeded"
    for entry in entries:
        assert entry.label.name == _touched(scene, np.array(entry.point)), entry


def test_the_record_keeps_the_robots_time_beside_the_wall_time(small_record):
    """Robot time: the arm's motion by the simulator's clock plus the computing it waits on,
    so a run's cost on the arm does not depend on how fast this machine simulates; the
    training, counted in steps here, by its budget, so not on how loaded the machine is."""
    metrics, _ = small_record
    robot = [p["robot_s"] for p in metrics["curve"]]
    assert robot == sorted(robot) and robot[0] > 0  # the scan moved the arm and fitted
    waited = metrics["waited_s"]
    assert metrics["rescans"] == 0
    # the scan's 8 s of fitting went into the moves between its views (about 20 s of
    # them), and each poke's 2 s on its label into the return to the view (3-6 s each):
    # the arm waited on none of it
    assert waited["train"] == pytest.approx(0.0)
    assert metrics["phase_s"]["train_moving"] > 0
    assert waited["select"] == pytest.approx(metrics["phase_s"]["select"])
    waited = sum(waited[p] for p in ("train", "select", "mesh"))
    assert metrics["motion_s"] > 5.0  # a scan ring and four pokes, each many seconds
    assert metrics["robot_s"] == pytest.approx(metrics["motion_s"] + waited, rel=1e-3)
    assert robot[-1] <= metrics["robot_s"]
    noi = metrics["noi_0.9"]["rigidity"]
    reached = metrics["robot_s_0.9"]["rigidity"]
    assert (reached is None) == (noi is None)
    if noi is not None:
        assert reached == metrics["curve"][noi]["robot_s"]


def test_on_tiny_test_a_first_label_shows_on_its_object_one_interaction_later(
        small_record):
    """The default small run (tiny-test, 4 pokes): a class first labelled before the last
    interaction covers its object, IoU >= 0.5, on the map one interaction later, and each
    first label is scored. Not every one yet (issue 21's bar is 90 %): over seeds 0-3 of
    this run with the entropy rule 5 of 7 showed; with `reach`, the default since 48bf545,
    seed 0 shows both (IoU 0.90 and 0.88 since the label trains while the arm returns to
    the view; 0.90 and 0.85 since the scan fits while it moves and the poke descends to its
    press; 0.66 and 0.89 before)."""
    metrics, _ = small_record
    first = metrics["first_label"]["rigidity"]
    assert first["n"] >= 1, first
    assert first["shown"] >= 1, first
    scored = [p for p in metrics["curve"] if "rigidity.first_label_iou" in p]
    assert [p["rigidity.first_label_iou"] for p in scored] == first["iou"]


def test_the_map_gets_the_labelled_objects_right(small_record):
    metrics, _ = small_record
    assert metrics["miou"] > 0.6
    assert metrics["heads"]["rigidity"]["false_confidence"] < 0.1
    assert len(metrics["curve"]) == 5  # after the scan, then after each interaction
    assert metrics["curve"][-1]["rigidity.miou"] == metrics["miou"]
    assert metrics["heldout"]["views"] == 2 and metrics["heldout"]["rigidity.miou"] > 0.5


def test_the_mesh_is_coloured_by_the_property_and_the_checkpoint_loads(small_record):
    """Every vertex of the property mesh carries one of the head's class colours. (How
    right they are is not asked here: after this run's ~350 optimiser steps the field's
    surface at the iso-level is still the table alone; see test_geometry for the colouring
    itself.)"""
    from probefield.field.geometry import PALETTE

    _, out = small_record
    mesh = trimesh.load(out / "mesh_rigidity.ply")
    colours = np.unique(mesh.visual.vertex_colors[:, :3], axis=0)
    classes = {tuple(int(x) for x in c) for c in PALETTE[:3]}  # table, soft, rigid
    assert len(mesh.faces) > 100 and 1 <= len(colours) <= 3
    assert {tuple(int(x) for x in c) for c in colours} <= classes
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    assert state["interactions"] == 4 and "field" in state


def test_report_is_one_self_contained_html_page(small_record, tmp_path):
    _, out = small_record
    page = write_report(out, tmp_path / "report.html").read_text()
    assert page.count("<img src='data:image/png;base64,") >= 6  # curves, montage, 4 strips
    assert "rigidity.miou" in page
    assert "src='http" not in page and "href=" not in page  # nothing to fetch
    # each poke's reading, drawn from its trace as the viewer draws it
    assert page.count("<svg") == 4 and page.count("<polyline") >= 4
    assert page.count("force (N) against displacement (m)") == 4


def test_a_step_budget_trains_the_same_number_of_steps_whatever_the_load(tmp_path):
    """`training.steps_per_second`: budgets become step counts (the bench's setting)."""
    from small_runs import SMALL, small_run

    rate = 10.0  # not the suite's own rate, which SMALL sets
    metrics, _ = small_run(tmp_path / "run", interactions=2,
                           **{"training.steps_per_second": rate,
                              "training.background": False})
    assert metrics["status"] == "finished" and metrics["interactions"] == 2
    expected = rate * (SMALL["scan.geometry_s"] + 2 * SMALL["training.per_interaction_s"])
    checkpoint = RunRecord.open(tmp_path / "run").load_checkpoint()
    assert checkpoint["iteration"] == expected


@pytest.mark.slow  # about 40 s: .ci/run runs it after the default suite
def test_a_second_run_of_the_seed_gives_the_same_record_under_load(small_record, tmp_path,
                                                                   monkeypatch):
    """With step budgets the simulator counts the training while the arm moves by its own
    clock, so another job beside the run (here a process spinning on one core) changes
    nothing: the bench can judge a change on one run."""
    import subprocess
    import sys

    from small_runs import CLOCKS, portable_small_run

    _, first = small_record
    monkeypatch.setenv("PROBEFIELD_CONFIG_DIR", str(tmp_path / "config"))
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        portable_small_run(tmp_path / "again")
    finally:
        hog.kill()
        hog.wait()

    def lines(root):
        return [{k: e[k] for k in ("pixel", "label", "metrics", "labelled_keyframes")}
                for e in map(json.loads, (root / "interactions.jsonl").read_text().splitlines())]

    def timeless(entries):
        for e in entries:
            e["metrics"] = {k: v for k, v in e["metrics"].items() if k not in CLOCKS}
        return entries

    assert timeless(lines(tmp_path / "again")) == timeless(lines(first))
    a = RunRecord.open(first).load_checkpoint()
    b = RunRecord.open(tmp_path / "again").load_checkpoint()
    assert a["iteration"] == b["iteration"]
    for key, value in a["field"].items():
        assert torch.equal(value, b["field"][key]), key


def test_the_small_run_gives_the_pinned_record(small_record):
    """A refactoring of the loop must not change what it does: the small run acts on the same
    pixels, reads and labels the same and scores the same as the pinned record (regenerate
    it with `python tests/experiment/small_runs.py --pin` only for an intended change).
    On another CPU only where the first two interactions acted and what they labelled are
    held: the portable kernels keep those, but the floats after them (a contact index, the
    map's scores) and, from a press on an edge that slips on one CPU and not on another,
    the rest of the run can part."""
    from small_runs import PINNED, library_versions, machine, pinned_view

    _, out = small_record
    got = pinned_view(out)
    want = json.loads(PINNED.read_text())
    pinned_under = want.pop("libraries", {})
    pinned_on = want.pop("machine", {})
    moved = {name: f"{pinned_under.get(name)} -> {version}"
             for name, version in library_versions().items()
             if pinned_under.get(name) != version}
    why = (f"; the pin was made under other library versions ({moved}): if the loop did not "
           "change, re-pin" if moved else "")
    same_cpu = pinned_on == machine()
    if not same_cpu:
        why += f"; the pin was made on {pinned_on.get('cpu')}, this is {machine()['cpu']}"
        got["interactions"], want["interactions"] = (got["interactions"][:2],
                                                     want["interactions"][:2])
    assert [e["pixel"] for e in got["interactions"]] == [
        e["pixel"] for e in want["interactions"]], why
    assert [(e["label"] or {}).get("name") for e in got["interactions"]] == [
        (e["label"] or {}).get("name") for e in want["interactions"]], why
    if same_cpu:
        assert _same(got, want), why


def _same(got, want, path="record"):
    """Equal, floats to 1e-9 relative (the pinned file went through JSON)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), (path, set(got) ^ set(want))
        return all(_same(got[k], want[k], f"{path}.{k}") for k in want)
    if isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), path
        return all(_same(g, w, f"{path}[{i}]") for i, (g, w) in
                   enumerate(zip(got, want, strict=True)))
    if isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12), (path, got, want)
        return True
    assert got == want, (path, got, want)
    return True


def test_the_record_schema_describes_every_field_a_line_has(small_record, run_cli):
    _, out = small_record
    schema = run_cli("record", "schema").json()
    line = json.loads((out / "interactions.jsonl").read_text().splitlines()[0])
    assert set(line) == set(schema["properties"])
    assert schema["additionalProperties"] is False
    assert set(schema["required"]) >= {"index", "mode", "pixel", "point", "success"}


def test_a_record_line_that_does_not_fit_is_named_with_its_line(small_record, tmp_path,
                                                                run_cli):
    import shutil

    _, out = small_record
    assert run_cli("record", "check", str(out)).code == 0
    broken = tmp_path / "broken"
    shutil.copytree(out, broken)
    lines = (broken / "interactions.jsonl").read_text().splitlines()
    second = json.loads(lines[1])
    second["pixel"] = "somewhere"
    lines[1] = json.dumps(second)
    (broken / "interactions.jsonl").write_text("\n".join(lines) + "\n")
    result = run_cli("record", "check", str(broken))
    assert result.code == 2
    assert "interactions.jsonl:2" in result.stderr and "pixel" in result.stderr
