"""Kinematics of the GE P-5 (thesis ch. III, Table 3.1, pp. 47-57).

Paul's Denavit-Hartenberg convention: the transform from frame i-1 to frame i is

    A_i = Rot(z, th_i) Trans(z, d_i) Trans(x, a_i) Rot(x, alpha_i)

with the parameters of Table 3.1 (lengths in cm, angles in rad):

    link  alpha    a        d
    1     90 deg   0        d1 = 65
    2      0       a2 = 60  0
    3      0       a3 = 80  0
    4     90 deg   0        0
    5      0       0        d5 (0 by default; the thesis carries it symbolically)

``fk`` returns T_base_link5 (the thesis's T05); ``ik`` is the closed form the thesis
derives by premultiplying with A1^-1 (p. 52-57), atan2 throughout and Cramer's rule for
th2.

Joint limits.  The thesis gives none.  The limits below are this project's choice: wide
enough for the whole table work area in front of the arm with either elbow (elbow down
at the working height needs the shoulder about 60 deg below horizontal), and excluding
the waist's last 10 deg each way.  th4 and th5 are wrapped to (-pi, pi].
"""

from __future__ import annotations

import math

import numpy as np

D1_CM = 65.0
A2_CM = 60.0
A3_CM = 80.0

# (alpha_rad, a_cm, d_cm) per link, Table 3.1; d5 is filled in by ``dh_table``.
_DH_FIXED = (
    (math.pi / 2, 0.0, D1_CM),
    (0.0, A2_CM, 0.0),
    (0.0, A3_CM, 0.0),
    (math.pi / 2, 0.0, 0.0),
    (0.0, 0.0, None),
)

#: Table 3.1's mechanical home angles (encoder counters are zero here, p. 59).  The scan
#: loses the sign of th3; -90 deg is the one consistent with an arm that folds forward.
Q_ENCODER_ZERO_RAD = np.radians([0.0, 90.0, -90.0, -90.0, 0.0])

#: Joint limits in rad (this project's choice, see the module docstring).
JOINT_LIMITS_RAD = np.radians(
    [
        [-170.0, 170.0],
        [-90.0, 180.0],
        [-170.0, 170.0],
        [-180.0, 180.0],
        [-180.0, 180.0],
    ]
)

#: Working height of link 5 above the table in the listing (PHOME = 90, 0, 60), cm.
WORK_HEIGHT_CM = 60.0


class UnreachableError(ValueError):
    """A pose the P-5 cannot take: out of reach or outside the joint limits."""


def dh_table(d5_cm: float = 0.0) -> list[tuple[float, float, float]]:
    """Table 3.1 as (alpha rad, a cm, d cm) rows, with d5 filled in."""
    return [(al, a, d5_cm if d is None else d) for al, a, d in _DH_FIXED]


