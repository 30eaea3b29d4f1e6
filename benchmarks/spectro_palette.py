"""How often the shipped spectro classifier names a flat swatch right, per material and
per colour the scene generator paints that material (issue 19's reading accuracy).

A reading in the loop is the mean of `readings` (5) spectra of one spot; here each trial
is a new swatch of the material in one palette colour (its finish drawn as the honest
simulator draws an object's), read that many times at one gain drawn over 0.6-1.05 (the
middle of what the loop's spots deliver, `make_calibration.GAIN_RANGE`), the spectra
averaged, then classified. No spot mixing, no tilt: what is left is the classifier against
pigment, finish and noise alone. Where a material is confused whatever its colour, the
confusion is in the materials' curves, not in the scenes' colours.

    python benchmarks/spectro_palette.py [--trials 300] [--materials cotton,wool,synthetic]
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from probefield.scenes.generated.palettes import MATERIAL_COLOURS
from probefield_spectro.calibration_data import shipped_csv
from probefield_spectro.classifier import model_for_csv
from probefield_spectro.simulate import bulb_signal, noisy_counts
from probefield_spectro.surface_spectra import draw_finish, object_reflectance

GAINS = (0.6, 1.05)
READINGS = 5


def hex_rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[i:i + 2], 16) / 255.0 for i in (1, 3, 5)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--materials", default=",".join(MATERIAL_COLOURS))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = model_for_csv(shipped_csv())
    rng = np.random.default_rng(args.seed)
    for material in args.materials.split(","):
        right = total = 0
        for colour in MATERIAL_COLOURS[material]:
            means = []
            for _ in range(args.trials):
                rho = object_reflectance(material, hex_rgb(colour), draw_finish(rng))
                signal = bulb_signal(rho, rng.uniform(*GAINS))
                means.append(np.mean([noisy_counts(signal, rng) for _ in range(READINGS)],
                                     axis=0))
            names = [model.classes[i] for i in model.probabilities(np.array(means)).argmax(1)]
            hits = sum(name == material for name in names)
            right, total = right + hits, total + len(names)
            wrong = Counter(name for name in names if name != material).most_common(2)
            print(f"{material:<10} {colour}  right {hits / len(names):.3f}  "
                  f"wrong as {', '.join(f'{n} {c}' for n, c in wrong) or '-'}")
        print(f"{material:<10} all colours  right {right / total:.3f} of {total}")


if __name__ == "__main__":
    main()
