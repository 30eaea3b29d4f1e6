"""What the viewer shows, computed without a browser: the map's colourings, the arm, the
readings' plots, the snapshots a record keeps for the replay."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from probefield.record.reading_plots import plot_svg, reading_plot
from probefield.record.run_record import RunRecord
from probefield.viewer.arm_shapes import ArmShapes
from probefield.viewer.map_layers import map_layers
from probefield.viewer.record_field import ReplayError, open_record_field


def test_a_record_keeps_a_small_snapshot_of_the_map_after_the_scan_and_each_interaction(
        viewer_record: Path) -> None:
    record = RunRecord.open(viewer_record)
    assert record.snapshots() == [0, 1, 2]
    sizes = [p.stat().st_size for p in (viewer_record / "snapshots").glob("*.pt")]
    assert max(sizes) < 200_000  # 30 interactions stay far below the 20 MB
    cameras = json.loads((viewer_record / "views.json").read_text())["cameras"]
    assert len(cameras) >= 2 and np.asarray(cameras[0]["pose"]).shape == (4, 4)
    assert all(len(e.joints) == 7 for e in record.interactions())


def test_the_maps_after_the_scan_and_after_the_pokes_differ_where_the_labels_went(
        viewer_record: Path) -> None:
    source = open_record_field(viewer_record)
    assert "after the scan" in source.load(0)
    before = map_layers(source.field, source.low, source.high, 32)
    source.load(2)
    after = map_layers(source.field, source.low, source.high, 32)
    assert set(after.colourings) == {"rgb", "rigidity", "rigidity uncertainty"}
    for layers in (before, after):
        for colours in layers.colourings.values():
            assert colours.shape == (len(layers.vertices), 3) and colours.dtype == np.uint8
    assert [name for name, _ in after.legends["rigidity"].classes] == ["table", "rigid", "soft"]
    # two labels made the map surer: the uncertainty colouring moved
    assert not np.array_equal(before.colourings["rigidity uncertainty"][:100],
                              after.colourings["rigidity uncertainty"][:100]) or (
        len(before.vertices) != len(after.vertices))


def test_a_poke_reading_is_plotted_as_force_against_displacement(viewer_record: Path
                                                                  ) -> None:
    entry = RunRecord.open(viewer_record).interactions()[0]
    plot = reading_plot(entry, viewer_record, ("displacement", "force"))
    assert plot is not None and (plot.x_name, plot.y_name) == ("displacement", "force")
    assert plot.x_unit == "m" and plot.y_unit == "N"
    assert float(np.max(plot.ys[0])) > 1.0  # it pushed on something
    svg = plot_svg(plot)
    assert svg.startswith("<svg") and "<polyline" in svg and "force (N)" in svg


def test_without_a_declared_plot_the_first_channel_is_plotted_against_time(
        viewer_record: Path) -> None:
    entry = RunRecord.open(viewer_record).interactions()[0]
    plot = reading_plot(entry, viewer_record, None)
    assert plot is not None and plot.x_name == "time"


def test_the_arm_is_drawn_from_the_urdfs_capsules_at_its_joints() -> None:
    arm = ArmShapes()
    home = arm.poses(np.zeros(7))
    bent = arm.poses(np.array([0.5, 0.3, 0.0, -1.5, 0.0, 1.8, 0.8]))
    assert len(arm.links) == len(home) >= 10
    moved = [not np.allclose(a[:3, 3], b[:3, 3]) for a, b in zip(home, bent, strict=True)]
    assert any(moved) and not all(moved)  # the base stays, the hand moves


def test_rerun_logs_the_live_run_when_asked(viewer_record: Path) -> None:
    pytest.importorskip("rerun")
    recording = viewer_record / "rerun.rrd"
    assert recording.is_file() and recording.stat().st_size > 10_000


def test_a_folder_that_is_not_a_record_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ReplayError, match=r"config\.yaml"):
        open_record_field(tmp_path)


def test_a_record_from_before_snapshots_replays_its_final_map_and_says_so(
        viewer_record: Path, tmp_path: Path) -> None:
    """No snapshots/, no views.json, no joints in its interactions: what records written
    before the viewer hold."""
    import shutil

    pytest.importorskip("viser")
    from probefield.viewer.replay import Replay

    old = tmp_path / "old"
    shutil.copytree(viewer_record, old, ignore=shutil.ignore_patterns("snapshots",
                                                                       "views.json"))
    lines = [json.loads(line) for line in (old / "interactions.jsonl").read_text().splitlines()]
    (old / "interactions.jsonl").write_text("".join(
        json.dumps({k: v for k, v in line.items() if k != "joints"}) + "\n" for line in lines))
    replay = Replay(old, port=0)
    try:
        assert replay.snapshots == [] and replay.slider is None
        assert "no snapshots" in replay.scene.map_note.content
        assert "final map (after 2 interactions)" in replay.scene.map_note.content
        assert replay.scene.sent["/map"] == 1 and replay.scene.sent["/interactions"] == 2
        assert replay.scene.sent["/arm"] == 0  # no joints recorded: no arm to pose
    finally:
        replay.close()


def test_view_on_a_folder_that_is_not_a_record_exits_2_naming_it(tmp_path: Path, capsys
                                                                 ) -> None:
    from probefield.cli.main import main

    assert main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and "not a run record" in err


def test_without_viser_the_viewer_says_how_to_install_it(tmp_path: Path, capsys,
                                                         monkeypatch) -> None:
    import importlib.util

    from probefield.cli.main import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "viser" else real(name, *a))
    out = tmp_path / "record"
    assert main(["run", "--scene", "tiny-test", "--viewer", "--out", str(out)]) == 2
    assert "pip install -e \".[viewer]\"" in capsys.readouterr().err
    assert not out.exists()  # refused before the record was made
    assert main(["view", str(tmp_path)]) == 2
    assert "viser" in capsys.readouterr().err


def test_the_live_mesher_process_meshes_the_newest_map_one_at_a_time(
        viewer_record: Path) -> None:
    """The live viewer meshes in a nice-19 process (a thread would share torch's pool with
    the loop): it gives the same surface as meshing here, and takes one job at a time."""
    import threading

    from probefield.viewer.mesher_process import MesherProcess

    source = open_record_field(viewer_record)
    source.load(2)
    weights = {k: v.clone() for k, v in source.field.state_dict().items()}
    results, done = [], threading.Event()

    def got(result) -> None:
        results.append(result)
        done.set()

    mesher = MesherProcess(source.config, 32, got)
    try:
        assert mesher.submit(weights, source.low, source.high, 2)
        assert not mesher.submit(weights, source.low, source.high, 3)  # busy: refused
        assert done.wait(120), "the mesher process never answered"
        outcome, layers, index = results[0]
        assert (outcome, index) == ("layers", 2)
        here = map_layers(source.field, source.low, source.high, 32)
        assert len(layers.vertices) == len(here.vertices)
        np.testing.assert_allclose(layers.vertices, here.vertices, atol=1e-5)
        assert np.array_equal(layers.colourings["rigidity"], here.colourings["rigidity"])
        assert not mesher.busy
        assert mesher.submit(weights, source.low, source.high, 3)  # free again
    finally:
        mesher.close()
