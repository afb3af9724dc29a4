"""The wrist camera: pinhole intrinsics, PyBullet rendering, vidicon noise, threshold.

Thesis ch. II (pp. 22-30): a vidicon on link 5 looking straight down; the frame buffer
holds 512 x 480 active pixels, and the "zoom" mode halves both axes so the whole field
is acquired as a 256 x 240 image.  The input look-up table thresholds the grey image to
a binary one.

Pixel coordinates here are *pixel-index* coordinates: x = column, y = row, origin at the
top-left pixel's centre (the convention of Table 4.1).  ``K_zoom`` maps a point in the
camera's optical frame (x right = link-5 x, y down = link-5 y, z along the optical axis,
in cm) to those coordinates.  The OpenGL matrices PyBullet wants are built from K here
(PyBullet has no camera model of its own).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spec import PlantSpec

M_PER_CM = 0.01


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of the full frame and of the zoomed frame the system acquires.

    ``fx_full`` = px_per_cm_full x camera height above the table (cm), so the table at
    the working height is imaged at ``px_per_cm_full`` full-frame px per cm.
    """

    K_full: np.ndarray
    K_zoom: np.ndarray
    full_size: tuple[int, int]
    zoom_size: tuple[int, int]
    near_cm: float
    far_cm: float

    @classmethod
    def from_spec(cls, spec: PlantSpec) -> "Intrinsics":
        cam = spec.camera
        w_full, h_full = (int(v) for v in cam.full_size_px)
        zoom = int(cam.zoom)
        height_cm = spec.geometry.home_xyz_cm[2] - spec.mount.drop_cm
        f_full = cam.px_per_cm_full * height_cm
        # pixel-index convention: pixel i's centre is at coordinate i
        K_full = np.array([[f_full, 0.0, (w_full - 1) / 2], [0.0, f_full, (h_full - 1) / 2], [0, 0, 1.0]])
        w_z, h_z = w_full // zoom, h_full // zoom
        # zoomed pixel j covers full pixels zoom*j .. zoom*j + zoom - 1
        K_zoom = np.array([[f_full / zoom, 0.0, (w_z - 1) / 2], [0.0, f_full / zoom, (h_z - 1) / 2], [0, 0, 1.0]])
        return cls(K_full, K_zoom, (w_full, h_full), (w_z, h_z), cam.near_cm, cam.far_cm)

    def project(self, p_cam_cm, zoomed: bool = True) -> np.ndarray:
        """Pixel (x, y) of a point (or (N, 3) points) in the optical frame, cm."""
        K = self.K_zoom if zoomed else self.K_full
        p = np.atleast_2d(np.asarray(p_cam_cm, dtype=float))
        uv = (K @ p.T).T
        out = uv[:, :2] / uv[:, 2:3]
        return out[0] if np.ndim(p_cam_cm) == 1 else out

    def gl_projection(self) -> list[float]:
        """OpenGL projection for the zoomed image, column-major, as PyBullet expects."""
        (w, h), K = self.zoom_size, self.K_zoom
        n, f = self.near_cm * M_PER_CM, self.far_cm * M_PER_CM
        # PyBullet's TinyRenderer samples pixel (col, row) at GL window point (col, H - row)
        # (a corner, not the centre): measured, and pinned by tests/test_camera.py.
        cx_edge, cy_edge = K[0, 2], K[1, 2] + 1.0
        P = np.array(
            [
                [2 * K[0, 0] / w, 0.0, 1 - 2 * cx_edge / w, 0.0],
                [0.0, 2 * K[1, 1] / h, 2 * cy_edge / h - 1, 0.0],
                [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )
        return P.T.flatten().tolist()


# OpenCV optical frame (y down, z forward) to OpenGL camera frame (y up, z backward).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def gl_view(T_world_cam_m: np.ndarray) -> list[float]:
    """OpenGL view matrix (column-major) for an optical frame pose in metres."""
    T_gl_world = np.linalg.inv(T_world_cam_m @ _CV_TO_GL)
    return T_gl_world.T.flatten().tolist()


def rgb_to_grey(rgba: np.ndarray) -> np.ndarray:
    """Luminance of an (H, W, 3 or 4) uint8 image, float grey levels 0-255 (vidicon response)."""
    rgb = rgba[..., :3].astype(np.float64)
    return rgb @ np.array([0.299, 0.587, 0.114])


class Vidicon:
    """Grey levels with the vidicon's noise, then the input-LUT threshold (pp. 24-27).

    Read noise is Gaussian per pixel; impulse noise sets a sparse random set of pixels to
    black or white (the isolated noise pixels the thesis's 4-pixel chord rule and Fig 5.1's
    averaging window are there to reject).  ``rng`` is the plant's seeded camera stream.
    """

    def __init__(self, spec: PlantSpec, rng: np.random.Generator):
        cam = spec.camera
        self.read_noise = float(cam.read_noise_grey)
        self.impulse_prob = float(cam.impulse_prob)
        self.threshold = float(cam.threshold_grey)
        self.rng = rng

    def expose(self, grey: np.ndarray) -> np.ndarray:
        """Noisy uint8 grey frame from a clean float grey frame."""
        g = grey + self.rng.normal(0.0, self.read_noise, grey.shape) if self.read_noise > 0 else grey.copy()
        if self.impulse_prob > 0:
            hit = self.rng.random(grey.shape) < self.impulse_prob
            white = self.rng.random(grey.shape) < 0.5
            g[hit & white] = 255.0
            g[hit & ~white] = 0.0
        return np.clip(np.rint(g), 0, 255).astype(np.uint8)

    def binarise(self, grey_u8: np.ndarray) -> np.ndarray:
        """The input LUT: above threshold -> object (True), else background."""
        return grey_u8 > self.threshold
