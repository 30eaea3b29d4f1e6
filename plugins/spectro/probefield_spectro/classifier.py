"""The material classifier: reference correction, shape and NIR level, scaling, RBF SVM.

Reference correction turns counts into reflectance estimates ((x - dark) / (white - dark));
L2 normalisation then removes the overall gain, so the SVM sees spectral *shape*; the
steps of the log reflectance from band to band are a second view of that shape, one that
neither gain nor dye moves much (a gain is a constant in log and cancels; a dye is a
smooth factor across the visible, so it shifts each step a little, while the material's
own features, a brightener's bump or aluminium's dip, are sharp steps); and one more
feature keeps the log of the mean NIR reflectance. That level is known only to within the
spot's geometry (the calibration's spread of gains teaches how far); without it the
neutral materials (metal, the grey table, ceramic, cotton), whose visible bands follow
their dye, differ only by the few percent of their NIR shape. The log steps took the
held-out swatches from 93.9 % to 95.3 % and the generated families' recorded readings away
from boundaries from 91-93 % to 97-99 % (material) and 61-68 % to 90-96 % (laundry;
docs/simulation.md). Probabilities come from `CalibratedClassifierCV` (sigmoid), not
`SVC(probability=True)`, which scikit-learn 1.9 deprecates.

Training is deterministic (fixed folds, no shuffling) and takes a few seconds for the
shipped set (3,240 readings: about 5 s on 2 busy cores), so models are trained on first use
and kept in memory per CSV hash; a disk copy under the user cache directory is optional.
"""

from __future__ import annotations

import logging
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sklearn
from numpy.typing import NDArray
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.calibration import CalibratedClassifierCV
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from probefield_spectro.bands import N_BANDS
from probefield_spectro.calibration_data import CalibrationSet, read_calibration_csv

log = logging.getLogger(__name__)

MODEL_FORMAT = 3
#: Folds of the probability calibration inside one fit.
CALIBRATION_FOLDS = 3
SVM_C = 10.0


class ReferenceCorrection(TransformerMixin, BaseEstimator):
    """(counts - dark) / (white - dark): counts to reflectance, per channel.

    The references are parameters, not learned from the training readings, so the same
    transformer applies to a reading taken on any day the references were re-taken.
    """

    def __init__(self, dark: NDArray[np.floating] | None = None,
                 white: NDArray[np.floating] | None = None) -> None:
        self.dark = dark
        self.white = white

    def fit(self, X: NDArray[np.floating], y: Any = None) -> ReferenceCorrection:
        if self.dark is None or self.white is None:
            raise ValueError("ReferenceCorrection needs dark and white references")
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X: NDArray[np.floating]) -> NDArray[np.float64]:
        dark = np.asarray(self.dark, dtype=float)
        span = np.maximum(np.asarray(self.white, dtype=float) - dark, 1e-9)
        return (np.asarray(X, dtype=float) - dark) / span


#: Bands whose mean level is the classifier's extra feature (730-940 nm: past the dyes).
NIR_FROM = 12


#: Floor of the reflectance before its log: a band read at the dark level is no signal.
LOG_FLOOR = 1e-3


class ShapeAndLevel(TransformerMixin, BaseEstimator):
    """(N, 18) reflectance to (N, 36): the L2-normalised spectrum, the 17 steps of its log
    from band to band, and the log mean NIR level."""

    def fit(self, X: NDArray[np.floating], y: Any = None) -> ShapeAndLevel:
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X: NDArray[np.floating]) -> NDArray[np.float64]:
        X = np.asarray(X, dtype=float)
        shape = X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-9)
        steps = np.diff(np.log(np.maximum(X, LOG_FLOOR)), axis=1)
        level = np.log(np.maximum(X[:, NIR_FROM:].mean(axis=1, keepdims=True), 1e-4))
        return np.hstack([shape, steps, level])


