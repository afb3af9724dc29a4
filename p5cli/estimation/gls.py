"""Generalised least squares under a look's measured noise: the fits the selector compares
and the variances the bound is made of.

A look's centres on one image axis, z (n,), are the motion seen at the images' times plus
noise e with second moments S = E[e e^T] (n, n): measured, not assumed (``p5 look-noise``:
still-disk looks at the look's own spacing, so S holds the fast frame-to-frame part, the
slow part common to a look and the settle's drift alike).  For a motion linear in its
parameters, z = X b + e, the generalised least-squares fit

    b = (X^T S^-1 X)^-1 X^T S^-1 z,     var(g^T b) = g^T (X^T S^-1 X)^-1 g

is the best linear unbiased estimate (Gauss-Markov) and, for Gaussian noise, efficient: its
variance of the prediction g^T b (g: the regressors at the query time) is the Cramer-Rao
bound of that model under S.  Every function works in whitened coordinates, L^-1 z with
S = L L^T (Cholesky), so a nearly singular S (the common part dominates) stays stable.

Units: seconds and full-frame px; S in px^2.
"""

from __future__ import annotations

import math

import numpy as np

#: A noise matrix's eigenvalues are held at or above this fraction of its mean diagonal
#: before it is factorised: a measured S of B looks has rank <= B (and a file's rounding
#: leaves its zero eigenvalues slightly negative); its smallest eigenvalues are the least
#: certain.
RIDGE = 1e-8


def regularised(S) -> np.ndarray:
    """S made symmetric, its eigenvalues held at or above ``RIDGE`` times its mean diagonal
    (the matrix every function here works with)."""
    S = np.asarray(S, dtype=float)
    if S.ndim != 2 or S.shape[0] != S.shape[1]:
        raise ValueError(f"a noise matrix must be square, got shape {S.shape}")
    if not np.all(np.isfinite(S)):
        raise ValueError("a noise matrix must be finite")
    S = 0.5 * (S + S.T)
    floor = RIDGE * max(float(np.mean(np.diag(S))), np.finfo(float).tiny)
    vals, vecs = np.linalg.eigh(S)
    if vals.min() >= floor:
        return S
    return (vecs * np.maximum(vals, floor)) @ vecs.T


def cholesky(S) -> np.ndarray:
    """Lower-triangular L with L L^T = ``regularised(S)``."""
    return np.linalg.cholesky(regularised(S))


def polynomial(t, order: int) -> np.ndarray:
    """Regressors 1, t, ..., t^order at times ``t`` (s): (n, order + 1)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    return np.vander(t, order + 1, increasing=True)


def gls_fit(X, z, S) -> tuple[np.ndarray, float]:
    """(b, chi2): the generalised least-squares coefficients of z ~ X b under noise S and
    the fit's chi-square r^T S^-1 r."""
    L = cholesky(S)
    Xw = np.linalg.solve(L, np.asarray(X, dtype=float))
    zw = np.linalg.solve(L, np.asarray(z, dtype=float))
    b, *_ = np.linalg.lstsq(Xw, zw, rcond=None)
    r = zw - Xw @ b
    return b, float(r @ r)


def gls_variance(X, S, g) -> float:
    """var(g^T b) of the generalised least-squares fit of z ~ X b under S, px^2: the
    model's Cramer-Rao bound on the prediction g^T b for Gaussian noise."""
    L = cholesky(S)
    Xw = np.linalg.solve(L, np.asarray(X, dtype=float))
    g = np.asarray(g, dtype=float)
    return float(g @ np.linalg.pinv(Xw.T @ Xw) @ g)