def dh_matrix(theta: float, alpha: float, a: float, d: float) -> np.ndarray:
    """Paul's A_i = Rot(z, theta) Trans(z, d) Trans(x, a) Rot(x, alpha) (thesis eq. 3.1)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_chain(q, d5_cm: float = 0.0) -> list[np.ndarray]:
    """T_base_link{i} for i = 1..5, the running products A1, A1 A2, ... (cm)."""
    q = np.asarray(q, dtype=float).reshape(5)
    T = np.eye(4)
    out = []
    for th, (al, a, d) in zip(q, dh_table(d5_cm)):
        T = T @ dh_matrix(th, al, a, d)
        out.append(T)
    return out


def jacobian(q, d5_cm: float = 0.0) -> np.ndarray:
    """The geometric Jacobian of link 5 (6 x 5): [v; w] of frame 5's origin in the base
    frame (cm/s, rad/s) per joint rate (rad/s).  Joint i turns about z_{i-1} of Paul's
    frames (z_0 = base z): column i = [z_{i-1} x (p_5 - p_{i-1}); z_{i-1}]."""
    frames = [np.eye(4)] + fk_chain(q, d5_cm)
    p5 = frames[-1][:3, 3]
    J = np.zeros((6, 5))
    for i in range(5):
        z, p = frames[i][:3, 2], frames[i][:3, 3]
        J[:3, i] = np.cross(z, p5 - p)
        J[3:, i] = z
    return J


def joint_rates(q, v_base_cm_s, w_base_rad_s=(0.0, 0.0, 0.0), d5_cm: float = 0.0) -> np.ndarray:
    """Joint rates (rad/s) giving link 5 the twist (v, w) in the base frame, by least
    squares on ``jacobian`` (exact where the twist is one the five joints can make, e.g.
    a translation with a turn about the vertical approach of a working pose)."""
    twist = np.concatenate([np.asarray(v_base_cm_s, dtype=float), np.asarray(w_base_rad_s, dtype=float)])
    # rows in cm/s and rad/s: scale the angular rows by a working reach so both weigh alike
    scale = np.array([1.0, 1.0, 1.0, 50.0, 50.0, 50.0])
    J = jacobian(q, d5_cm) * scale[:, None]
    return np.linalg.lstsq(J, twist * scale, rcond=None)[0]


def fk(q, d5_cm: float = 0.0) -> np.ndarray:
    """T_base_link5 (the thesis's T05, p. 51) for joint angles ``q`` (rad); position in cm.

    Written out as the thesis prints it, with C234 = cos(th2 + th3 + th4) etc.
    """
    th1, th2, th3, th4, th5 = np.asarray(q, dtype=float).reshape(5)
    C1, S1 = math.cos(th1), math.sin(th1)
    C2, S2 = math.cos(th2), math.sin(th2)
    C5, S5 = math.cos(th5), math.sin(th5)
    C23, S23 = math.cos(th2 + th3), math.sin(th2 + th3)
    C234, S234 = math.cos(th2 + th3 + th4), math.sin(th2 + th3 + th4)
    reach = d5_cm * S234 + A3_CM * C23 + A2_CM * C2
    return np.array(
        [
            [C1 * C234 * C5 + S1 * S5, -C1 * C234 * S5 + S1 * C5, C1 * S234, C1 * reach],
            [S1 * C234 * C5 - C1 * S5, -S1 * C234 * S5 - C1 * C5, S1 * S234, S1 * reach],
            [S234 * C5, -S234 * S5, -C234, -d5_cm * C234 + A3_CM * S23 + A2_CM * S2 + D1_CM],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _wrap(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    w = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if w == -math.pi else w


def ik(T, elbow: str = "up", d5_cm: float = 0.0, check_limits: bool = True) -> np.ndarray:
    """Closed-form inverse of ``fk`` (thesis pp. 52-57, Paul's method).

    th1 = atan2(py, px)
    th5 = atan2(S1 nx - C1 ny, S1 ox - C1 oy)
    th234 = atan2(C1 ax + S1 ay, -az)
    q = C1 px + S1 py - S234 d5,  r = pz - d1 + C234 d5
    C3 = (q^2 + r^2 - a2^2 - a3^2) / (2 a2 a3),  S3 = -+sqrt(1 - C3^2)
    S2, C2 by Cramer's rule; th4 = th234 - th2 - th3.

    ``elbow="up"`` takes S3 <= 0 (the elbow above the line shoulder-wrist for a forward
    reach; the thesis's home solution th = (0, 57.3, -101.3, 43.9, 0) deg), ``"down"``
    S3 >= 0.  Raises ``UnreachableError`` when the wrist is outside the annulus
    |a3 - a2| <= dist <= a2 + a3 around the shoulder, or a joint leaves
    ``JOINT_LIMITS_RAD``.
    """
    if elbow not in ("up", "down"):
        raise ValueError(f"elbow must be 'up' or 'down', not {elbow!r}")
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("T must be a finite 4 x 4 homogeneous transform")
    nx, ny = T[0, 0], T[1, 0]
    ox, oy = T[0, 1], T[1, 1]
    ax, ay, az = T[0, 2], T[1, 2], T[2, 2]
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]

    th1 = math.atan2(py, px)
    C1, S1 = math.cos(th1), math.sin(th1)
    th5 = math.atan2(S1 * nx - C1 * ny, S1 * ox - C1 * oy)
    th234 = math.atan2(C1 * ax + S1 * ay, -az)
    S234, C234 = math.sin(th234), math.cos(th234)

    q = C1 * px + S1 * py - S234 * d5_cm
    r = pz - D1_CM + C234 * d5_cm
    dist2 = q * q + r * r
    dist = math.sqrt(dist2)
    lo, hi = abs(A3_CM - A2_CM), A2_CM + A3_CM
    C3 = (dist2 - A2_CM**2 - A3_CM**2) / (2.0 * A2_CM * A3_CM)
    if not (lo - 1e-9 <= dist <= hi + 1e-9):
        raise UnreachableError(
            f"wrist at {dist:.2f} cm from the shoulder is out of reach "
            f"(the P-5 reaches {lo:.0f} to {hi:.0f} cm)"
        )
    C3 = min(1.0, max(-1.0, C3))
    S3 = math.sqrt(max(0.0, 1.0 - C3 * C3))
    if elbow == "up":
        S3 = -S3
    th3 = math.atan2(S3, C3)
    # Cramer's rule on  q = C2 (a2 + a3 C3) - S2 a3 S3,  r = S2 (a2 + a3 C3) + C2 a3 S3
    k1 = C3 * A3_CM + A2_CM
    S2 = (k1 * r - S3 * A3_CM * q) / dist2
    C2 = (k1 * q + S3 * A3_CM * r) / dist2
    th2 = math.atan2(S2, C2)
    th4 = _wrap(th234 - th2 - th3)
    sol = np.array([th1, th2, th3, th4, _wrap(th5)])
    if check_limits:
        check_joint_limits(sol, what=f"pose at {dist:.2f} cm from the shoulder (reach {hi:.0f} cm)")
    return sol


def check_joint_limits(q, what: str = "joint angles") -> None:
    """Raise ``UnreachableError`` naming the first joint outside ``JOINT_LIMITS_RAD``."""
    q = np.asarray(q, dtype=float).reshape(5)
    for i, (v, (lo, hi)) in enumerate(zip(q, JOINT_LIMITS_RAD)):
        if not (lo - 1e-12 <= v <= hi + 1e-12):
            raise UnreachableError(
                f"{what}: joint {i + 1} at {math.degrees(v):.1f} deg is outside its limits "
                f"[{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg"
            )


def working_pose(x_cm: float, y_cm: float, z_cm: float = WORK_HEIGHT_CM) -> np.ndarray:
    """T_base_link5 of the working pose at base (x, y, z) cm (thesis p. 57 and listing).

    Approach straight down, a = (0, 0, -1) (th234 = 0), and n = (1, 0, 0) fixed in the
    base frame, so th5 = th1 and the camera's axes stay parallel to the base's: link-5
    x is base x, link-5 y is base -y.  That fixed orientation is what makes the thesis's
    planar camera-to-link-5 calibration hold over the whole table.
    """
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = (x_cm, y_cm, z_cm)
    return T


def working_joints(x_cm: float, y_cm: float, z_cm: float = WORK_HEIGHT_CM,
                   elbow: str = "up") -> np.ndarray:
    """Joint angles (rad) of ``working_pose(x, y, z)``; raises ``UnreachableError``."""
    return ik(working_pose(x_cm, y_cm, z_cm), elbow=elbow)


def home_joints(home_xyz_cm) -> np.ndarray:
    """Joint angles of the working pose over ``home_xyz_cm`` (base cm), elbow up: the plant's
    home, its ``[geometry] home_xyz_cm`` (the listing's PHOME, 90, 0, 60 cm), the one
    definition of home a plant file carries."""
    return working_joints(*home_xyz_cm)
