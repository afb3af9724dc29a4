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

import functools
import math

import numpy as np

from .base import _check, Predictor
from .gate import screen
from .gls import cholesky, gls_fit, gls_variance, joint_variance, polynomial
from .kalman import GeneralKalman
from .thesis import thesis_predict

PREDICTORS = ("thesis", "thesis-text", "cv", "ca", "circle", "select", "imm")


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


def look_noise(noise, sigma_px: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The look's (Sx, Sy) noise matrices, px^2: ``noise`` when given (a look's measured
    second moments, ``p5 look-noise``), else white of ``sigma_px``."""
    if noise is None:
        return sigma_px ** 2 * np.eye(n), sigma_px ** 2 * np.eye(n)
    Sx, Sy = (np.asarray(S, dtype=float) for S in noise)
    if Sx.shape != (n, n) or Sy.shape != (n, n):
        raise ValueError(f"the look's noise matrices are {Sx.shape} and {Sy.shape}, not ({n}, {n}) for {n} images")
    return Sx, Sy


class GLSLine(Predictor):
    """Constant velocity by generalised least squares per axis under the look's noise (Sx,
    Sy): the best linear unbiased line (``gls``); ``chi2``: its fit's chi-square."""

    name = "cv"

    def __init__(self, sigma_px: float = 1.0, noise=None):
        self.sigma, self.noise = float(sigma_px), noise

    def fit(self, t, z):
        t, z = _check(t, z, 2, self.name)
        self.S = look_noise(self.noise, self.sigma, len(t))
        X = polynomial(t, 1)
        fits = [gls_fit(X, z[:, a], self.S[a]) for a in range(2)]
        self.b = [b for b, _ in fits]
        self.chi2 = sum(c for _, c in fits)
        self.X = X
        return self

    def predict(self, t_query):
        g = polynomial([t_query], 1)[0]
        xy = np.array([g @ b for b in self.b])
        return xy, np.diag([gls_variance(self.X, S, g) for S in self.S])


class GLSCircle(Predictor):
    """Uniform circular motion by generalised least squares under the look's noise:
    ``CircleFit``'s start, then Gauss-Newton on the whitened residuals of both axes;
    ``chi2``: the fit's chi-square.  ``straight``: the look is too straight for a circle
    (``CircleFit`` would predict a line), so there is no circle to compare."""

    name = "circle"

    def __init__(self, sigma_px: float = 1.0, noise=None):
        self.sigma, self.noise = float(sigma_px), noise

    def fit(self, t, z):
        t, z = _check(t, z, 3, self.name)
        self.S = look_noise(self.noise, self.sigma, len(t))
        start = CircleFit(self.sigma).fit(t, z)
        self.straight = start.linear is not None
        if self.straight:
            self.chi2 = math.nan
            return self
        self.t0 = start.t0
        tt = t - self.t0
        Lx, Ly = cholesky(self.S[0]), cholesky(self.S[1])
        n = len(t)

        def whitened(p):
            r = (z - _circle_model(p, tt)).T
            J = circle_jacobian(p, tt)
            return (np.r_[np.linalg.solve(Lx, r[0]), np.linalg.solve(Ly, r[1])],
                    np.vstack([np.linalg.solve(Lx, J[:n]), np.linalg.solve(Ly, J[n:])]))

        p = start.p.copy()
        for _ in range(30):
            r, J = whitened(p)
            step, *_ = np.linalg.lstsq(J, r, rcond=None)
            p = p + step
            if np.linalg.norm(step) < 1e-10:
                break
        self.p = p
        r, _ = whitened(p)
        self.chi2 = float(r @ r)
        self.tt = tt
        return self

    def predict(self, t_query):
        tq = np.array([t_query - self.t0])
        G = circle_jacobian(self.p, tq)
        return _circle_model(self.p, tq)[0], joint_variance(circle_jacobian(self.p, self.tt), *self.S, G)


#: The level of a circle's own misfit the selector allows, as a one-degree-of-freedom
#: chi-square: 25, a 5-sigma event, the validation gate's level (intercept.toml's
#: ``gate_chi2``), so that what the selector refuses is as far beyond the measured noise
#: as what the gate leaves out.
MISFIT_LEVEL = 25.0


@functools.lru_cache(maxsize=None)
def circle_misfit(images: int, level: float = MISFIT_LEVEL) -> float:
    """The largest chi-square a circle fitted to ``images`` images (both axes: 2 x images
    residuals less its 5 parameters) may have under the look's noise: the quantile of its
    degrees of freedom with the tail probability a one-degree chi-square has beyond
    ``level`` (25: p = 5.7e-7; 8 images, 11 degrees of freedom: 50.2; 7 images: 46.1)."""
    from scipy.special import chdtrc, chdtri  # here: `p5 --help` imports this module and loads no scipy

    return float(chdtri(2 * images - 5, chdtrc(1, level)))


#: The selector's choices (its ``choice``, and each record's ``branch`` after "estimate "):
#: the line, the circle, and the line kept where the ratio took the circle and its misfit
#: refused it.
LINE, CIRCLE, CIRCLE_MISFIT = "line", "circle", "line (circle misfit)"


