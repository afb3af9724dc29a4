"""Camera-to-link-5 calibration (thesis pp. 57-59, Appendix A).

The camera looks straight down and keeps its orientation, so camera pixels map to
link-5 coordinates by a planar affine map with six unknowns:

    x5 = a X + b Y + x0,   y5 = c X + d Y + y0          (z5 = z_cam)

with (X, Y) the listing's full-frame centred pixels (X = 2x - 256, Y = 2y - 240) and
(x5, y5) in cm.  Least squares over N >= 3 pairs:  P = (A^T A)^-1 A^T B  with A rows
(X, Y, 1) and B rows (x5, y5).

``run_calibration`` is the thesis's procedure in the simulation: find the laser spot at
home, then for each of the 12 ring offsets move the arm to object + offset, wait, snap,
tell the laser spot from the disk, record the disk's pixel and its link-5 coordinates
p5 = (T05)^-1 p0 (T05 from the commanded joint angles, as the thesis's program knew it).
Every point is measured on a plant seeded from (seed, point index) alone and saved as
soon as it is measured, so an interrupted run resumes and ends with the same numbers.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .kinematics import fk, working_joints
from .output import manifest, write_json_atomic
from .seeding import derive_seed
from .vision import MAX_OBJECTS, UnusableFrame, centres, zoomed_to_centred

#: The 12 pattern offsets, cm (Appendix A): rings r = 12, 9, 6.
RING_OFFSETS_CM = np.array([
    (0.0, -12.0), (12.0, 0.0), (0.0, 12.0), (-12.0, 0.0),
    (7.79, 4.5), (-7.79, 4.5), (-7.79, -4.5), (7.79, -4.5),
    (3.0, 5.20), (-3.0, 5.20), (-3.0, -5.20), (3.0, -5.20),
])

CALIBRATION_FILE = "calibration.json"
PARTIAL_FILE = "calibration.partial.json"
DEFAULT_DIR = Path("results") / "calibration"


class CalibrationError(ValueError):
    """Calibration data that cannot fix the map, or a calibration file that is unusable."""


@dataclass(frozen=True)
class CameraToLink5:
    """x5 = a X + b Y + x0, y5 = c X + d Y + y0: full-frame centred px -> link-5 cm."""

    a: float
    b: float
    x0: float
    c: float
    d: float
    y0: float

    @property
    def coefficients(self) -> tuple[float, float, float, float, float, float]:
        return (self.a, self.b, self.x0, self.c, self.d, self.y0)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.a, self.b, self.x0], [self.c, self.d, self.y0], [0.0, 0.0, 1.0]])

    def apply(self, cam_xy) -> np.ndarray:
        """Map (2,) or (N, 2) camera px to link-5 cm."""
        p = np.asarray(cam_xy, dtype=float)
        return p @ self.matrix[:2, :2].T + self.matrix[:2, 2]

    def inverse(self) -> "CameraToLink5":
        """The map the other way (link-5 cm -> camera px), as the same kind of object."""
        M = np.linalg.inv(self.matrix)
        return CameraToLink5(M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2])


@dataclass(frozen=True)
class AffineFit:
    """A fitted map with the thesis's diagnostics (Appendix A printout)."""

    map: CameraToLink5
    residuals_cm: np.ndarray      # (N, 2): fitted minus measured link-5 coordinates
    mse_cm2: tuple[float, float]  # mean-square error in x and y
    inversion_check: np.ndarray   # A^T A (A^T A)^-1, ideally the identity


