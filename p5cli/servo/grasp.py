"""Grasping a static or moving object by visual servoing (digest/servoing.md, Fig. 2).

One attempt runs the paper's phases on the grasp plant (``Plant(gripper=True)``):

1. ``align``: the optical axis through the object's centroid (the filled blob's area
   centroid), the eq 4.13 law on tx, ty, at the working height.
2. ``coarse reach``: SSD features selected on the whole object; the law on the centroid
   and the features' positions relative to their mean (tx, ty, tz columns) drives every
   feature to where it would be with the centroid on the axis and the object's top at the
   grasp depth Z_goal: y_des,i = (y_i - c) Z / Z_goal.  The depth Z comes from the
   inverse-depth estimator (eqs 4.16-4.20) run on the object's outline (a point at the
   blob's equivalent radius from the centroid, so the object's own translation cancels),
   with the camera's actual approach from the encoders.  Features are reselected
   periodically and when too few survive.
3. ``fine features``: when a coarse feature nears the image border or the object fills
   ``fine_fill`` of the frame, new features are selected in a central window of the object.
4. ``fine reach``: the same law on the fine features, reselected more often, until the
   top is at Z_goal and the centroid on the axis.
5. ``grasp``: the fingers close on contact while the law keeps the object centred (tx, ty).
6. ``withdraw``: lift; the attempt succeeds when the object is off its carrier and held
   for ``hold_s`` (1 s).

Z_goal is the hand's geometry: the fingertips sit ``finger_length_cm - drop_cm`` below the
lens and should close ``grip_depth_cm`` below the object's top.  The controller knows its
own geometry and the table plane (a floor for the fingertips), not the object's height.

Failures are classified by the phase they end and how: ``lost`` (object or features out of
view), ``timeout:PHASE``, ``collision`` (a finger touched the carrier or table before the
grasp), ``missed`` (the fingers shut without the object), ``dropped`` (it slipped during
the lift or the hold), ``unreachable``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ..kinematics import UnreachableError, fk, joint_rates, working_joints
from ..plant import Plant, PlantSpec, Static
from ..plant.targets import thesis_circular, thesis_linear
from ..vision import zoomed_to_centred
from .control import ControlLaw, FrameGap, stability_measure, stream_twist
from .depth import InverseDepthEstimator
from .interaction import point_interaction
from .tracker import FeatureTracker, remove_impulses

TARGETS = ("static", "linear", "circular")
PHASES = ("align", "coarse reach", "fine features", "fine reach", "grasp", "withdraw")


def draw_target(spec: PlantSpec, kind: str, rng: np.random.Generator, t0: float, box_cm: float):
    """The attempt's object motion from ``rng``: a static place in a ``box_cm`` square
    around home, a linear start beside home moving along x or y at the thesis's speed, or a
    start phase on the thesis's circle."""
    hx, hy = spec.geometry.home_xyz_cm[:2]
    if kind == "static":
        dx, dy = rng.uniform(-box_cm / 2, box_cm / 2, 2)
        return Static(hx + dx, hy + dy)
    if kind == "linear":
        axis = ("x", "y")[int(rng.integers(2))]
        direction = float(rng.choice([-1.0, 1.0]))
        off = rng.uniform(-box_cm / 2, box_cm / 2, 2)
        start = np.array([hx, hy]) + off
        k = 0 if axis == "x" else 1
        start[k] = (hx, hy)[k] - direction * 4.0 + off[k] * 0.3  # starts behind home, crosses it
        return thesis_linear(spec, axis, start, direction, t0)
    if kind == "circular":
        return thesis_circular(spec, float(rng.uniform(0.0, 2.0 * math.pi)), t0)
    raise ValueError(f"unknown grasp target {kind!r}; choose from {', '.join(TARGETS)}")


def _blob(binary: np.ndarray, min_area: int):
    """The largest white component with its holes (the texture dots) filled: centroid
    (col, row) zoomed px, area px, bounding box (r0, r1, c0, c1); None if none."""
    lab, n = ndimage.label(binary)
    if n == 0:
        return None
    areas = np.bincount(lab.ravel())[1:]
    k = int(np.argmax(areas)) + 1
    if areas[k - 1] < min_area:
        return None
    mask = ndimage.binary_fill_holes(lab == k)
    rows, cols = np.nonzero(mask)
    return (np.array([cols.mean(), rows.mean()]), int(mask.sum()),
            (int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1))


