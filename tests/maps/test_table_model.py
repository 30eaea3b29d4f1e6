"""The table model: the table top is near its plane and of its colour; cloth on it is not."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.camera.rgbd import Intrinsics, RGBDFrame, back_project
from probefield.field.geometry import surface_maps
from probefield.maps.table_model import MIN_FLOOR_M, TableModel
from probefield.maps.view_maps import hole_table

H, W = 120, 160
GREY = (200, 200, 196)
BURGUNDY = (139, 45, 58)


def _top_down(heights: np.ndarray, rgb: np.ndarray, noise_m: float = 0.0007,
              seed: int = 0) -> RGBDFrame:
    """A camera 0.5 m above a table at z = 0, looking straight down."""
    rng = np.random.default_rng(seed)
    depth = (0.5 - heights + rng.normal(0.0, noise_m, heights.shape)).astype(np.float32)
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[2, 3] = 0.5
    return RGBDFrame(rgb, depth, pose, Intrinsics(W, H, 150.0, 150.0, W / 2, H / 2), 0.0)


def _scene(seed: int = 0) -> tuple[RGBDFrame, np.ndarray, np.ndarray, np.ndarray]:
    """A grey table with a 4 mm burgundy cloth (left) and a table-grey box (right)."""
    rng = np.random.default_rng(seed)
    heights = np.zeros((H, W))
    rgb = np.empty((H, W, 3), np.uint8)
    shade = rng.normal(0.0, 6.0, (H, W, 1))  # lighting varies across the table
    rgb[:] = np.clip(np.asarray(GREY) + shade, 0, 255).astype(np.uint8)
    cloth = np.zeros((H, W), bool)
    cloth[30:90, 20:70] = True
    box = np.zeros((H, W), bool)
    box[40:80, 100:140] = True
    heights[cloth] = 0.004
    rgb[cloth] = np.clip(np.asarray(BURGUNDY) + shade[cloth], 0, 255).astype(np.uint8)
    heights[box] = 0.05
    table = ~cloth & ~box
    return _top_down(heights, rgb, seed=seed), table, cloth, box


def test_flat_cloth_is_not_the_table_but_the_table_around_it_is() -> None:
    frame, table, cloth, box = _scene()
    model = TableModel.fit([frame], table_height=0.0)
    assert model.tones
    verdict = model.frame_masks(frame)
    is_table, not_actionable = verdict.table, verdict.not_actionable
    assert is_table[table].mean() > 0.98
    assert is_table[cloth].mean() < 0.01, "a 4 mm cloth of another colour was taken for table"
    assert not is_table[box].any(), "a table-coloured box 5 cm tall is not the table"
    assert verdict.off_table[cloth].all() and verdict.off_table[box].all()
    assert not (verdict.off_table & is_table).any()
    # the cloth stays open to a mode; only what noise cannot tell from the plane is closed
    assert not_actionable[cloth].mean() < 0.05
    assert not_actionable[table].mean() > 0.98
    assert MIN_FLOOR_M <= model.floor_m < 0.004


def test_lone_off_colour_pixels_on_the_table_are_still_the_table() -> None:
    """Camera noise flips single pixels' colour; only a flat *thing* is off the table."""
    frame, table, cloth, _ = _scene()
    rng = np.random.default_rng(3)
    speckles = table & (rng.random(table.shape) < 0.01)
    frame.rgb[speckles] = BURGUNDY
    verdict = TableModel.fit([frame], 0.0).frame_masks(frame)
    assert verdict.table[speckles].mean() > 0.95
    assert not verdict.table[cloth].any()


def test_the_floor_follows_the_measured_depth_noise() -> None:
    frame, *_ = _scene()
    quiet = TableModel.fit([frame], 0.0)
    noisy_frame = _top_down(np.zeros((H, W)), frame.rgb, noise_m=0.002, seed=1)
    noisy = TableModel.fit([noisy_frame], 0.0)
    assert noisy.floor_m > quiet.floor_m
    assert noisy.floor_m == pytest.approx(0.006, rel=0.25)


def test_strided_masks_match_the_full_resolution_ones() -> None:
    frame, *_ = _scene()
    model = TableModel.fit([frame], 0.0)
    full = model.frame_masks(frame).table
    small = model.frame_masks(frame, stride=4).table
    assert small.shape == full[::4, ::4].shape
    assert (small == full[::4, ::4]).mean() > 0.97


