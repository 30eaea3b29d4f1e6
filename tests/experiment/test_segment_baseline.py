"""The segment baseline's own map: readings spread over segments, the table from the model."""

from __future__ import annotations

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.camera.scan_view import ScanView
from probefield.evaluation.segment_baseline import propagated_map, readings_in_view
from probefield.field.heads import HeadSpec
from probefield.maps.table_model import TableMasks
from probefield.record.interaction import Interaction, RecordedLabel, readings

MATERIAL = HeadSpec("material", "categorical", ("table", "wool", "cotton"))
STIFFNESS = HeadSpec("stiffness", "continuous", unit="N/m", minimum=0.0, maximum=1000.0)
STEP, H, W = 4, 30, 40


def _segments() -> np.ndarray:
    segments = np.full((H, W), -1, np.int32)
    segments[5:15, 5:15] = 0
    segments[5:15, 20:35] = 1
    return segments


def _table() -> TableMasks:
    table = np.zeros((H, W), bool)
    table[20:] = True
    off = np.zeros((H, W), bool)
    off[25:, :5] = True  # something flat of another colour on the table
    return TableMasks(table, off, table)


def test_each_reading_fills_its_segment_and_the_table_model_labels_the_table():
    labels = propagated_map(_segments(), {(8, 9): 2}, MATERIAL, _table(), table_class=0)
    assert (labels[5:15, 5:15] == 2).all()
    assert (labels[5:15, 20:35] == -1).all()  # never read: no label, scored as wrong
    assert (labels[20:25] == 0).all() and (labels[25:, 5:] == 0).all()
    assert (labels[25:, :5] == -1).all()  # the model rules the table out there
    assert (labels[16:20] == -1).all()


def test_a_continuous_reading_spreads_its_value_and_leaves_nan_elsewhere():
    labels = propagated_map(_segments(), {(6, 30): 320.0}, STIFFNESS, _table(), None)
    assert np.allclose(labels[5:15, 20:35], 320.0)
    assert np.isnan(labels[5:15, 5:15]).all() and np.isnan(labels[20:]).all()


def _view() -> ScanView:
    depth = np.full((H * STEP, W * STEP), 0.5, np.float32)
    k = Intrinsics(W * STEP, H * STEP, 200.0, 200.0, W * STEP / 2, H * STEP / 2)
    frame = RGBDFrame(np.zeros((H * STEP, W * STEP, 3), np.uint8), depth, np.eye(4), k, 0.0)
    return ScanView(np.zeros(7), frame, 0)


def _point(view: ScanView, row: int, col: int, z: float = 0.5) -> list[float]:
    u, v = view.native_pixel(row, col, W)
    k = view.frame.intrinsics
    return [(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z]


def test_readings_are_the_modes_successes_where_their_points_show_now():
    view = _view()
    entries = [
        _entry("spectro", 1, _point(view, 8, 9)),
        _entry("spectro", None, _point(view, 3, 3)),  # failed
        _entry("poke", 1, _point(view, 9, 25)),
        # off the surface the capture shows (a young field's depth): still its pixel
        _entry("spectro", 2, _point(view, 10, 30, z=0.54)),
        # outside this capture (read before a re-scan from elsewhere)
        _entry("spectro", 1, [5.0, 0.0, 0.5]),
    ]
    assert readings_in_view(readings(entries, "spectro"), view, W) == {(8, 9): 1,
                                                                       (10, 30): 2}


def _entry(mode: str, value: int | None, point: list[float]) -> Interaction:
    label = None if value is None else RecordedLabel(value=value, name=str(value),
                                                     confidence=1.0)
    return Interaction(index=1, mode=mode, property="material", view=0, keyframe=0,
                       pixel=(0, 0), pixel_native=(0.5, 0.5), point=point,
                       normal=(0.0, 0.0, 1.0), success=value is not None, label=label)


def test_a_segment_run_records_the_papers_score_beside_the_fields(tmp_path):
    """Before any reading the baseline's map is the table alone; each reading adds a
    segment. The field's map is scored as for every strategy."""
    from small_runs import small_run

    metrics, _ = small_run(tmp_path / "record", strategy="segment", interactions=2)
    curve = metrics["curve"]
    assert all("propagated_miou" in point and "miou" in point for point in curve)
    entries = _entries(tmp_path / "record")
    assert any(e.success for e in entries) and len(curve) == len(entries) + 1
    for before, after, entry in zip(curve, curve[1:], entries, strict=False):
        if entry.success:  # each reading is counted in the point of its interaction
            assert after["propagated_miou"] > before["propagated_miou"]
    assert metrics["propagated_miou"] == curve[-1]["propagated_miou"]
    assert metrics["heads"]["rigidity"]["propagated_miou"] == metrics["propagated_miou"]


def _entries(record):
    from probefield.record.run_record import RunRecord

    return list(RunRecord.open(record).interactions())
