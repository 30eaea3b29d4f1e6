"""`reach` takes the reading that settles the most uncertain surface, and among near-equal
candidates the one nearest the tool; `entropy` takes the single most uncertain pixel."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.selection.reach import ReachStrategy
from probefield.selection.strategies import EntropyStrategy

H, W = 60, 80


def table_view() -> dict[str, np.ndarray]:
    """A grey table 0.5 m wide seen from above; entropy 0 on it."""
    rows, cols = np.mgrid[0:H, 0:W]
    points = np.stack([cols / W * 0.5, rows / H * 0.4, np.zeros((H, W))], axis=-1)
    return {"entropy": np.zeros((H, W)), "rgb": np.full((H, W, 3), 90, np.uint8),
            "depth": np.full((H, W), 0.6), "points": points}


def put_object(maps: dict, rows: slice, cols: slice, entropy: float, colour) -> None:
    maps["entropy"][rows, cols] = entropy
    maps["rgb"][rows, cols] = colour
    maps["points"][rows, cols, 2] = 0.05


def centre(rows: slice, cols: slice) -> tuple[float, float]:
    return (rows.start + rows.stop) / 2, (cols.start + cols.stop) / 2


def inside(pixel, rows: slice, cols: slice) -> bool:
    return rows.start <= pixel[0] < rows.stop and cols.start <= pixel[1] < cols.stop


def test_a_large_uncertain_object_beats_a_slightly_more_uncertain_small_one():
    maps = table_view()
    big, small = (slice(5, 45), slice(5, 40)), (slice(20, 30), slice(60, 70))
    put_object(maps, *big, 0.8, (200, 40, 40))
    put_object(maps, *small, 0.9, (40, 40, 200))
    allowed = np.ones((H, W), bool)
    rng = np.random.default_rng(0)
    plain = EntropyStrategy(suppression="erode").choose(maps, allowed, rng)
    assert inside(plain, *small)
    chosen = ReachStrategy(suppression="erode").choose(maps, allowed, rng)
    assert inside(chosen, *big)


def test_among_near_equal_objects_the_one_nearest_the_tool_goes_first():
    maps = table_view()
    left, right = (slice(10, 40), slice(5, 30)), (slice(10, 40), slice(50, 75))
    put_object(maps, *left, 0.8, (200, 40, 40))
    put_object(maps, *right, 0.8, (200, 40, 40))
    allowed = np.ones((H, W), bool)
    for side, other in ((left, right), (right, left)):
        r, c = centre(*side)
        tool = maps["points"][int(r), int(c)] + [0.0, 0.0, 0.2]
        chosen = ReachStrategy(suppression="erode").choose(
            {**maps, "tool_point": tool}, allowed, np.random.default_rng(0))
        assert inside(chosen, *side) and not inside(chosen, *other)


def test_travel_never_outweighs_a_clearly_better_reading():
    maps = table_view()
    far, near = (slice(5, 45), slice(45, 78)), (slice(20, 26), slice(2, 8))
    put_object(maps, *far, 0.8, (200, 40, 40))
    put_object(maps, *near, 0.8, (40, 40, 200))
    tool = maps["points"][23, 5] + [0.0, 0.0, 0.2]
    chosen = ReachStrategy(suppression="erode").choose(
        {**maps, "tool_point": tool}, np.ones((H, W), bool), np.random.default_rng(0))
    assert inside(chosen, *far)


def test_only_allowed_pixels_are_chosen_and_none_when_nothing_is():
    maps = table_view()
    put_object(maps, slice(5, 45), slice(5, 40), 0.8, (200, 40, 40))
    allowed = np.zeros((H, W), bool)
    allowed[50:55, 60:70] = True
    strategy = ReachStrategy(suppression="none")
    chosen = strategy.choose(maps, allowed, np.random.default_rng(0))
    assert allowed[chosen]
    assert strategy.choose(maps, np.zeros((H, W), bool), np.random.default_rng(0)) is None


def test_bad_options_are_refused_by_name():
    with pytest.raises(ValueError, match="length_m"):
        ReachStrategy(length_m=0)
    with pytest.raises(ValueError, match="travel_tie"):
        ReachStrategy(travel_tie=1.5)


def test_a_surface_already_read_does_not_draw_the_reading_back():
    """The map may stay unsure beside a reading (an ambiguous spectrum); reading there
    again would repeat it, so the next reading goes to surface no reading has reached."""
    maps = table_view()
    read, unread = (slice(15, 35), slice(10, 30)), (slice(15, 35), slice(50, 70))
    put_object(maps, *read, 0.8, (200, 40, 40))
    put_object(maps, *unread, 0.6, (40, 40, 200))
    allowed = np.ones((H, W), bool)
    rng = np.random.default_rng(0)
    assert inside(ReachStrategy(suppression="erode").choose(maps, allowed, rng), *read)
    r, c = centre(*read)
    measured = maps["points"][[int(r)], [int(c)]]
    chosen = ReachStrategy(suppression="erode").choose({**maps, "measured": measured},
                                                       allowed, rng)
    assert inside(chosen, *unread)


def test_the_table_adds_no_uncertain_mass():
    """The host labels the table, so its score (the coverage term far from every reading,
    about 0.5) is no surface a reading settles: a cloth that looks like the table must not
    win on the table's score, only on its own."""
    maps = table_view()
    maps["entropy"][:] = 0.5
    table = np.ones((H, W), bool)
    like_table, red = (slice(10, 30), slice(5, 25)), (slice(8, 34), slice(45, 72))
    for rows, cols in (like_table, red):
        put_object(maps, rows, cols, 0.8, (90, 90, 90) if cols is like_table[1] else
                   (200, 40, 40))
        maps["points"][rows, cols, 2] = 0.003  # cloths: flat on the table
        table[rows, cols] = False
    allowed = ~table
    rng = np.random.default_rng(0)
    assert inside(ReachStrategy(suppression="erode").choose(maps, allowed, rng), *like_table)
    chosen = ReachStrategy(suppression="erode").choose({**maps, "table": table}, allowed, rng)
    assert inside(chosen, *red)