def test_without_a_view_of_the_table_the_model_is_geometric() -> None:
    heights = np.full((H, W), 0.05)
    rgb = np.full((H, W, 3), 90, np.uint8)
    frame = _top_down(heights, rgb)
    model = TableModel.fit([frame], 0.0)
    assert not model.tones
    low = _top_down(np.where(np.arange(W) < 80, 0.0, 0.05)[None].repeat(H, 0), rgb)
    is_table = model.frame_masks(low).table
    assert is_table[:, :78].all() and not is_table[:, 82:].any()


def test_laundry_cloth_in_the_simulator_is_told_from_the_table() -> None:
    """On the laundry pile seen from one of its fixed cameras, against the ground truth."""
    from probefield.plugin_host import shared_registry
    from probefield.scenes.loading import load_scene
    from probefield.sim.factory import make_sim_robot

    loaded = load_scene("laundry-pile")
    robot = make_sim_robot(loaded, seed=0, registry=shared_registry())
    try:
        frame = robot.capture(robot.world.view_cameras[0])
        truth = robot.ground_truth(frame)["material"]
    finally:
        robot.close()
    model = TableModel.fit([frame], loaded.scene.table.height)
    verdict = model.frame_masks(frame)
    is_table, not_actionable = verdict.table, verdict.not_actionable
    valid = frame.depth > 0
    table = valid & (truth == 0)
    cloth = valid & (truth >= 6)
    assert cloth.sum() > 1000
    assert is_table[table].mean() > 0.97
    assert is_table[cloth].mean() < 0.02
    assert not_actionable[cloth].mean() < 0.1


def _posed_off(frame: RGBDFrame, dz: float, tilt_rad: float) -> RGBDFrame:
    """The same capture with the pose a calibrated cell reports: `dz` too high and tilted
    about the camera's x axis, so the whole table back-projects off its nominal plane."""
    c, s = np.cos(tilt_rad), np.sin(tilt_rad)
    off = np.eye(4)
    off[:3, :3] = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    off[2, 3] = dz
    return RGBDFrame(frame.rgb, frame.depth, off @ frame.pose, frame.intrinsics, 0.0)


def test_a_capture_posed_a_few_millimetres_off_keeps_its_table_and_its_cloth() -> None:
    """Each capture is judged against the table plane it measured: 3 mm of calibration
    error is as much as the cloth is thick."""
    frame, table, cloth, box = _scene()
    other, *_ = _scene(seed=1)
    high, low = _posed_off(frame, 0.003, 0.004), _posed_off(other, -0.003, -0.004)
    model = TableModel.fit([high, low], table_height=0.0)
    assert MIN_FLOOR_M <= model.floor_m < 0.004, "the floor is the depth noise, not the pose error"
    for capture in (high, low):
        verdict = model.frame_masks(capture)
        assert verdict.table[table].mean() > 0.98
        assert verdict.table[cloth].mean() < 0.01
        assert not verdict.table[box].any()
        assert verdict.not_actionable[cloth].mean() < 0.05


def test_each_capture_is_matched_to_the_table_colour_it_saw() -> None:
    """Auto exposure and white balance move the table's colour between captures; a flat
    cloth close to the table's tint in one capture is still not the table there."""
    rng = np.random.default_rng(0)
    heights = np.zeros((H, W))
    cloth = np.zeros((H, W), bool)
    cloth[30:90, 20:70] = True
    heights[cloth] = 0.004
    base = np.empty((H, W, 3))
    base[:] = GREY
    base[cloth] = (214, 196, 170)  # a beige 4 mm cloth, near the grey table's tint
    base += rng.normal(0.0, 3.0, (H, W, 1))
    captures = []
    for seed, gain in enumerate(((1.0, 1.0, 1.0), (0.88, 0.95, 1.10), (1.12, 1.06, 0.90))):
        rgb = np.clip(base * np.asarray(gain), 0, 255).astype(np.uint8)
        captures.append(_top_down(heights, rgb, seed=seed))
    model = TableModel.fit(captures, table_height=0.0)
    for capture in captures:
        verdict = model.frame_masks(capture)
        assert verdict.table[~cloth].mean() > 0.98
        assert verdict.table[cloth].mean() < 0.01


