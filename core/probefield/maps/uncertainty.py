"""How unsure a map is at a pixel: the one softmax-entropy function every map uses."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def normalised_entropy(probabilities: NDArray, classes: NDArray | int | None = None
                       ) -> NDArray[np.float64]:
    """Per-pixel entropy of class probabilities (..., C), eq. 1 of the paper, divided by
    log of the number of classes still possible (`classes`, per pixel or one number;
    default C): 0 certain, 1 uniform over them."""
    p = np.clip(np.asarray(probabilities, dtype=float), 1e-12, 1.0)
    h = -(p * np.log(p)).sum(-1)
    return h / np.log(p.shape[-1] if classes is None else classes)