def fit_affine(cam_xy, link5_xy, min_sv_ratio: float = 1e-6) -> AffineFit:
    """Least-squares affine map from N >= 3 camera points to link-5 points (Appendix A).

    Raises ``CalibrationError`` for fewer than 3 points, mismatched or non-finite input,
    or points too close to collinear to fix the map.
    """
    cam = np.asarray(cam_xy, dtype=float)
    l5 = np.asarray(link5_xy, dtype=float)
    if cam.ndim != 2 or cam.shape[1] != 2 or l5.ndim != 2 or l5.shape[1] != 2:
        raise CalibrationError(f"points must be (N, 2) arrays; got camera {cam.shape} and link-5 {l5.shape}")
    if cam.shape[0] != l5.shape[0]:
        raise CalibrationError(f"{cam.shape[0]} camera points but {l5.shape[0]} link-5 points")
    if cam.shape[0] < 3:
        raise CalibrationError(f"an affine map needs at least 3 point pairs, got {cam.shape[0]}")
    if not (np.all(np.isfinite(cam)) and np.all(np.isfinite(l5))):
        raise CalibrationError("points must be finite numbers (no NaN or inf)")
    centred = cam - cam.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] == 0 or sv[1] / sv[0] < min_sv_ratio:
        raise CalibrationError("camera points are (nearly) collinear: they cannot fix the map's six coefficients")
    A = np.column_stack([cam, np.ones(len(cam))])
    ata = A.T @ A
    ata_inv = np.linalg.inv(ata)
    # P = (A^T A)^-1 A^T B
    P = ata_inv @ A.T @ l5
    m = CameraToLink5(P[0, 0], P[1, 0], P[2, 0], P[0, 1], P[1, 1], P[2, 1])
    res = A @ P - l5
    return AffineFit(m, res, (float(np.mean(res[:, 0] ** 2)), float(np.mean(res[:, 1] ** 2))), ata @ ata_inv)


# ------------------------------------------------------------------ files
def save_calibration(path: Path, fit: AffineFit, laser_xy: np.ndarray, points: list[dict], extra: dict) -> None:
    write_json_atomic(path, {
        "coefficients": dict(zip(COEFFICIENTS, fit.map.coefficients)),
        "units": "X, Y: full-frame px from the frame centre (X = 2x - 256, Y = 2y - 240); x5, y5: cm",
        "laser_px": [float(v) for v in laser_xy],
        "mse_cm2": {"x": fit.mse_cm2[0], "y": fit.mse_cm2[1]},
        "residuals_cm": fit.residuals_cm.round(6).tolist(),
        "inversion_check": fit.inversion_check.round(12).tolist(),
        "points": points,
        **extra,
    })


@dataclass(frozen=True)
class Calibration:
    """A calibration file as the experiments use it: the map and the laser spot's pixel
    (the "system pointer" of Appendix A), both in full-frame centred px."""

    map: CameraToLink5
    laser_px: tuple[float, float]
    source: str

    def __post_init__(self):
        object.__setattr__(self, "laser_px", tuple(float(v) for v in np.asarray(self.laser_px).reshape(2)))

    def to_task(self) -> dict:
        """The calibration as plain data (a manifest's, a journal's)."""
        return {"coefficients": list(self.map.coefficients), "laser_px": list(self.laser_px), "source": self.source}

    as_plain = to_task

    @classmethod
    def from_task(cls, d: dict) -> "Calibration":
        """The inverse of ``to_task``."""
        return cls(CameraToLink5(*d["coefficients"]), tuple(d["laser_px"]), d["source"])

    def table_point(self, cam_px, T_base_link5: np.ndarray) -> np.ndarray:
        """Base (x, y) cm of the table point (z = 0) seen at ``cam_px`` from link-5 pose
        ``T_base_link5``: p5 from the map, z5 where the ray meets the table, p0 = T05 p5."""
        x5, y5 = self.map.apply(cam_px)
        T = np.asarray(T_base_link5, dtype=float)
        z5 = -(T[2, 0] * x5 + T[2, 1] * y5 + T[2, 3]) / T[2, 2]
        return (T @ np.array([x5, y5, z5, 1.0]))[:2]

    def pixel_of(self, table_xy_cm, T_base_link5: np.ndarray) -> np.ndarray:
        """The full-frame centred px that ``table_point`` maps onto base (x, y) cm
        ``table_xy_cm`` from pose ``T_base_link5``: its inverse (the map is affine in the
        pixel, so three pixels fix it)."""
        T = np.asarray(T_base_link5, dtype=float)
        o = self.table_point((0.0, 0.0), T)
        A = np.column_stack([self.table_point((1.0, 0.0), T) - o, self.table_point((0.0, 1.0), T) - o])
        return np.linalg.solve(A, np.asarray(table_xy_cm, dtype=float) - o)

    def pointer_target(self, cam_px, T_base_link5: np.ndarray) -> np.ndarray:
        """Base (x, y) cm for link 5's origin that puts the laser spot on the table point
        seen at ``cam_px``: the pointer is carried onto the object by a pure translation,
        which keeps the working pose's orientation (every working pose shares it)."""
        T = np.asarray(T_base_link5, dtype=float)
        return T[:2, 3] + self.table_point(cam_px, T) - self.table_point(self.laser_px, T)


