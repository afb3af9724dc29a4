"""Predictors of the disk's future image position, behind one interface (the
thesis's ch. V asks for curvilinear estimators and a scheme that trusts the model with
the smallest recent error).

    p = make_predictor("cv", sigma_px=0.9).fit(t_s, z_px)   # t (N,), z (N, 2)
    xy, cov = p.predict(t_query_s)                           # (2,), (2, 2) px^2

Units: seconds and full-frame px (the listing's camera coordinates).  ``fit`` takes the
images' real exposure times; the thesis's estimator alone uses its nominal dT, as the
PDP-11 program did.  ``cov`` is the model's own variance of its prediction (NaN for the
thesis's estimator, which has no noise model).
"""

from __future__ import annotations

import math

import numpy as np

from .kalman import GeneralKalman
from .thesis import thesis_predict

PREDICTORS = ("thesis", "thesis-text", "cv", "ca", "circle", "select")


class Predictor:
    name = "?"

    def fit(self, t, z) -> "Predictor":
        raise NotImplementedError

    def predict(self, t_query: float) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


def _check(t, z, n_min: int, name: str):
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


class ThesisPredictor(Predictor):
    """The three-image estimator (``thesis.thesis_predict``) with the nominal dT."""

    def __init__(self, variant: str = "listing", dt_s: float = 0.25):
        self.variant, self.dt = variant, float(dt_s)
        self.name = "thesis" if variant == "listing" else "thesis-text"

    def fit(self, t, z):
        t, z = _check(t, z, 3, self.name)
        if len(t) != 3:
            raise ValueError(f"{self.name}: the thesis's estimator takes exactly 3 images, got {len(t)}")
        self.t3, self.z = t[-1], z
        return self

    def predict(self, t_query):
        xy = thesis_predict(self.z, self.dt, max(0.0, t_query - self.t3), variant=self.variant)
        return xy, np.full((2, 2), np.nan)


class _KalmanPerAxis(Predictor):
    """A Table 4.3 filter per image axis with a polynomial motion model, run over the
    images at their real times from a diffuse prior, then predicted ahead."""

    order = 1

    def __init__(self, sigma_px: float = 1.0, noise: float = 0.0):
        self.sigma, self.q = float(sigma_px), float(noise)

    def _model(self, dt: float):
        if self.order == 1:
            Phi = np.array([[1.0, dt], [0.0, 1.0]])
            Gamma = np.array([[dt * dt / 2], [dt]])
        else:
            Phi = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
            Gamma = np.array([[dt ** 3 / 6], [dt * dt / 2], [dt]])
        return Phi, Gamma

    def fit(self, t, z):
        t, z = _check(t, z, self.order + 1, self.name)
        n = self.order + 1
        H = np.zeros((1, n))
        H[0, 0] = 1.0
        self.filters = []
        for axis in range(2):
            Phi, Gamma = self._model(0.0)
            kf = GeneralKalman(Phi, H, np.r_[z[0, axis], np.zeros(n - 1)], np.diag([self.sigma ** 2] + [1e10] * (n - 1)),
                               Gamma=Gamma, Vw=[[self.q ** 2]], Vv=[[self.sigma ** 2]])
            for k in range(1, len(t)):
                kf.Phi, kf.Gamma = self._model(t[k] - t[k - 1])
                kf.predict()
                kf.update([z[k, axis]])
            self.filters.append(kf)
        self.t_last = t[-1]
        return self

    def predict(self, t_query):
        T = t_query - self.t_last
        Phi, Gamma = self._model(T)
        xy, var = [], []
        for kf in self.filters:
            x = Phi @ kf.x
            V = Phi @ kf.V @ Phi.T + Gamma @ kf.Vw @ Gamma.T
            xy.append(x[0])
            var.append(V[0, 0])
        return np.array(xy), np.diag(var)


class KalmanCV(_KalmanPerAxis):
    """Constant velocity; ``noise``: white acceleration std, px/s^2."""
    name, order = "cv", 1


class KalmanCA(_KalmanPerAxis):
    """Constant acceleration; ``noise``: white jerk std, px/s^3."""
    name, order = "ca", 2


def _circle_model(p, t):
    cx, cy, r, th0, w = p
    a = th0 + w * t
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def circle_jacobian(p, t) -> np.ndarray:
    """d(model)/d(cx, cy, r, th0, w) at times t, stacked (x rows then y rows): (2N, 5)."""
    cx, cy, r, th0, w = p
    a = th0 + w * np.asarray(t, dtype=float)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    Jx = np.column_stack([one, zero, c, -r * s, -r * s * t])
    Jy = np.column_stack([zero, one, s, r * c, r * c * t])
    return np.vstack([Jx, Jy])


