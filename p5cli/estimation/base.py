"""What every predictor is: ``fit`` a look's centres at their times, then ``predict`` a
time; and the checks every ``fit`` makes of its input (full-frame px, seconds)."""

from __future__ import annotations

import numpy as np


class Predictor:
    """``fit(t, z)``: the look's image times (s, N) and centres (full-frame px, (N, 2));
    ``predict(t)``: the position at time ``t`` and the model's own covariance of it;
    ``choice``: after ``fit``, the model a predictor that chooses one took (None for the rest)."""

    name = "?"
    choice: str | None = None

    def fit(self, t, z) -> "Predictor":
        raise NotImplementedError

    def predict(self, t_query: float) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


def _check(t, z, n_min: int, name: str):
    """(t, z) as float arrays, or a ValueError saying what is wrong with them: shapes, too
    few images for predictor ``name``, a non-finite value, times that do not increase."""
    t = np.asarray(t, dtype=float).reshape(-1)
    z = np.asarray(z, dtype=float)
    if z.shape != (len(t), 2):
        raise ValueError(f"{name}: z must be (N, 2) centres for N times, got {z.shape} for {len(t)} times")
    if len(t) < n_min:
        raise ValueError(f"{name}: needs at least {n_min} images, got {len(t)}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(z))):
        raise ValueError(f"{name}: times and centres must be finite")
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"{name}: image times must increase strictly")
    return t, z