class Selector(Predictor):
    """The thesis's adaptive scheme (ch. V): run several models and trust the one the look
    supports.  A line unless the circle explains the look far better under the look's own
    noise: the likelihood ratio chi2_line - chi2_circle of their generalised least-squares
    fits (``GLSLine``, ``GLSCircle``; noise ``noise``, the look's measured (Sx, Sy), else
    white of ``sigma_px``) beyond ``threshold``.  For Gaussian noise a line's ratio would be
    chi-square of one degree of freedom (the circle's one parameter more, its curvature);
    the threshold is set where lines' and circles' ratios part on a training set
    (intercept.toml).  A gross image is left out before (``Gated``, as for every fitted
    predictor): a Gaussian likelihood would read it as curvature.  A residual rule with the
    noise estimated from the fit (BIC on the residual sum of squares) takes the circle
    whenever the residuals fall by a fifth, on many straight lines.  Fewer than
    ``min_images``, or a look too straight for a circle: the line.

    The circle must also explain the look itself: its chi-square within ``misfit_level``
    (``circle_misfit``), else neither model does and the line, with the fewer parameters,
    is kept.  A held motor's correction during the look moves the camera by a ramp and a
    step back (a sawtooth of several px, beyond what the measured noise allows), and a
    circle bends to it far better than a line does while fitting it badly; a circle's arc
    under the look's noise fits within that level.  ``ratio``: the look's likelihood ratio
    (NaN when no circle was fitted); ``circle_chi2``, ``misfit_limit``: the circle's
    chi-square and its limit (NaN likewise); ``choice``: "line", "circle" or "line (circle
    misfit)" (``LINE``, ``CIRCLE``, ``CIRCLE_MISFIT``)."""

    name = "select"

    def __init__(self, sigma_px: float = 1.0, noise=None, threshold: float = 6.63, min_images: int = 5,
                 misfit_level: float = MISFIT_LEVEL):
        self.sigma, self.noise, self.threshold, self.min_images = float(sigma_px), noise, float(threshold), \
            int(min_images)
        self.misfit_level = float(misfit_level)

    def fit(self, t, z):
        t, z = _check(t, z, 2, self.name)
        noise = look_noise(self.noise, self.sigma, len(t))
        self.chosen = GLSLine(self.sigma, noise).fit(t, z)
        self.ratio = self.circle_chi2 = self.misfit_limit = math.nan
        self.choice = LINE
        if len(t) >= self.min_images:
            circle = GLSCircle(self.sigma, noise).fit(t, z)
            if not circle.straight:
                self.ratio = self.chosen.chi2 - circle.chi2
                self.circle_chi2 = circle.chi2
                self.misfit_limit = circle_misfit(len(t), self.misfit_level)
                if self.ratio > self.threshold:
                    fits = circle.chi2 <= self.misfit_limit
                    self.chosen, self.choice = (circle, CIRCLE) if fits else (self.chosen, CIRCLE_MISFIT)
        return self

    def predict(self, t_query):
        return self.chosen.predict(t_query)


class Gated(Predictor):
    """A fitted predictor behind a validation gate: the look's one gross image (``gate.screen``:
    leaving it out lowers a parabola's chi-square under the look's noise by more than
    ``gate``) is left out and the predictor, made for the rest of the look by ``make``
    (``make(noise)`` with the rest's (Sx, Sy)), fits the rest.  ``dropped``: the index left
    out, or None.  A look too short to tell (``gate.MIN_IMAGES``) is fitted whole."""

    def __init__(self, make, sigma_px: float = 1.0, noise=None, gate: float = 25.0):
        self.make, self.sigma, self.noise, self.gate = make, float(sigma_px), noise, float(gate)
        self.inner = make(noise)
        self.name = self.inner.name

    def fit(self, t, z):
        t, z = _check(t, z, 2, self.name)
        S = look_noise(self.noise, self.sigma, len(t))
        self.dropped = screen(t, z, S, self.gate)
        if self.dropped is None:
            self.inner = self.make(self.noise)
        else:
            keep = np.arange(len(t)) != self.dropped
            sub = tuple(np.asarray(M)[np.ix_(keep, keep)] for M in S)
            self.inner = self.make(sub if self.noise is not None else None)
            t, z = t[keep], z[keep]
        self.inner.fit(t, z)
        return self

    def predict(self, t_query):
        return self.inner.predict(t_query)

    @property
    def choice(self):
        return self.inner.choice


#: The predictors that fit a look (and so stand behind the gate when one is asked for).
GATED = ("cv", "ca", "circle", "select", "imm")


def make_predictor(name: str, sigma_px: float = 1.0, dt_s: float = 0.25, accel_std: float = 0.0,
                   jerk_std: float = 0.0, noise=None, select: float = 6.63, imm=None,
                   gate: float | None = None) -> Predictor:
    """A predictor by name (``PREDICTORS``); ``dt_s`` is the thesis estimator's nominal dT;
    ``noise``: the look's measured (Sx, Sy) second moments, px^2 (the selector's, the IMM's
    and the gate's; white ``sigma_px`` without them); ``select``: the selector's
    likelihood-ratio threshold; ``imm``: the IMM's keyword settings (``imm.IMMPredictor``);
    ``gate``: the validation gate's chi-square drop (``Gated``) in front of every fitted
    predictor (``GATED``), None for none."""
    if name not in PREDICTORS:
        raise ValueError(f"unknown estimator {name!r}; choose from {', '.join(PREDICTORS)}")
    if gate is not None and name in GATED:
        return Gated(lambda n: make_predictor(name, sigma_px, dt_s, accel_std, jerk_std, n, select, imm),
                     sigma_px, noise, gate)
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
        return Selector(sigma_px, noise, select)
    from .imm import IMMPredictor

    return IMMPredictor(sigma_px, noise, **(imm or {}))
