"""An interacting-multiple-model predictor: constant velocity, a manoeuvring constant
velocity and a coordinated turn, mixed by their likelihoods image by image, without being
told the motion (the thesis's ch. V asks for a scheme that trusts the model with the
smallest recent error; the IMM does it with each model's own noise).

filterpy's ``IMMEstimator`` mixes three of its ``UnscentedKalmanFilter`` models on one
state [x, vx, y, vy, w] (full-frame px, px/s, rad/s): constant velocity holds w (no
process noise on it) with a small white acceleration; the manoeuvre model is the same
line with a large one; the coordinated turn turns the velocity by w dt each step and lets
w wander.  The manoeuvre model is the textbook third model of a tracking IMM, and here it
has a measured job: a few looks in a hundred bend by a px or two within the look (a held
motor's drift taken up through its gear's backlash, and the CAMAC's correction), which
without it only the turn could explain, and a turn carried 9 s ahead turns a bend of 2 px
into a miss of 100 or more.
filterpy rather than Stone Soup: the IMM takes any filter with ``predict`` and ``update``,
so the motion models stay plain functions here, where Stone Soup's needs its own state,
detection and model types around every image; filterpy is a small pure NumPy package
with a stable API.  The measurement noise is the look's frame-to-frame part
(``gls.fast_variance`` of the measured second moments; white ``sigma_px`` without them):
the part common to a look moves every image alike, so it tells no model from another and
is no innovation's business.
"""

from __future__ import annotations

import copy

import numpy as np

from .gls import fast_variance
from .base import _check, Predictor


def fx_cv(x: np.ndarray, dt: float) -> np.ndarray:
    """Constant velocity over ``dt`` s (w carried, unused)."""
    px, vx, py, vy, w = x
    return np.array([px + vx * dt, vx, py + vy * dt, vy, w])


def fx_ct(x: np.ndarray, dt: float) -> np.ndarray:
    """A coordinated turn at rate w over ``dt`` s: the velocity turns by w dt (the straight
    line's limit below 1e-9 rad)."""
    px, vx, py, vy, w = x
    a = w * dt
    if abs(a) < 1e-9:
        return fx_cv(x, dt)
    s, c = np.sin(a), np.cos(a)
    return np.array([px + (vx * s - vy * (1.0 - c)) / w, vx * c - vy * s,
                     py + (vx * (1.0 - c) + vy * s) / w, vx * s + vy * c, w])


def _hx(x: np.ndarray) -> np.ndarray:
    return np.array([x[0], x[2]])


#: The IMM's models: name and motion (``_q`` gives each its noise by name).
MODELS = (("cv", fx_cv), ("manoeuvre", fx_cv), ("turn", fx_ct))


class IMMPredictor(Predictor):
    """CV + manoeuvring CV + coordinated turn, mixed (filterpy's IMM).  ``sigma_px``: the
    centres' white noise per axis when ``noise`` (the look's measured (Sx, Sy)) is not
    given; ``accel_std``: the line's and the turn's white acceleration, px/s^2;
    ``manoeuvre_std``: the manoeuvre model's, px/s^2; ``turn_std``: the turn rate's random
    walk, rad/s per sqrt(s); ``switch``: the probability per image of changing model
    (shared equally by the other two); ``start_cv`` and ``start_turn``: the line's and the
    turn's prior probabilities (the manoeuvre's is the rest); ``turn_prior_std``: the turn
    rate's prior standard deviation, rad/s.  ``mu``: the models' probabilities after the
    last image, in ``MODELS`` order (cv, manoeuvre, turn)."""

    name = "imm"

    def __init__(self, sigma_px: float = 1.0, noise=None, accel_std: float = 0.5, turn_std: float = 0.01,
                 switch: float = 0.01, start_cv: float = 0.88, turn_prior_std: float = 0.1,
                 manoeuvre_std: float = 10.0, start_turn: float = 0.02):
        self.sigma, self.noise = float(sigma_px), noise
        self.accel, self.turn, self.turn0 = float(accel_std), float(turn_std), float(turn_prior_std)
        self.manoeuvre = float(manoeuvre_std)
        self.switch = float(switch)
        self.start = (float(start_cv), 1.0 - float(start_cv) - float(start_turn), float(start_turn))
        if min(self.start) <= 0:
            raise ValueError(f"start_cv and start_turn must leave the manoeuvre a prior > 0, not {self.start}")

    def _q(self, dt: float, model: str) -> np.ndarray:
        """White acceleration on each axis' (position, velocity) and, turning, a random walk in w."""
        a = self.manoeuvre if model == "manoeuvre" else self.accel
        q = a ** 2 * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
        Q = np.zeros((5, 5))
        Q[0:2, 0:2] = q
        Q[2:4, 2:4] = q
        Q[4, 4] = self.turn ** 2 * dt if model == "turn" else 0.0
        return Q

    def fit(self, t, z):
        from filterpy.kalman import IMMEstimator, MerweScaledSigmaPoints, UnscentedKalmanFilter

        t, z = _check(t, z, 2, self.name)
        if self.noise is None:
            r = np.array([self.sigma ** 2, self.sigma ** 2])
        else:
            r = np.array([max(fast_variance(S), 1e-6) for S in self.noise])
        dt0 = t[1] - t[0]
        v0 = (z[1] - z[0]) / dt0
        x0 = np.array([z[0, 0], v0[0], z[0, 1], v0[1], 0.0])
        P0 = np.diag([r[0], 2 * r[0] / dt0 ** 2, r[1], 2 * r[1] / dt0 ** 2, self.turn0 ** 2])
        self.filters = []
        for model, fx in MODELS:
            pts = MerweScaledSigmaPoints(5, alpha=0.3, beta=2.0, kappa=0.0)
            f = UnscentedKalmanFilter(5, 2, dt0, _hx, fx, pts)
            f.x, f.P = x0.copy(), P0.copy()
            f.R = np.diag(r)
            f.Q = self._q(dt0, model)
            self.filters.append((f, model))
        n = len(MODELS)
        M = np.full((n, n), self.switch / (n - 1))
        np.fill_diagonal(M, 1.0 - self.switch)
        self.imm = IMMEstimator([f for f, _ in self.filters], np.array(self.start), M)
        for k in range(1, len(t)):
            dt = t[k] - t[k - 1]
            for f, model in self.filters:
                f._dt, f.Q = dt, self._q(dt, model)
            self.imm.predict()
            self.imm.update(z[k])
        self.t_last = t[-1]
        self.mu = self.imm.mu.copy()
        return self

    def predict(self, t_query):
        """Each model's state run ``T`` ahead with its own motion (its covariance by the
        unscented transform), mixed by the models' probabilities after the last image."""
        T = max(0.0, t_query - self.t_last)
        means, covs = [], []
        for f, model in self.filters:
            g = copy.deepcopy(f)
            if T > 0:
                g.Q = self._q(T, model)
                g.predict(dt=T)
            means.append(_hx(g.x))
            covs.append(g.P[np.ix_([0, 2], [0, 2])])
        mu = self.mu
        xy = sum(m * w for m, w in zip(means, mu))
        cov = sum(w * (C + np.outer(m - xy, m - xy)) for m, C, w in zip(means, covs, mu))
        return np.asarray(xy, dtype=float), np.asarray(cov, dtype=float)