def test_a_metal_object_the_depth_camera_misses_still_counts_its_surface():
    """A specular sphere is mostly a depth hole in the capture: the arm can act only on
    the few pixels with depth, but a reading there settles the whole sphere the field
    renders (and the map is scored on). Counted from the capture's depth alone its mass
    was nil, and a confidently mapped box next to it drew every reading (gen:material:9:
    22 of 30 readings on the cardboard, the metal sphere never read)."""
    maps = table_view()
    maps["entropy"][:] = 0.5  # the coverage term on the table and the unread sphere
    table = np.ones((H, W), bool)
    box, sphere = (slice(5, 50), slice(5, 45)), (slice(20, 34), slice(58, 72))
    put_object(maps, *box, 0.08, (150, 110, 70))
    put_object(maps, *sphere, 0.5, (180, 180, 185))
    for rows, cols in (box, sphere):
        table[rows, cols] = False
    field_points = maps["points"].copy()
    maps["points"][sphere] = np.nan  # a hole but for a few lone pixels of depth
    for r, c in ((25, 63), (27, 65), (29, 67)):
        maps["points"][r, c] = field_points[r, c]
    allowed = ~table & np.isfinite(maps["points"]).all(-1)
    rng = np.random.default_rng(0)
    seen = {**maps, "table": table}
    assert inside(ReachStrategy(suppression="erode").choose(seen, allowed, rng), *box)
    chosen = ReachStrategy(suppression="erode").choose(
        {**seen, "field_points": field_points}, allowed, rng)
    assert inside(chosen, *sphere) and allowed[chosen]


def test_a_lone_pixel_of_depth_in_a_hole_is_scored_on_its_surface():
    """The mass is evaluated on a coarse grid and filled from each cell's corner; a pixel
    with depth whose corner is a hole must still get the mass of the surface it is on."""
    maps = table_view()
    sphere = (slice(20, 34), slice(58, 72))
    put_object(maps, *sphere, 0.5, (180, 180, 185))
    field_points = maps["points"].copy()
    maps["points"][sphere] = np.nan
    maps["points"][27, 65] = field_points[27, 65]  # (26, 64), its cell's corner, is a hole
    score = ReachStrategy(suppression="none").scores({**maps, "field_points": field_points})
    assert score[27, 65] > 0