def load_calibration(path: str | Path | None = None, spec=None) -> Calibration:
    """Read ``calibration.json`` (default ``results/calibration/`` under the current folder).
    ``spec``: the plant it is for; a calibration whose manifest (beside it) holds another
    plant is refused, since its map and laser pixel are that plant's."""
    path = Path(path) if path is not None else DEFAULT_DIR / CALIBRATION_FILE
    if not path.exists():
        raise CalibrationError(f"calibration file {path} not found; make it with `p5 calibrate` "
                               f"(or pass --calibration FILE)")
    if spec is not None:
        check_calibration_plant(path, spec)
    m, laser = _read_map(path)
    if not np.all(np.isfinite(m.coefficients)) or abs(np.linalg.det(m.matrix)) < 1e-12:
        raise CalibrationError(f"calibration file {path} holds an unusable map")
    return Calibration(m, laser, str(path))


#: calibration.json's map coefficients (Table 3.2's six numbers), in CameraToLink5's order.
COEFFICIENTS = ("a", "b", "x0", "c", "d", "y0")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _read_map(path: Path) -> tuple[CameraToLink5, np.ndarray]:
    """The map and the laser pixel of calibration file ``path``; CalibrationError saying
    what is wrong in the file's own terms when it is not a p5 calibration."""
    bad = f"calibration file {path} is corrupt or not a p5 calibration"
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"{bad}: not valid JSON (line {exc.lineno}, column {exc.colno})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{bad}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from None
    if not isinstance(data, dict):
        raise CalibrationError(f"{bad}: it must hold a JSON object with \"coefficients\" and \"laser_px\"")
    k = data.get("coefficients")
    if not isinstance(k, dict):
        raise CalibrationError(f"{bad}: \"coefficients\" must be an object of the numbers {', '.join(COEFFICIENTS)}")
    wrong = [n for n in COEFFICIENTS if not _number(k.get(n))]
    if wrong:
        raise CalibrationError(f"{bad}: \"coefficients\" lacks the number(s) {', '.join(wrong)} (it needs "
                               f"{', '.join(COEFFICIENTS)})")
    laser = data.get("laser_px")
    if not (isinstance(laser, list) and len(laser) == 2 and all(_number(v) for v in laser)):
        raise CalibrationError(f"{bad}: \"laser_px\" must be two numbers (the laser spot's X, Y in full-frame centred px)")
    return CameraToLink5(*(float(k[n]) for n in COEFFICIENTS)), np.array([float(v) for v in laser])


def check_calibration_plant(path: Path, spec) -> None:
    """CalibrationError when the manifest beside calibration ``path`` names a plant other
    than ``spec`` (faults aside); a calibration without a manifest is taken as it is."""
    from .plant.spec import plant_name, same_plant
    from .settings import shown_path

    man = Path(path).parent / "manifest.json"
    try:
        made = json.loads(man.read_text()).get("spec") if man.exists() else None
    except (ValueError, OSError):
        made = None
    if made is None or same_plant(made, spec.as_dict()):
        return
    this = plant_name(spec.as_dict()) or shown_path(spec.source)
    was = plant_name(made)
    instead = f", or run with --plant {was}" if was else ""
    raise CalibrationError(f"calibration file {path} was made on {f'the {was} plant' if was else 'another plant'}, "
                           f"not this run's ({this}): make this plant's with `p5 calibrate --plant {this}`{instead}")


