"""Selection strategies: registry, entropy/random/segment targets, segment propagation."""

from __future__ import annotations

import numpy as np
import pytest

from probefield.feasibility import QueryMask
from probefield.plugin_host.discovery import _add_builtins
from probefield.selection.strategies import (
    EntropyStrategy,
    known_strategies,
    make_strategy,
    propagate,
    segment_keyframe,
)
from probefield_sdk.registry import ModeRegistry

#: A registry holding only the core's own strategies, registered as the host registers them.
BUILTINS = ModeRegistry(strict=True)
_add_builtins(BUILTINS)

RED_BOX = (slice(10, 30), slice(8, 30))
BLUE_BOX = (slice(32, 52), slice(44, 72))


def two_boxes() -> dict[str, np.ndarray]:
    """Grey table at ~1 m with a red and a blue box in front of it."""
    rgb = np.full((60, 80, 3), 128, np.uint8)
    depth = np.tile(np.linspace(0.98, 1.02, 60)[:, None], (1, 80))
    rgb[RED_BOX] = (200, 30, 30)
    depth[RED_BOX] = 0.9
    rgb[BLUE_BOX] = (30, 40, 200)
    depth[BLUE_BOX] = 0.85
    return {"rgb": rgb, "depth": depth}


def test_registry_lists_builtins_and_rejects_unknown_names():
    assert {"entropy", "random", "segment"} <= set(known_strategies(BUILTINS))
    with pytest.raises(ValueError, match="entropy"):
        make_strategy("nope", BUILTINS)


def test_the_builtin_strategies_come_through_the_plugin_hook_like_a_third_partys():
    record = BUILTINS.plugins["probefield"]
    assert record.status == "ok"
    assert {"strategy:entropy", "strategy:random", "strategy:segment"} <= set(record.parts)


def test_entropy_clipping_default_avoids_the_boundary_peak():
    entropy = np.full((20, 20), 0.3)
    entropy[:, 10] = 1.0  # boundary ridge
    entropy[5, 3] = 0.6  # interior uncertainty, below 0.7 of max
    allowed = np.ones_like(entropy, bool)
    rng = np.random.default_rng(0)
    entropy_rule = make_strategy("entropy", BUILTINS)
    assert entropy_rule.choose({"entropy": entropy}, allowed, rng) == (5, 3)


def test_entropy_respects_allowed_and_uses_uncertainty_for_continuous_heads():
    uncertainty = np.zeros((10, 10))
    uncertainty[2, 2] = 0.5
    uncertainty[7, 7] = 0.4
    allowed = np.ones((10, 10), bool)
    allowed[2, 2] = False
    strategy = EntropyStrategy(suppression="gaussian")
    row, col = strategy.choose({"uncertainty": uncertainty}, allowed, np.random.default_rng(0))
    assert allowed[row, col]
    with pytest.raises(ValueError):
        EntropyStrategy(suppression="median")


def test_random_is_seeded_and_stays_in_allowed():
    allowed = np.zeros((30, 30), bool)
    allowed[5:10, 20:25] = True
    strategy = make_strategy("random", BUILTINS)
    picks = [strategy.choose({}, allowed, np.random.default_rng(s)) for s in range(20)]
    assert all(allowed[p] for p in picks)
    assert picks[0] == strategy.choose({}, allowed, np.random.default_rng(0))
    assert strategy.choose({}, np.zeros((3, 3), bool), np.random.default_rng(0)) is None


def test_strategies_never_repeat_with_a_query_mask():
    qm = QueryMask((12, 12))
    rng = np.random.default_rng(1)
    entropy = np.random.default_rng(2).random((12, 12))
    for name in ("entropy", "random"):
        strategy = make_strategy(name, BUILTINS)
        seen = set()
        for _ in range(20):
            pixel = strategy.choose({"entropy": entropy}, qm.allowed, rng)
            assert pixel not in seen
            seen.add(pixel)
            qm.mark(*pixel, "tried")


def test_segment_queries_each_box_once_near_its_centre_and_propagates():
    view = two_boxes()
    strategy = make_strategy("segment", BUILTINS, clusters=3)
    allowed = np.ones((60, 80), bool)
    rng = np.random.default_rng(0)
    picks = []
    while (pixel := strategy.choose(view, allowed, rng)) is not None:
        picks.append(pixel)
        assert len(picks) < 20
    in_red = [p for p in picks if RED_BOX[0].start <= p[0] < RED_BOX[0].stop
              and RED_BOX[1].start <= p[1] < RED_BOX[1].stop]
    in_blue = [p for p in picks if BLUE_BOX[0].start <= p[0] < BLUE_BOX[0].stop
               and BLUE_BOX[1].start <= p[1] < BLUE_BOX[1].stop]
    assert len(in_red) == 1 and len(in_blue) == 1
    # the interior pixel farthest from the boundary: the box centre, to a pixel or two
    assert abs(in_red[0][0] - 19.5) <= 1.5 and abs(in_red[0][1] - 18.5) <= 1.5

    dense = strategy.propagated_map(view, {in_red[0]: 1, in_blue[0]: 2})
    assert np.all(dense[RED_BOX] == 1) and np.all(dense[BLUE_BOX] == 2)
    assert np.all(dense[0:5, :] == -1)