def _phase_row(plant: Plant, spec: PlantSpec, now: float, phase: str, c_px: float, z_est: float, n: int,
               stab: float, u) -> dict:
    g = spec.gripper
    z_true = plant.camera_pose()[2, 3] - (plant.object_pose_cm()[2, 3] + g.object_height_cm / 2)
    return {"t_s": round(now, 6), "phase": phase, "err_px": c_px, "z_est_cm": z_est, "z_true_cm": float(z_true),
            "features": n, "stability": stab, "u_x_cm_s": float(u[0]), "u_y_cm_s": float(u[1]),
            "u_z_cm_s": float(u[2])}


def grasp_attempt(task: dict) -> dict:
    """One grasp attempt: ``task`` has spec, seed, trial, target and experiments/grasp.toml's keys.

    The law (eq 4.13) runs on a feature vector of the object's centroid c (2) and the
    tracked features' positions relative to their mean (2n), a linear change of the
    stacked points, so its interaction matrix is [L_c; L_i - mean_j L_j] on the tx, ty,
    tz columns.  Desired: c = 0 and rel_i scaled by Z_i / Z_goal.  G_l = diag(g_xy, g_xy,
    g_z) with g_xy = command_weight (T / Z)^2 (half the centring error per frame, as the
    servo) and g_z = reach_weight |J_z|^2 (1 / (1 + reach_weight) of the depth error).
    """
    spec = PlantSpec(task["spec"], "<task>")
    g = spec.gripper
    rng = np.random.default_rng(task["seed"])
    trace: list[dict] = []
    with Plant(seed=task["seed"], spec=spec, gripper=True) as plant:
        plant.laser_on = False
        plant.step(0.5)
        plant.place_object(draw_target(spec, task["target"], rng, plant.now, task["start_box_cm"]))
        plant.step(0.2)  # the puck settles on its carrier
        f = plant.intrinsics.K_full[0, 0]
        w, h = plant.intrinsics.zoom_size
        drop = spec.mount.drop_cm
        z_goal = g.finger_length_cm - drop - task["grip_depth_cm"]
        z_floor = g.finger_length_cm + task["floor_margin_cm"]  # lowest link-5 command: the tips stay off the table
        p_cmd = np.array(spec.geometry.home_xyz_cm, dtype=float)
        q_cmd = working_joints(*p_cmd)  # the joint target streamed to the drive
        dt_frame = 1.0 / float(spec.camera.fps)
        z_ref = p_cmd[2] - drop  # the depth prior: objects lie on the table (the thesis's z = 0)
        z_lo, z_hi = 0.5 * z_goal, 2.0 * z_ref  # a depth estimate outside this is not used
        tracker = FeatureTracker(half=int(task["ssd_half"]), search=int(task["ssd_search"]),
                                 max_residual=float(task["ssd_max_residual"]))
        law = ControlLaw(np.eye(2), np.eye(2), int(task["delay"]))
        # depth (eqs 4.16-4.20) of the object's top from its outline: a point on the outline
        # at the equivalent radius a = sqrt(area / pi) from the centroid moves by
        # da = zeta a tz T as the camera approaches (the centroid's own motion cancels)
        depth = InverseDepthEstimator(1.0 / z_ref, task["depth_p0"], task["depth_s"], task["depth_noise"])
        a_prev = None
        phase, status, t_grasp = "align", None, math.nan
        t0 = phase_t0 = plant.now
        settled = 0
        gap = FrameGap(task["max_missing_frames"])
        t_prev = p_prev = None
        contact_since = None

        def z_estimate() -> float:
            return float(depth.depth) if z_lo < depth.depth < z_hi else z_ref

        def select(grey, blob, fine: bool) -> bool:
            r0, r1, c0, c1 = blob[2]
            if fine:  # a central window of the object
                cc, cr = blob[0]
                half = task["fine_window"] * 0.5 * min(r1 - r0, c1 - c0)
                r0, r1, c0, c1 = cr - half, cr + half, cc - half, cc + half
            pts = tracker.select(grey, (r0, r1, c0, c1), int(task["features"]), float(task["min_confidence"]),
                                 float(task["min_separation_px"]))
            return len(pts) >= int(task["min_features"])

        while status is None:
            frame = plant.snap()
            now = frame.t_s - t0
            T = frame.t_s - t_prev if t_prev is not None else dt_frame
            p_now = frame.T_base_link5[:3, 3]
            # the camera's actual velocity from the encoders (x = base x, y = -base y, z = -base z)
            v_cam = np.zeros(3) if p_prev is None else np.array([1.0, -1.0, -1.0]) * (p_now - p_prev) / T
            blob = _blob(frame.binary, int(task["min_area_px"]))
            if blob is None:
                if gap.missed():
                    status = "lost"
                    break
                continue
            gap.seen()
            t_prev, p_prev = frame.t_s, p_now
            # the SSD works on a copy cleaned of impulse pixels around the object (the rest is unused)
            r0, r1, c0, c1 = blob[2]
            m = int(task["ssd_search"]) + int(task["ssd_half"]) + 4
            grey = frame.grey.copy()
            if phase in ("coarse reach", "fine reach") or (phase == "align" and settled + 1 >= int(task["settle_frames"])):
                win = (slice(max(r0 - m, 0), r1 + m), slice(max(c0 - m, 0), c1 + m))
                grey[win] = remove_impulses(frame.grey[win])
            a = math.sqrt(blob[1] / math.pi) * 2.0 / f  # zoomed px -> full-frame px -> normalised
            depth.advance(v_cam[2] * T)  # the camera's measured approach since the last frame
            if a_prev is not None:
                depth.update(a_prev, 0.0, [a - a_prev, 0.0], [0.0, 0.0, v_cam[2]], np.zeros(3), T)
            a_prev = a
            c = zoomed_to_centred(blob[0]) / f
            c_px = float(np.hypot(*(c * f)))
            tol_px = task["align_tol_cm"] * f / z_estimate()  # the hand's play is metric: px at the current depth
            u = np.zeros(3)
            stab = math.nan
            if phase in ("coarse reach", "fine reach"):
                pts = tracker.update(grey)
                b = float(task["border_px"])
                near_edge = len(pts) > 0 and bool(np.any(pts[:, 0] < b) or np.any(pts[:, 1] < b)
                                                  or np.any(pts[:, 0] > h - b) or np.any(pts[:, 1] > w - b))
                big = (blob[2][1] - blob[2][0]) > task["fine_fill"] * h
                if phase == "coarse reach" and (near_edge or big):
                    trace.append(_phase_row(plant, spec, now, "fine features", c_px, z_estimate(), len(pts), stab, u))
                    phase = "fine reach"
                    if not select(grey, blob, fine=True):
                        status = "lost"
                        break
                elif len(pts) < int(task["min_features"]) or tracker.frames_since_selection >= int(
                        task["reselect_fine" if phase == "fine reach" else "reselect_coarse"]):
                    if not select(grey, blob, fine=phase == "fine reach"):
                        status = "lost"
                        break
                pts = tracker.points
                y = zoomed_to_centred(pts[:, ::-1]) / f  # (row, col) zoomed -> normalised (x, y)
                rel = y - y.mean(axis=0)
                z_est = z_estimate()  # every feature lies on the object's flat top: one depth
                L_pts = np.array([point_interaction(px, py, z_est)[:, :3] for px, py in y])
                L_rel = (L_pts - L_pts.mean(axis=0)).reshape(-1, 3)
                # partitioned: the centroid's rows act through tx, ty only and the approach is
                # left to the relative features (with its tz column, a moving object's steady lag
                # would make the law back away, since approaching magnifies the offset)
                L_c = point_interaction(c[0], c[1], z_est)[:, :3]
                L_c[:, 2] = 0.0
                J = T * np.vstack([L_c, L_rel])
                s = np.concatenate([c, rel.ravel()])
                s_des = np.concatenate([[0.0, 0.0], (rel * (z_est / z_goal)).ravel()])
                n = len(rel)
                law.Gw = np.diag([1.0, 1.0] + [1.0 / n] * (2 * n))
                jz = float(J[:, 2] @ law.Gw @ J[:, 2])
                law.Gl = np.diag([task["command_weight"] * (T / z_est) ** 2] * 2 + [task["reach_weight"] * jz])
                u = law.command(s, s_des, J)
                stab = stability_measure(J, law.Gw, law.Gl, on_range=True)
                ok = phase == "fine reach" and abs(z_est - z_goal) < task["depth_tol_cm"] and c_px < tol_px
                settled = settled + 1 if ok else 0
                if settled >= int(task["settle_frames"]):
                    phase, phase_t0 = "grasp", plant.now
                    law.history.clear()  # from three motions to two
                    plant.close_gripper()
                elif plant.now - phase_t0 > task["reach_timeout_s"]:
                    status = f"timeout:{phase}"
                    break
            else:  # align and grasp: the centroid alone, on tx, ty
                z_est = z_estimate()
                J = T * point_interaction(c[0], c[1], z_est)[:, :2]
                law.Gw, law.Gl = np.eye(2), np.eye(2) * task["command_weight"] * (T / z_est) ** 2
                u[:2] = law.command(c, np.zeros(2), J)
                stab = stability_measure(J, law.Gw, law.Gl)
                if phase == "align":
                    settled = settled + 1 if c_px < tol_px else 0
                    if settled >= int(task["settle_frames"]):
                        settled = 0
                        if not select(grey, blob, fine=False):
                            status = "lost"
                            break
                        phase, phase_t0 = "coarse reach", plant.now
                        law.history.clear()  # from two motions to three
                    elif plant.now - phase_t0 > task["align_timeout_s"]:
                        status = "timeout:align"
                        break
                else:
                    left, right = plant.finger_contacts()
                    if "object" in left and "object" in right:
                        if contact_since is None:
                            contact_since, t_grasp = plant.now, plant.now - t0
                        if plant.now - contact_since >= task["squeeze_s"]:
                            phase = "withdraw"
                            break
                    elif min(plant.finger_travel_cm()) > g.open_half_gap_cm - 0.05:
                        status = "missed"
                        break
                    elif plant.now - phase_t0 > task["close_timeout_s"]:
                        status = "timeout:grasp"
                        break
            if phase != "grasp":
                left, right = plant.finger_contacts()
                if (left | right) & {"carrier", "table"}:
                    status = "collision"
                    break
            # speed limits, lateral and approach apart (one norm would let the approach starve the centring)
            lat = float(np.hypot(u[0], u[1]))
            if lat > task["max_speed_cm_s"]:
                u[:2] *= task["max_speed_cm_s"] / lat
            u[2] = float(np.clip(u[2], -task["max_approach_cm_s"], task["max_approach_cm_s"]))
            # the camera twist to joint rates through the arm's Jacobian (camera x, y, z = base x,
            # -y, -z), integrated over the frame; never below the floor that keeps the tips off the table
            v_base = np.array([u[0], -u[1], -u[2]])
            v_base[2] = max(v_base[2], (z_floor - p_cmd[2]) / T)
            try:
                q_cmd = stream_twist(plant, q_cmd, v_base, T)
            except UnreachableError:
                status = "unreachable"
                break
            p_cmd = fk(q_cmd)[:3, 3]
            trace.append(_phase_row(plant, spec, now, phase, c_px, z_est,
                                    1 if phase in ("align", "grasp") else len(tracker.points), stab, u))
        if status is None:  # withdraw: lift, then hold for hold_s; no vision needed
            status = _withdraw(plant, spec, task, q_cmd)
        sim_s = plant.now
    return {"trial": task["trial"], "seed": task["seed"], "target": task["target"], "status": status,
            "time_s": float(t_grasp) if status == "ok" else math.nan, "phase_reached": phase,
            "frames": len(trace), "sim_s": sim_s, "trace": trace if task.get("keep_trace") else []}


