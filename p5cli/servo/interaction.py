"""The point interaction matrix (the servoing paper's section 3; Chaumette and Hutchinson 2006).

Normalised image coordinates (x, y) = (X/Z, Y/Z) of a point at depth Z in the camera
frame move, for a camera twist (tx, ty, tz, rx, ry, rz) (the camera's own velocity in its
frame), as  [xdot, ydot] = L(x, y, Z) [t; r]  with

    L = [ -1/Z   0    x/Z   x y       -(1 + x^2)   y ]
        [  0   -1/Z   y/Z   1 + y^2   -x y        -x ]

Stacked for several points.  The P-5 keeps its camera pointing down, so it has the four
camera motions tx, ty, tz, rz: columns ``P5_COLUMNS`` of L.
"""

from __future__ import annotations

import numpy as np

#: The camera motions the P-5 can make with its camera pointing down: tx, ty, tz, rz.
P5_COLUMNS = (0, 1, 2, 5)


class SingularityError(ValueError):
    """A feature configuration whose interaction matrix loses rank (say which case)."""


def point_interaction(x: float, y: float, Z: float) -> np.ndarray:
    """L (2 x 6) of one point at normalised (x, y) and depth Z > 0."""
    if not Z > 0:
        raise ValueError(f"depth must be positive, got {Z}")
    iz = 1.0 / Z
    return np.array([[-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y],
                     [0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x]])


def interaction_matrix(points, depths) -> np.ndarray:
    """L stacked for N points ((N, 2) normalised coordinates, (N,) depths): (2N, 6)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    Z = np.asarray(depths, dtype=float).reshape(-1)
    if len(Z) != len(pts):
        raise ValueError(f"{len(pts)} points but {len(Z)} depths")
    return np.vstack([point_interaction(x, y, z) for (x, y), z in zip(pts, Z)])


def reduced(L: np.ndarray, columns=P5_COLUMNS) -> np.ndarray:
    """The columns of L for the motions an arm can make (default: the P-5's tx, ty, tz, rz)."""
    return np.asarray(L)[:, list(columns)]


def check_configuration(points, depths, columns=(0, 1, 2, 3, 4, 5), max_condition: float = 1e6) -> float:
    """The condition number of the (reduced) stacked L; SingularityError for the cases
    the paper lists: too few points for the motions, collinear points (three or more,
    six motions), a point at the image centre with equal depths (three points, six
    motions), or any other rank loss (e.g. points and camera centre on one cylinder)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    Z = np.asarray(depths, dtype=float).reshape(-1)
    n_dof = len(columns)
    if 2 * len(pts) < n_dof:
        raise SingularityError(f"{len(pts)} points give {2 * len(pts)} equations for {n_dof} motions")
    if n_dof == 6 and len(pts) >= 3:
        c = pts - pts.mean(axis=0)
        sv = np.linalg.svd(c, compute_uv=False)
        if sv[0] == 0 or sv[1] / sv[0] < 1e-9:
            raise SingularityError("the points are collinear: the interaction matrix loses rank")
        if len(pts) == 3 and np.ptp(Z) < 1e-12 and np.any(np.linalg.norm(pts, axis=1) < 1e-12):
            raise SingularityError("three points at one depth with one at the image centre: singular")
    L = reduced(interaction_matrix(pts, Z), columns)
    sv = np.linalg.svd(L, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
    if not cond < max_condition:
        raise SingularityError(f"the interaction matrix is singular (condition number {cond:.3g})")
    return cond