def clear_calibration(out: Path) -> None:
    """Remove a finished or partial calibration from ``out`` (to start over)."""
    for name in (CALIBRATION_FILE, PARTIAL_FILE, "manifest.json"):
        (Path(out) / name).unlink(missing_ok=True)


# ------------------------------------------------------------- procedure
def _blob_centres(frame) -> list[np.ndarray] | None:
    """The cross-hairs centres (full-frame centred px) of every object in the frame, or
    None when it holds more than a frame can (UnusableFrame: snapped again)."""
    try:
        found = centres(frame.binary, method="crosshairs")
    except UnusableFrame:
        return None
    return [zoomed_to_centred(np.array(c)) for c in found]


def _count(blobs) -> str:
    return f"more than {MAX_OBJECTS}" if blobs is None else str(len(blobs))


#: Frames the calibration may snap per frame it needs (the laser's, each point's).
LASER_TRIES = 4


def measure_laser(spec, seed: int, frames: int = 5) -> tuple[np.ndarray, float]:
    """The laser spot's pixel (full-frame centred) at home with no object in view, and the sim s used."""
    from .plant import Plant, Static

    with Plant(seed=derive_seed(seed, "calibration-laser"), spec=spec) as plant:
        plant.place_object(Static(-500.0, 0.0))  # off the table: only the spot is in view
        plant.step(1.0)
        found, counts = [], []
        for _ in range(LASER_TRIES * frames):  # a frame whose noise hides the spot or adds a blob is snapped again
            blobs = _blob_centres(plant.snap())
            counts.append(_count(blobs))
            if blobs is not None and len(blobs) == 1:
                found.append(blobs[0])
                if len(found) == frames:
                    return np.mean(found, axis=0), plant.now
        raise CalibrationError(f"expected only the laser spot at home in {frames} of {len(counts)} frames, found "
                               f"it alone in {len(found)} (objects per frame: {', '.join(sorted(set(counts)))})")


def measure_point(spec, seed: int, index: int, object_xy, laser_xy, settle_s: float) -> dict:
    """One calibration point: move to object + offset, wait, snap, find the disk."""
    from .plant import Plant, Static

    off = RING_OFFSETS_CM[index]
    with Plant(seed=derive_seed(seed, "calibration-point", index), spec=spec) as plant:
        plant.place_object(Static(*object_xy))
        q = working_joints(object_xy[0] + off[0], object_xy[1] + off[1])
        res = plant.move_to(q)
        plant.step(settle_s)
        counts = []
        for _ in range(LASER_TRIES):  # a frame whose noise hides a blob or adds one is snapped again
            blobs = _blob_centres(plant.snap())
            counts.append(_count(blobs))
            if blobs is not None and len(blobs) == 2:
                break
        else:
            raise CalibrationError(f"point {index + 1}: expected the laser spot and the disk, found "
                                   f"{', '.join(map(str, counts))} objects in {len(counts)} frames")
        # tell the laser from the disk by the laser's known pixel
        d = [np.linalg.norm(b - laser_xy) for b in blobs]
        disk = blobs[int(np.argmax(d))]
        T_base_link5 = fk(q)  # the pose the program commanded
        p5 = np.linalg.inv(T_base_link5) @ np.array([object_xy[0], object_xy[1], 0.0, 1.0])
        return {"index": index, "offset_cm": off.tolist(), "camera_px": disk.round(4).tolist(),
                "link5_cm": p5[:2].round(6).tolist(), "move_s": round(res.duration_s, 4),
                "settled": res.settled, "sim_s": round(plant.now, 4)}


