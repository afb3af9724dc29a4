"""The servo loop on the plant: the laser pointer driven onto the disk, frame by frame.

Features: the disk's area centroid, in normalised coordinates x = (u - cx)/fx of the
full frame (the camera model the controller knows); desired: the laser spot's pixel from
the calibration.  The P-5's camera points down, and one point fixes two motions: the law
(eq 4.13) runs on the tx, ty columns of L with the estimated depth; the command, a camera
velocity (camera x = base x, camera y = base -y), becomes joint rates through the arm's
Jacobian (``kinematics.joint_rates``), integrated over the frame into the next joint
target and streamed to the drive, which keeps moving while the next frame is taken.
"""

from __future__ import annotations

import math

import numpy as np

from ..calibration import Calibration
from ..kinematics import UnreachableError, fk, working_joints
from ..plant import Plant, PlantSpec, Static
from ..plant.targets import thesis_circular, thesis_linear
from ..vision import centres, zoomed_to_centred
from .control import ControlLaw, FrameGap, stability_measure, stream_twist
from .depth import InverseDepthEstimator
from .interaction import point_interaction

#: "linear" moves along base x (Table 4.2's pure-x row), "linear-y" along y.
TARGETS = ("static", "linear", "linear-y", "circular")


def _target(spec: PlantSpec, kind: str, t0: float):
    hx, hy = spec.geometry.home_xyz_cm[:2]
    if kind == "static":
        return Static(hx + 4.0, hy - 3.0)
    if kind == "linear":
        return thesis_linear(spec, "x", (hx - 8.0, hy + 2.0), 1.0, t0)
    if kind == "linear-y":
        return thesis_linear(spec, "y", (hx + 2.0, hy - 8.0), 1.0, t0)
    if kind == "circular":
        return thesis_circular(spec, 0.0, t0)
    raise ValueError(f"unknown servo target {kind!r}; choose from {', '.join(TARGETS)}")


def servo_run(task: dict) -> dict:
    """One servo run: ``task`` keys spec, calibration, seed, target and experiments/servo.toml's."""
    from ..protocols.intercept import calibration_from_task

    spec = PlantSpec(task["spec"], "<task>")
    cal: Calibration = calibration_from_task(task["calibration"])
    K = None
    rows = []
    with Plant(seed=task["seed"], spec=spec) as plant:
        K = plant.intrinsics.K_full
        f = K[0, 0]  # full-frame px; image coordinates are already centred
        plant.laser_on = False
        plant.step(1.0)
        plant.place_object(_target(spec, task["target"], plant.now))
        # desired feature: the laser pixel (full-frame centred px) in normalised coordinates
        X_l, Y_l = cal.laser_px
        y_des = np.array([X_l / f, Y_l / f])
        # G_l relative to J^T J at the working depth and the frame rate: a weight of 1 takes
        # half the remaining error per frame
        z0 = spec.geometry.home_xyz_cm[2] - spec.mount.drop_cm
        gl = task["command_weight"] * (1.0 / (float(spec.camera.fps) * z0)) ** 2
        law = ControlLaw(np.eye(2), np.eye(2) * gl, int(task["delay"]))
        depth = InverseDepthEstimator(1.0 / task["depth0_cm"], task["depth_p0"], task["depth_s"], task["depth_noise"])
        q_cmd = working_joints(*spec.geometry.home_xyz_cm)  # the joint target streamed to the drive
        t_prev, y_prev, p_prev = None, None, None
        t_end = plant.now + task["duration_s"]
        t_start = plant.now
        status = "ok"
        gap = FrameGap(task["max_missing_frames"])
        while plant.now < t_end:
            frame = plant.snap()
            found = centres(frame.binary, method="moments")
            if not found:
                if gap.missed():
                    status = "lost"
                    break
                continue
            gap.seen()
            X, Y = zoomed_to_centred(np.array(found[0]))
            y = np.array([X / f, Y / f])
            T = frame.t_s - t_prev if t_prev is not None else 1.0 / 30
            p_now = frame.T_base_link5[:3, 3]
            if y_prev is not None:
                # the displacement since the last frame, with the camera's actual motion from the
                # encoders (the drive lags the commands): camera axes x = base x, y = -base y
                v_base = (p_now - p_prev) / T
                depth.update(y_prev[0], y_prev[1], y - y_prev, [v_base[0], -v_base[1], -v_base[2]], np.zeros(3), T)
            Z = depth.depth if math.isfinite(depth.depth) and depth.depth > 1.0 else task["depth0_cm"]
            J = T * point_interaction(y[0], y[1], Z)[:, :2]
            u = law.command(y, y_des, J)
            speed = float(np.hypot(*u))
            if speed > task["max_speed_cm_s"]:
                u = u * task["max_speed_cm_s"] / speed
            # the camera twist (camera x = base x, y = -base y) to joint rates through the arm's
            # Jacobian, integrated over the frame into the next joint target
            try:
                q_cmd = stream_twist(plant, q_cmd, [u[0], -u[1], 0.0], T)
            except UnreachableError:
                status = "unreachable"
                break
            xy_cmd = fk(q_cmd)[:2, 3]
            err = (np.array([X, Y]) - cal.laser_px)
            rows.append({"t_s": round(frame.t_s - t_start, 6), "err_x_px": err[0], "err_y_px": err[1],
                         "err_px": float(np.hypot(*err)), "u_x_cm_s": u[0], "u_y_cm_s": u[1], "depth_est_cm": Z,
                         "stability": stability_measure(J, law.Gw, law.Gl), "cmd_x_cm": xy_cmd[0],
                         "cmd_y_cm": xy_cmd[1]})
            t_prev, y_prev, p_prev = frame.t_s, y, p_now
        sim_s = plant.now
    return {"rows": rows, "status": status, "sim_s": sim_s, "target": task["target"], "seed": task["seed"]}
