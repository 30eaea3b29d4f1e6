"""Regenerate the shipped calibration set from the simulation model.

    python -m probefield_spectro.make_calibration [--out PATH] [--seed N]

Deterministic for a seed, so the committed CSV can be checked by regenerating it. Each
material is read on many swatches, as a lab would calibrate on samples of many colours:
each swatch has its own pigment (a colour drawn uniformly from this module's own seeded
stream, so no swatch is a scene's colour) and finish (`surface_spectra.draw_finish`), read
at a spread of gains (standoff and tilt, bulb ageing). Seeing one material in hundreds of
colours is what teaches the classifier that the visible bands follow the dye and the NIR
shape the material; readings in each material's own colour follow. References are taken
at the nominal gain.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from probefield_spectro.calibration_data import shipped_csv, write_calibration_csv
from probefield_spectro.materials import DARK_REFERENCE, MATERIALS, WHITE_REFERENCE
from probefield_spectro.simulate import bulb_signal, noisy_counts, simulate_reading
from probefield_spectro.surface_spectra import draw_finish, object_reflectance

SEED = 20221130
#: One reading per swatch. More swatches, better on colours never seen: on 40 held-out
#: random colours per material, 20 swatches gave 61 %, 80 gave 87 %, 300 gave 94 %
#: (swatches alone; docs/simulation.md).
READINGS_PER_MATERIAL = 300
READINGS_PER_REFERENCE = 10
#: Gains the swatches are read at (1: a flat top filling the spot at the nominal standoff).
#: The honest simulator's readings in the loop deliver far less than the nominal gain as
#: often as not: the 4 cm spot at 5.5 cm overhangs small and curved tops (the table under
#: them is 5-10 cm further and reads dim), and standoff and tilt follow the map's estimate
#: of the surface. Over the generated material and laundry families (seeds 0-9, interior
#: readings, per material and strategy) the delivered gain had a median of 0.74-0.99, a 5th
#: percentile of 0.39-0.73 and a 95th of 0.94-1.39. Calibrated at 0.8-1.2 only, the
#: classifier took every dim reading of a neutral material for the grey table (wood, metal
#: and ceramic read as table 65 times in 300 readings; docs/simulation.md).
GAIN_RANGE = (0.4, 1.25)
#: Readings of each material in its own colour (pigment factor 1) besides the swatches:
#: the typical sample, which alone the swatches teach too little (white ceramic and cotton
#: then read as each other or as table).
BASE_READINGS = 60
#: Display colours swatches are drawn from (per channel).
COLOUR_RANGE = (0.05, 0.95)


def swatch_reflectance(material: str, rng: np.random.Generator) -> np.ndarray:
    """(18,) reflectance of a new swatch of `material`: its own colour and finish."""
    return object_reflectance(material, rng.uniform(*COLOUR_RANGE, 3), draw_finish(rng))


def swatch_reading(material: str, rng: np.random.Generator) -> np.ndarray:
    """One reading of a new swatch of `material`, at a gain from the spread."""
    rho = swatch_reflectance(material, rng)
    return noisy_counts(bulb_signal(rho, rng.uniform(*GAIN_RANGE)), rng)


def calibration_rows(
    seed: int = SEED,
    per_material: int = READINGS_PER_MATERIAL,
    per_reference: int = READINGS_PER_REFERENCE,
    materials: Sequence[str] = MATERIALS,
) -> Iterator[tuple[str, np.ndarray]]:
    """(material, counts) rows: references first, then every material in class order."""
    rng = np.random.default_rng(seed)
    for reference in (DARK_REFERENCE, WHITE_REFERENCE):
        for _ in range(per_reference):
            yield reference, simulate_reading(reference, rng, gain=1.0)
    for material in materials:
        for _ in range(per_material):
            yield material, swatch_reading(material, rng)
        for _ in range(BASE_READINGS):
            yield material, simulate_reading(material, rng, gain=rng.uniform(*GAIN_RANGE))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m probefield_spectro.make_calibration", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", type=Path, default=shipped_csv(), help="CSV to write")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--per-material", type=int, default=READINGS_PER_MATERIAL)
    args = parser.parse_args(argv)
    path = write_calibration_csv(
        args.out, calibration_rows(seed=args.seed, per_material=args.per_material)
    )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