def build_pipeline(dark: NDArray[np.floating], white: NDArray[np.floating]) -> Pipeline:
    """An unfitted classifier for readings taken with these references."""
    svm = SVC(kernel="rbf", C=SVM_C, gamma="scale")
    return Pipeline([
        ("reference", ReferenceCorrection(dark=np.asarray(dark), white=np.asarray(white))),
        ("shape_level", ShapeAndLevel()),
        ("scale", StandardScaler()),
        ("svm", CalibratedClassifierCV(svm, method="sigmoid", cv=CALIBRATION_FOLDS)),
    ])


@dataclass
class MaterialModel:
    """A fitted pipeline and what it was fitted on, as saved to and loaded from disk."""

    pipeline: Pipeline
    classes: tuple[str, ...]
    source: str
    csv_sha256: str
    sklearn_version: str = sklearn.__version__
    format: int = MODEL_FORMAT
    class_counts: dict[str, int] = field(default_factory=dict)

    def probabilities(self, counts: NDArray[np.floating]) -> NDArray[np.float64]:
        """(N, n_classes) calibrated probabilities for (N, 18) readings, `classes` order."""
        counts = np.atleast_2d(np.asarray(counts, dtype=float))
        if counts.shape[1] != N_BANDS:
            raise ValueError(f"readings have {counts.shape[1]} channels, expected {N_BANDS}")
        return self.pipeline.predict_proba(counts)

    def predict(self, counts: NDArray[np.floating]) -> list[str]:
        """Material names for (N, 18) readings."""
        best = np.argmax(self.probabilities(counts), axis=1)
        return [self.classes[i] for i in best]


def fit_model(data: CalibrationSet) -> MaterialModel:
    pipeline = build_pipeline(data.dark, data.white)
    pipeline.fit(data.counts, np.array(data.materials))
    classes = tuple(str(c) for c in pipeline.classes_)
    log.info("spectro: trained on %d readings of %d materials from %s",
             len(data.materials), len(classes), data.source)
    return MaterialModel(pipeline, classes, data.source, data.sha256,
                         class_counts=data.class_counts())


def save_model(model: MaterialModel, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as handle:
        pickle.dump(model, handle, protocol=pickle.HIGHEST_PROTOCOL)
    return path


def load_model(path: str | Path) -> MaterialModel:
    """Load a model saved by `save_model`. Unpickling runs code: load only your own files."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            model = pickle.load(handle)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
        raise ValueError(
            f"{path}: not a readable spectro model ({type(exc).__name__}: {exc}); "
            "re-create it with `python -m probefield_spectro calibrate READINGS.csv --out "
            f"{path}`"
        ) from exc
    if not isinstance(model, MaterialModel) or model.format != MODEL_FORMAT:
        raise ValueError(
            f"{path}: not a spectro model of format {MODEL_FORMAT}; re-create it with "
            "`python -m probefield_spectro calibrate`"
        )
    if model.sklearn_version != sklearn.__version__:
        log.warning("spectro: %s was saved with scikit-learn %s, running %s; recalibrate if "
                    "labels look wrong", path, model.sklearn_version, sklearn.__version__)
    return model


def user_cache_dir() -> Path:
    """$XDG_CACHE_HOME/probefield/spectro, or ~/.cache/probefield/spectro."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(base) / "probefield" / "spectro"


_MEMORY: dict[str, MaterialModel] = {}


def model_for_csv(path: str | Path, *, disk_cache: bool = False) -> MaterialModel:
    """The model trained on `path`, trained once per CSV content and process."""
    data = read_calibration_csv(path)
    key = f"{data.sha256}-sklearn{sklearn.__version__}-f{MODEL_FORMAT}"
    if key in _MEMORY:
        return _MEMORY[key]
    cached = user_cache_dir() / f"model-{key}.pkl"
    model: MaterialModel | None = None
    if disk_cache and cached.is_file():
        try:
            model = load_model(cached)
        except ValueError as exc:
            log.warning("spectro: ignoring unreadable cached model: %s", exc)
    if model is None:
        model = fit_model(data)
        if disk_cache:
            try:
                save_model(model, cached)
            except OSError as exc:
                log.warning("spectro: could not cache the model at %s: %s", cached, exc)
    _MEMORY[key] = model
    return model