def test_segment_skips_disallowed_pixels_and_forget_reopens_a_segment():
    view = two_boxes()
    strategy = make_strategy("segment", BUILTINS, clusters=3)
    allowed = np.ones((60, 80), bool)
    rng = np.random.default_rng(0)
    first = strategy.choose(view, allowed, rng)
    allowed[first] = False
    strategy.forget(*first)
    again = strategy.choose(view, allowed, rng)
    assert again != first
    seg = strategy.segments
    assert seg[again] == seg[first]  # same segment, next-best interior pixel


def test_segment_keyframe_drops_tiny_segments_and_missing_depth():
    view = two_boxes()
    view["rgb"][0:2, 0:2] = (0, 255, 0)
    view["depth"][0:2, 0:2] = 0.5  # a speck: its own component, too small to keep
    view["depth"][55:, :] = 0.0
    labels = segment_keyframe(view["rgb"], view["depth"], clusters=4, min_area_px=20)
    assert np.all(labels[0:2, 0:2] == -1)
    assert np.all(labels[55:, :] == -1)


def test_propagate_fills_each_segment_and_leaves_unsegmented_alone():
    labels = np.array([[0, 0, 1], [0, -1, 1]])
    dense = propagate(labels, {(0, 0): 5, (1, 1): 7}, fill=-1)
    assert dense.tolist() == [[5, 5, -1], [5, 7, -1]]


class CornerStrategy:
    """Always the allowed pixel nearest the top-left corner (a test plugin's strategy)."""

    def __init__(self, **options):
        self.options = options

    def choose(self, view_maps, allowed, rng):
        rows, cols = np.nonzero(allowed)
        if rows.size == 0:
            return None
        best = int(np.argmin(rows + cols))
        return int(rows[best]), int(cols[best])


def test_a_plugin_can_add_a_strategy_by_name():
    from probefield.selection.strategies import known_strategies, make_strategy
    from probefield_sdk import hookimpl
    from probefield_sdk.registry import ModeRegistry

    class Plugin:
        @hookimpl
        def register_strategies(self, register):
            register("corner-plugin", f"{__name__}:CornerStrategy", "top-left first")

    registry = ModeRegistry(strict=True)
    registry.add_plugin("corner", Plugin())
    assert "corner-plugin" in known_strategies(registry)
    strategy = make_strategy("corner-plugin", registry=registry)
    allowed = np.zeros((5, 5), bool)
    allowed[2:, 3:] = True
    assert strategy.choose({}, allowed, np.random.default_rng(0)) == (2, 3)
    with pytest.raises(ValueError, match=r"known: .*corner-plugin"):
        make_strategy("nope", registry=registry)


def test_segments_read_before_a_resume_are_not_read_again():
    view = two_boxes()
    strategy = make_strategy("segment", BUILTINS, clusters=3)
    allowed = np.ones((60, 80), bool)
    strategy.views_changed(view, [(20, 19), (70, 70)])  # a reading on the red box; one outside
    rng = np.random.default_rng(0)
    picks = []
    while (pixel := strategy.choose(view, allowed, rng)) is not None:
        picks.append(pixel)
    assert picks, "the other segments are still to read"
    assert not any(RED_BOX[0].start <= r < RED_BOX[0].stop and RED_BOX[1].start <= c
                   < RED_BOX[1].stop for r, c in picks)
    assert any(BLUE_BOX[0].start <= r < BLUE_BOX[0].stop and BLUE_BOX[1].start <= c
               < BLUE_BOX[1].stop for r, c in picks)


def test_a_plugin_strategy_named_like_a_built_in_is_the_conflict_not_the_built_in():
    from probefield_sdk import hookimpl

    class Plugin:
        @hookimpl
        def register_strategies(self, register):
            register("entropy", f"{__name__}:CornerStrategy", "my own entropy")

    registry = ModeRegistry()
    _add_builtins(registry)
    registry.add_plugin("squatter", Plugin())
    strategy = make_strategy("entropy", registry)
    assert isinstance(strategy, EntropyStrategy)  # every run keeps the paper's rule
    record = registry.plugins["squatter"]
    assert record.status == "conflict" and "rename" in record.fix
    assert registry.plugins["probefield"].status == "ok"
