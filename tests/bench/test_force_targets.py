"""The force checks over seeds: every seed must pass, and every seed shows in the tables."""

from __future__ import annotations

from probefield.bench.summary import force_markdown, targets


def _box(seed: int, error: float) -> dict:
    bins = [{"y_m": y, "rendered_n": 4.0, "model_n": 4.0 / (1 + error),
             "relative_error": error} for y in (-0.12, 0.0, 0.12)]
    return {"seed": seed, "bins": bins, "mean_relative_error": error, "bins_scored": 3,
            "pushes": [{"y_m": -0.1, "measured_n": 3.1, "model_n": 3.0}]}


def _cylinders(seed: int, error: float) -> list[dict]:
    return [{"seed": seed, "object": "cylinder-500g", "mass_kg": 0.5, "measured_n": 1.0,
             "expected_n": 1.0 / (1 + error), "relative_error": error}]


def _verdicts(force: dict) -> dict[str, tuple]:
    return {name: (passed, figure) for name, passed, figure in targets([], force, None)}


def test_the_heavy_box_must_pass_on_every_seed_not_on_average():
    force = {"cylinders": _cylinders(0, 0.01) + _cylinders(1, 0.02),
             "heavy_box": [_box(0, 0.05), _box(1, 0.06), _box(2, 0.21)]}  # mean 10.7 %
    passed, figure = _verdicts(force)["heavy-box profile within 15% of the model on every seed"]
    assert passed is False
    assert "5.0% / 6.0% / 21.0%" in figure and "seeds 0, 1, 2" in figure
    force["heavy_box"][2] = _box(2, 0.14)
    assert _verdicts(force)["heavy-box profile within 15% of the model on every seed"][0]


def test_the_cylinders_are_judged_on_their_worst_seed():
    force = {"cylinders": _cylinders(0, 0.01) + _cylinders(1, 0.12), "heavy_box": []}
    passed, figure = _verdicts(force)["cylinders within 10% of mu m g"]
    assert passed is False and "12.0% over 2 seeds" in figure


def test_the_force_tables_show_every_seed():
    text = force_markdown({"cylinders": _cylinders(0, 0.01) + _cylinders(1, 0.02),
                           "heavy_box": [_box(0, 0.05), _box(3, 0.21)]})
    assert "| cylinder-500g | 1 |" in text
    assert "seed 0 N | seed 3 N" in text
    assert "| 3 | -0.100 (3.10 / 3.00) | 21.0% |" in text


def test_a_bench_from_before_seeds_still_renders():
    old = _box(0, 0.103)
    del old["seed"]
    force = {"cylinders": _cylinders(0, 0.01), "heavy_box": old}
    assert "10.3%" in force_markdown(force)
    assert _verdicts(force)["heavy-box profile within 15% of the model on every seed"][0]


def test_a_cylinder_that_was_not_measured_fails_the_target_and_says_why():
    missing = {"seed": 2, "object": "cylinder-1500g", "mass_kg": 1.5, "expected_n": 3.0,
               "measured_n": None, "relative_error": None, "error": "no IK solution"}
    force = {"cylinders": _cylinders(0, 0.01) + [missing], "heavy_box": []}
    passed, figure = _verdicts(force)["cylinders within 10% of mu m g"]
    assert passed is False and "1 not measured" in figure
    assert "not measured: no IK solution" in force_markdown(force)