def run_calibration(out: Path, spec, seed: int = 0, object_xy=None, settle_s: float = 1.0,
                    points: int | None = None, stop_after: int | None = None, progress=None) -> AffineFit | None:
    """The thesis's procedure; writes ``calibration.json`` and ``manifest.json`` in ``out``.

    Resumes from ``calibration.partial.json`` when it exists with the same settings.
    ``points`` limits the run to the first N offsets (a reduced run, N >= 3);
    ``stop_after`` stops after measuring that many new points (tests of resume) and
    returns None.
    """
    t_wall = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    object_xy = tuple(spec.geometry.home_xyz_cm[:2]) if object_xy is None else tuple(object_xy)
    n = len(RING_OFFSETS_CM) if points is None else int(points)
    if not 3 <= n <= len(RING_OFFSETS_CM):
        raise CalibrationError(f"points must be between 3 and {len(RING_OFFSETS_CM)}, got {n}")
    settings = {"seed": seed, "object_xy_cm": list(object_xy), "settle_s": settle_s, "points": n,
                "plant": spec.digest()}
    partial_path = out / PARTIAL_FILE
    state = {"settings": settings, "laser_px": None, "points": [], "sim_s": 0.0}
    if partial_path.exists():
        saved = json.loads(partial_path.read_text())
        if saved.get("settings") != settings:
            raise CalibrationError(f"{partial_path} was made with other settings {saved.get('settings')}; "
                                   f"pass --force to start over")
        state = saved
    new = 0
    if state["laser_px"] is None:
        laser, sim = measure_laser(spec, seed)
        state["laser_px"] = laser.round(4).tolist()
        state["sim_s"] += sim
        write_json_atomic(partial_path, state)
    laser = np.array(state["laser_px"])
    done = {p["index"] for p in state["points"]}
    for i in range(n):
        if i in done:
            if progress:
                progress(1)
            continue
        if stop_after is not None and new >= stop_after:
            return None
        pt = measure_point(spec, seed, i, object_xy, laser, settle_s)
        state["points"].append(pt)
        state["sim_s"] += pt["sim_s"]
        write_json_atomic(partial_path, state)  # kept after every point, like the thesis program
        new += 1
        if progress:
            progress(1)
    pts = sorted(state["points"], key=lambda p: p["index"])
    fit = fit_affine([p["camera_px"] for p in pts], [p["link5_cm"] for p in pts])
    save_calibration(out / CALIBRATION_FILE, fit, laser, pts, {"settings": settings})
    write_json_atomic(out / "manifest.json", manifest(
        "calibration", seed, spec.as_dict(), {"ok": len(pts)}, state["sim_s"], time.perf_counter() - t_wall,
        settings=settings))
    partial_path.unlink()
    return fit


def ensure_calibration(out: Path, spec, seed: int = 0, resume: bool = False) -> Calibration:
    """The calibration in ``out``: made afresh, or with ``resume`` kept when finished (by the
    same plant) and continued from its partial data when interrupted."""
    out = Path(out)
    if resume and (out / CALIBRATION_FILE).exists() and (out / "manifest.json").exists():
        from .runner import made_by

        if not made_by(out, spec):  # another plant's calibration: made afresh
            resume = False
    if not (resume and (out / CALIBRATION_FILE).exists()):
        if not (resume and (out / PARTIAL_FILE).exists()):
            clear_calibration(out)
        run_calibration(out, spec, seed=seed)
    return load_calibration(out / CALIBRATION_FILE)


def base_error_cm(cal: Calibration, spec, seed: int, object_xy, robot_xy, settle_s: float = 1.0) -> float:
    """How far the calibration puts the disk from its true base position: move over
    ``robot_xy``, snap, carry the disk's pixel through the map and T05 (cm)."""
    from .plant import Plant, Static

    with Plant(seed=seed, spec=spec) as plant:
        plant.place_object(Static(*object_xy))
        q = working_joints(*robot_xy)
        plant.move_to(q)
        plant.step(settle_s)
        plant.laser_on = False
        blobs = _blob_centres(plant.snap())
        if blobs is None or len(blobs) != 1:
            raise CalibrationError(f"expected the disk alone in the frame, found {_count(blobs)} objects")
        p0 = cal.table_point(blobs[0], fk(q))
        return float(math.hypot(p0[0] - object_xy[0], p0[1] - object_xy[1]))