def kriging_weights(X, S, k, g) -> np.ndarray:
    """The weights a of the best linear unbiased prediction (universal kriging) of a
    quantity whose error is e_f - a^T e, with e the look's noise (second moments S, (n, n)),
    k = E[e e_f] (n, q) and the unbiasedness X^T a = g (X: (n, p), g: (p, q)):
    a = S^-1 k + S^-1 X (X^T S^-1 X)^+ (g - X^T S^-1 k), (n, q).  With k = 0 this is the
    generalised least-squares prediction's weights."""
    L = cholesky(S)
    X = np.asarray(X, dtype=float)
    k = np.asarray(k, dtype=float).reshape(len(X), -1)
    g = np.asarray(g, dtype=float).reshape(X.shape[1], -1)

    def solve(B):  # S^-1 B
        return np.linalg.solve(L.T, np.linalg.solve(L, B))

    SiX, Sik = solve(X), solve(k)
    return Sik + SiX @ np.linalg.pinv(X.T @ SiX) @ (g - X.T @ Sik)


def kriging_mse(X, S, k, sff, g, truth=None, truth_at_query=None) -> float:
    """The mean square of e_f - a^T e + bias for the kriging weights a (``kriging_weights``),
    summed over the q outputs: trace(sff) - 2 trace(a^T k) + trace(a^T S a), plus the squared
    bias a^T m - m* of a noise-free track m (``truth``, (n,)) whose value at the query is
    ``truth_at_query`` (q,), when the model does not hold it, px^2."""
    a = kriging_weights(X, S, k, g)
    S = regularised(S)
    k = np.asarray(k, dtype=float).reshape(a.shape)
    mse = float(np.trace(np.atleast_2d(sff)) - 2 * np.trace(a.T @ k) + np.trace(a.T @ S @ a))
    if truth is not None:
        b = a.T @ np.asarray(truth, dtype=float).reshape(-1) - np.atleast_1d(np.asarray(truth_at_query, dtype=float))
        mse += float(b @ b)
    return mse


def joint_variance(J, Sx, Sy, G) -> np.ndarray:
    """The (2, 2) covariance of the prediction G p of a model whose two axes share
    parameters p (J: d(x rows, then y rows)/dp at the images, (2n, k); G: the same at the
    query, (2, k)), the axes' noises independent with matrices Sx, Sy: the linearised
    Cramer-Rao bound G F^-1 G^T, F = J^T blockdiag(Sx, Sy)^-1 J."""
    n = len(Sx)
    Jx = np.linalg.solve(cholesky(Sx), J[:n])
    Jy = np.linalg.solve(cholesky(Sy), J[n:])
    F = Jx.T @ Jx + Jy.T @ Jy
    return G @ np.linalg.pinv(F) @ G.T


def second_moments(e, f=None) -> np.ndarray:
    """E[e e^T] about zero over the rows of ``e`` (looks, images), px^2 (an empty e gives
    zeros); with ``f`` (looks,) or (looks, q), E[e f^T] instead."""
    e = np.asarray(e, dtype=float)
    f = e if f is None else np.asarray(f, dtype=float)
    return e.T @ f / max(len(e), 1)


def fast_variance(S) -> float:
    """The frame-to-frame part of a look's noise of second moments S, px^2: half the mean
    square of consecutive images' error differences (what a white-noise filter should be
    told; the part common to the look cancels in a difference)."""
    S = np.asarray(S, dtype=float)
    d = [S[i, i] + S[i + 1, i + 1] - 2 * S[i, i + 1] for i in range(len(S) - 1)]
    return float(np.mean(d) / 2) if d else float(S[0, 0])


def rms_interval(rms: float, n: int, level: float = 0.95) -> tuple[float, float]:
    """The ``level`` interval of the true RMS behind ``rms`` of ``n`` independent errors
    (n rms^2 / RMS^2 ~ chi-square with n degrees of freedom): (low, high), px."""
    from scipy.stats import chi2

    if n < 1 or not math.isfinite(rms):
        return math.nan, math.nan
    a = (1 - level) / 2
    return rms * math.sqrt(n / chi2.isf(a, n)), rms * math.sqrt(n / chi2.isf(1 - a, n))