def _withdraw(plant: Plant, spec: PlantSpec, task: dict, q_cmd: np.ndarray) -> str:
    """Lift ``lift_cm`` and hold: "ok" once the object has been ``lifted_cm`` above its
    resting place with both fingers on it for ``hold_s``; "dropped" otherwise."""
    g = spec.gripper
    step = 1.0 / float(spec.camera.fps)
    rest_z = plant.carrier_top_cm + g.object_height_cm / 2
    lifted = 0.0
    q = np.array(q_cmd, dtype=float)
    while lifted < task["lift_cm"]:  # straight up, through the Jacobian as in the reach
        dz = min(task["lift_cm"] - lifted, task["lift_speed_cm_s"] * step)
        q = q + joint_rates(q, [0.0, 0.0, dz])
        lifted += dz
        plant.command(q)
        plant.step(step)
    held_from = None
    t_end = plant.now + task["hold_s"] + 2.0  # the arm settles at the top, then the hold is timed
    while plant.now < t_end:
        plant.step(step)
        left, right = plant.finger_contacts()
        held = plant.object_pose_cm()[2, 3] - rest_z > task["lifted_cm"] and "object" in left and "object" in right
        if held:
            held_from = plant.now if held_from is None else held_from
            if plant.now - held_from >= task["hold_s"]:
                return "ok"
        elif held_from is not None:
            return "dropped"
    return "dropped"