def test_a_flat_thing_of_another_colour_within_the_noise_of_the_plane_is_open() -> None:
    """Height cannot tell a 1 mm sheet from the table; its colour can. The table in shadow
    (its own tint, darker) stays closed to a mode."""
    frame, _, cloth, box = _scene()
    sheet = np.zeros((H, W), bool)
    sheet[5:25, 80:150] = True
    shadow = np.zeros((H, W), bool)
    shadow[95:115, 20:90] = True
    heights = np.where(sheet, 0.001, 0.0) + np.where(cloth, 0.004, 0.0) + np.where(box, 0.05, 0)
    rgb = frame.rgb.copy()
    rgb[sheet] = BURGUNDY
    rgb[shadow] = (np.asarray(GREY) * 0.6).astype(np.uint8)
    flat = _top_down(heights, rgb)
    verdict = TableModel.fit([flat], 0.0).frame_masks(flat)
    assert verdict.not_actionable[sheet].mean() < 0.05
    assert verdict.not_actionable[shadow].mean() > 0.95 and verdict.table[shadow].mean() > 0.95


def test_every_tone_of_a_checkered_table_is_the_table_and_a_cloth_on_it_is_not() -> None:
    """A two-tone top (franky-sim's blue checker ground): the tone covering less of the
    capture is table too, not a flat thing to poke; a cloth on it stays off the table."""
    frame, table, cloth, box = _scene()
    rows, cols = np.mgrid[0:H, 0:W]
    dark = table & (((rows // 20) + (cols // 20)) % 2 == 1) & (cols < 120)  # ~40 % of it
    rgb = frame.rgb.copy()
    rgb[dark] = (38, 64, 89)
    rgb[table & ~dark] = (102, 140, 178)
    checkered = RGBDFrame(rgb, frame.depth, frame.pose, frame.intrinsics, 0.0)
    model = TableModel.fit([checkered], 0.0)
    assert len(model.tones) == 2
    verdict = model.frame_masks(checkered)
    for tone in (dark, table & ~dark):
        assert verdict.table[tone].mean() > 0.98 and verdict.not_actionable[tone].mean() > 0.98
    assert verdict.table[cloth].mean() < 0.01 and verdict.not_actionable[cloth].mean() < 0.05
    assert not verdict.table[box].any()


def test_a_depth_hole_on_the_table_is_table_and_one_on_an_object_is_not() -> None:
    """The depth camera leaves a hole along every object's edge; where the field renders
    the table top there it is table (the host labels it, no reading settles it), where it
    renders the box or the cloth it is not. Counted as unread surface, the ring drew
    `reach`'s readings to objects' rims."""
    frame = _scene()[0]
    model = TableModel.fit([frame], table_height=0.0)
    verdict = model.frame_masks(frame)
    k = frame.intrinsics
    field_points = back_project(frame.depth, frame.pose, (k.fx, k.fy, k.cx, k.cy))
    # the capture loses a ring round the box, and the cloth's and the box's inner parts
    ring = np.zeros((H, W), bool)
    ring[37:83, 97:143] = True
    ring[40:80, 100:140] = False
    holes = ring.copy()
    holes[50:60, 40:50] = True  # on the cloth
    holes[55:65, 110:120] = True  # on the box
    depth = np.where(holes, 0.0, frame.depth)
    # the field's table sits 12 mm above the nominal plane (a hand-eye error), over the
    # margin: only the view's own table pixels tell where its table is
    shifted = field_points + np.array([0.0, 0.0, 0.012])
    # the caller's valid surface: the surface maps also drop the pixel round each hole
    valid = surface_maps(depth, frame.pose, (k.fx, k.fy, k.cx, k.cy)).valid
    found = hole_table(shifted, valid, frame.rgb, verdict.table & valid, 0.0, model, verdict)
    assert found[ring].all()
    assert found[36, 96:144].all() and found[83, 96:144].all(), "the pixel round the hole"
    assert not found[50:60, 40:50].any(), "a hole on a burgundy cloth 4 mm up is no table"
    assert not found[55:65, 110:120].any(), "a hole on a box 5 cm up is no table"
    assert not found[valid].any(), "valid surface is the table model's to judge"
    # with no table model the height alone tells: the cloth, within the margin, is table
    geometric = hole_table(shifted, valid, frame.rgb, verdict.table & valid, 0.0, None)
    assert geometric[ring].all() and geometric[50:60, 40:50].all()
    assert not geometric[55:65, 110:120].any()