class CircleFit(Predictor):
    """Uniform circular motion (centre, radius, phase, rate) by least squares: an algebraic
    (Kasa) circle for the start, angles regressed on time, then Gauss-Newton on all five.
    A track too straight for a circle (radius beyond ``max_radius_ratio`` times the
    track's span) is predicted as constant velocity instead."""

    name = "circle"

    def __init__(self, sigma_px: float = 1.0, max_radius_ratio: float = 50.0):
        self.sigma, self.ratio = float(sigma_px), float(max_radius_ratio)

    def fit(self, t, z):
        t, z = _check(t, z, 3, self.name)
        self.t0 = t[0]
        tt = t - self.t0
        span = float(np.max(np.ptp(z, axis=0)))
        A = np.column_stack([z[:, 0], z[:, 1], np.ones(len(z))])
        b = -(z[:, 0] ** 2 + z[:, 1] ** 2)
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
        cx, cy = -sol[0] / 2, -sol[1] / 2
        r2 = cx * cx + cy * cy - sol[2]
        self.linear = None
        centred = z - z.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        collinear = sv[0] == 0 or sv[1] / sv[0] < 1e-9
        if collinear or not (r2 > 0) or math.sqrt(r2) > self.ratio * max(span, 1e-9):
            self.linear = KalmanCV(self.sigma).fit(t, z)
            return self
        r = math.sqrt(r2)
        ang = np.unwrap(np.arctan2(z[:, 1] - cy, z[:, 0] - cx))
        w, th0 = np.polyfit(tt, ang, 1)
        p = np.array([cx, cy, r, th0, w])
        for _ in range(20):
            res = (z - _circle_model(p, tt)).T.reshape(-1)
            J = circle_jacobian(p, tt)
            step, *_ = np.linalg.lstsq(J, res, rcond=None)
            p = p + step
            if np.linalg.norm(step) < 1e-10:
                break
        self.p = p
        J = circle_jacobian(p, tt)
        self.cov_p = self.sigma ** 2 * np.linalg.pinv(J.T @ J)
        return self

    def predict(self, t_query):
        if self.linear is not None:
            return self.linear.predict(t_query)
        tq = np.array([t_query - self.t0])
        xy = _circle_model(self.p, tq)[0]
        G = circle_jacobian(self.p, tq)  # rows: x, y at tq
        return xy, G @ self.cov_p @ G.T


class Selector(Predictor):
    """The thesis's adaptive scheme (ch. V): run several models and trust the one that
    explains the recent images best.  "Best" is the Bayesian information criterion of each
    model's fit to the images, 2N ln(RSS / 2N) + k ln(2N) with k its parameter count, so
    a model with more parameters must earn them (a raw smallest-residual rule picks the
    circle on every noisy straight line).  Fewer than ``min_images``: constant velocity."""

    name = "select"
    PARAMS = {"cv": 4, "ca": 6, "circle": 5}

    def __init__(self, models, min_images: int = 5):
        self.models, self.min_images = list(models), int(min_images)

    def fit(self, t, z):
        t, z = _check(t, z, 2, self.name)
        self.scores = {}
        n = 2 * len(t)
        if len(t) >= self.min_images:
            for m in self.models:
                try:
                    m.fit(t, z)
                except (ValueError, np.linalg.LinAlgError):
                    continue
                rss = sum(float(np.sum((m.predict(tk)[0] - zk) ** 2)) for tk, zk in zip(t, z))
                self.scores[m.name] = n * math.log(max(rss, 1e-12) / n) + self.PARAMS.get(m.name, 4) * math.log(n)
        if self.scores:
            best = min(self.scores, key=self.scores.get)
            self.chosen = next(m for m in self.models if m.name == best)
        else:
            self.chosen = next((m for m in self.models if m.name == "cv"), self.models[0])
        self.chosen.fit(t, z)
        return self

    def predict(self, t_query):
        return self.chosen.predict(t_query)


def make_predictor(name: str, sigma_px: float = 1.0, dt_s: float = 0.25, accel_std: float = 0.0,
                   jerk_std: float = 0.0) -> Predictor:
    """A predictor by name (``PREDICTORS``); ``dt_s`` is the thesis estimator's nominal dT."""
    if name == "thesis":
        return ThesisPredictor("listing", dt_s)
    if name == "thesis-text":
        return ThesisPredictor("text", dt_s)
    if name == "cv":
        return KalmanCV(sigma_px, accel_std)
    if name == "ca":
        return KalmanCA(sigma_px, jerk_std)
    if name == "circle":
        return CircleFit(sigma_px)
    if name == "select":
        return Selector([KalmanCV(sigma_px, accel_std), CircleFit(sigma_px)])
    raise ValueError(f"unknown estimator {name!r}; choose from {', '.join(PREDICTORS)}")
