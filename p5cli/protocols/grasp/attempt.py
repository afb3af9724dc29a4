"""One grasp attempt by visual servoing (the second source's Fig. 2), phase by phase.

The attempt runs the paper's phases on the grasp world (``scene.GraspScene``, a two-finger
hand on link 5):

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
the lift or the hold), ``unreachable``, and for the bar ``askew`` (lifted, but held across
its long side or a corner: the pads further apart than its short side plus ``askew_cm``).

An elongated object (the bar) is also turned: the wrist's roll (rz) brings its major axis
onto the image x axis, so the fingers, closing along link-5 y, come across its short side;
the camera's axes are then link 5's as the encoders give them, not the base's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...kinematics import UnreachableError, fk, joint_rates, working_joints
from ...plant import GraspScene, Plant
from ...plant.scene import Shape
from ...servo.loop import run_loop
from ...servo.control import DOWN, ControlLaw, FrameGap, TargetMotion, stability_measure, stream_twist
from ...servo.depth import InverseDepthEstimator, OutlineDepth
from ...servo.interaction import point_interaction
from ...servo.tracker import FeatureTracker, remove_impulses
from ...vision import find_blob, zoomed_to_centred
from .conditions import condition_spec, draw_conditions, draw_target
from .records import GraspRecord

PHASES = ("align", "coarse reach", "fine features", "fine reach", "grasp", "withdraw")


@dataclass
class Seen:
    """What one frame gives the law: the frame's period T (s), time since the start, the
    cleaned grey image, the blob, the centroid c (normalised), its distance from the axis
    (full-frame px) and the alignment tolerance at the current depth (px)."""

    T: float
    now: float
    grey: np.ndarray
    blob: tuple
    c: np.ndarray
    c_px: float
    tol_px: float


class GraspAttempt:
    """One attempt's state on ``plant``; ``run()`` returns its status."""

    def __init__(self, task, plant: Plant):
        self.task, self.s, self.plant = task, task.settings, plant
        spec, s = task.spec, task.settings
        self.spec, self.g = spec, spec.gripper
        self.trace: list[dict] = []
        self.f = plant.intrinsics.K_full[0, 0]
        self.w, self.h = plant.intrinsics.zoom_size
        self.drop = spec.mount.drop_cm
        self.z_goal = self.g.finger_length_cm - self.drop - s.grip_depth_cm
        self.z_floor = self.g.finger_length_cm + s.floor_margin_cm  # lowest link-5 command: the tips stay off the table
        self.p_cmd = np.array(spec.geometry.home_xyz_cm, dtype=float)
        self.q_cmd = working_joints(*self.p_cmd)  # the joint target streamed to the drive
        self.dt_frame = 1.0 / float(spec.camera.fps)
        self.z_ref = self.p_cmd[2] - self.drop  # the depth prior: objects lie on the table (the thesis's z = 0)
        self.z_lo, self.z_hi = 0.5 * self.z_goal, 2.0 * self.z_ref  # a depth estimate outside this is not used
        self.tracker = FeatureTracker(half=int(s.ssd_half), search=int(s.ssd_search),
                                      max_residual=float(s.ssd_max_residual))
        self.law = ControlLaw(np.eye(2), np.eye(2), int(s.delay))
        # depth (eqs 4.16-4.20) of the object's top from its outline: a point on the outline
        # at the equivalent radius a = sqrt(area / pi) from the centroid moves by
        # da = zeta a tz T as the camera approaches (the centroid's own motion cancels)
        self.depth = OutlineDepth(InverseDepthEstimator(1.0 / self.z_ref, s.depth_p0, s.depth_s, s.depth_noise))
        self.phase, self.status, self.t_grasp = "align", None, math.nan
        self.t0 = self.phase_t0 = plant.now
        self.settled = 0
        self.gap = FrameGap(s.max_missing_frames)
        # the feed-forward law: the target's own image velocity at the centroid (the servo's filter)
        self.motion = TargetMotion(s.target_q, s.target_r) if s.law == "feedforward" else None
        self.R = DOWN  # R_base_cam until the first frame gives the encoders'
        self.elongated, self.roll_err = False, 0.0
        self.grip_cm = math.nan  # the pads' gap once both touch the object
        self.sent = np.zeros(3)  # the camera twist last streamed (the law's and the feed-forward's)
        self.t_prev = self.p_prev = None
        self.contact_since = None

    # ------------------------------------------------------------- helpers
    def z_estimate(self) -> float:
        return float(self.depth.depth) if self.z_lo < self.depth.depth < self.z_hi else self.z_ref

    def select(self, grey, blob, fine: bool) -> bool:
        """New SSD features on the object (``fine``: in a central window of it); False when
        too few are found."""
        s = self.s
        r0, r1, c0, c1 = blob.box
        if fine:  # a central window of the object
            cc, cr = blob.centroid
            half = s.fine_window * 0.5 * min(r1 - r0, c1 - c0)
            r0, r1, c0, c1 = cr - half, cr + half, cc - half, cc + half
        pts = self.tracker.select(grey, (r0, r1, c0, c1), int(s.features), float(s.min_confidence),
                                  float(s.min_separation_px))
        return len(pts) >= int(s.min_features)

    def end(self, status: str | None) -> bool:
        """Stop the frame loop (with ``status``; None hands over to the withdraw)."""
        self.status = status
        return False

    def row(self, now: float, phase: str, c_px: float, z_est: float, n: int, stab: float, u) -> dict:
        plant = self.plant
        z_true = plant.camera_pose()[2, 3] - (plant.scene.object_pose_cm()[2, 3] + self.g.object_height_cm / 2)
        return {"t_s": round(now, 6), "phase": phase, "err_px": c_px, "z_est_cm": z_est, "z_true_cm": float(z_true),
                "features": n, "stability": stab, "u_x_cm_s": float(u[0]), "u_y_cm_s": float(u[1]),
                "u_z_cm_s": float(u[2])}

    def feedforward(self, T: float) -> np.ndarray:
        """The feed-forward law's lateral camera velocity (tx, ty): the object's estimated
        velocity on the table, the loop's delay ahead; zero for the paper's law."""
        if self.motion is None:
            return np.zeros(2)
        return self.motion.camera_command(int(self.s.delay) * T, self.R)

    # --------------------------------------------------------------- frames
    def look(self, frame) -> Seen | None:
        """Find the object in the frame, clean the SSD's window of impulses, update the depth
        from the outline; None for a frame without the object (the gap counts it, and may
        end the attempt as lost)."""
        s = self.s
        now = frame.t_s - self.t0
        T = frame.t_s - self.t_prev if self.t_prev is not None else self.dt_frame
        p_now = frame.T_base_link5[:3, 3]
        self.R = frame.T_base_link5[:3, :3]  # the camera's axes are link 5's (they turn with the wrist's roll)
        # the camera's actual velocity from the encoders, in its own axes
        v_cam = np.zeros(3) if self.p_prev is None else self.R.T @ (p_now - self.p_prev) / T
        blob = find_blob(frame.binary, int(s.min_area_px))
        if blob is None:
            if self.gap.missed():
                self.status = "lost"
            return None
        self.gap.seen()
        self.t_prev, self.p_prev = frame.t_s, p_now
        # the SSD works on a copy cleaned of impulse pixels around the object (the rest is unused)
        r0, r1, c0, c1 = blob.box
        m = int(s.ssd_search) + int(s.ssd_half) + 4
        grey = frame.grey.copy()
        if self.phase in ("coarse reach", "fine reach") or (self.phase == "align"
                                                            and self.settled + 1 >= int(s.settle_frames)):
            win = (slice(max(r0 - m, 0), r1 + m), slice(max(c0 - m, 0), c1 + m))
            grey[win] = remove_impulses(frame.grey[win])
        f = self.f
        a = math.sqrt(blob.area / math.pi) * 2.0 / f  # zoomed px -> full-frame px -> normalised
        self.depth.observe(a, v_cam[2], T)  # with the camera's measured approach since the last frame
        c = zoomed_to_centred(blob.centroid) / f
        if self.motion is not None:
            # a blob cut by the image's edge (close in) has its centroid pulled inwards: coast
            if r0 <= 0 or c0 <= 0 or r1 >= self.h or c1 >= self.w:
                self.motion.coast(T)
            else:
                self.motion.update(p_now[:2], c, self.z_estimate(), T, self.R)
        # the wrist's roll: an elongated object's major axis turned onto the image x axis, so
        # the fingers (closing along link-5 y) come across its short side; its image angle
        # turns at -rz as the camera rolls at rz about its axis
        angle, ratio = blob.orientation
        self.elongated = ratio > s.elongated_ratio
        self.roll_err = angle if self.elongated else 0.0
        c_px = float(np.hypot(*(c * f)))
        tol_px = s.align_tol_cm * f / self.z_estimate()  # the hand's play is metric: px at the current depth
        return Seen(T, now, grey, blob, c, c_px, tol_px)

    # ---------------------------------------------------------------- phases
    def reach(self, seen: Seen) -> tuple[bool, np.ndarray, float, float]:
        """Coarse and fine reach: the features' law on tx, ty, tz; the switch to fine
        features; the hand-over to the grasp.  Returns (go on, the camera twist, stability,
        depth used); the twist is the law's own array, so the speed limits applied to it
        later are what the law remembers having sent."""
        s, tracker, law = self.s, self.tracker, self.law
        u = np.zeros(3)
        pts = tracker.update(seen.grey)
        b = float(s.border_px)
        near_edge = len(pts) > 0 and bool(np.any(pts[:, 0] < b) or np.any(pts[:, 1] < b)
                                          or np.any(pts[:, 0] > self.h - b) or np.any(pts[:, 1] > self.w - b))
        big = (seen.blob.box[1] - seen.blob.box[0]) > s.fine_fill * self.h
        if self.phase == "coarse reach" and (near_edge or big):
            self.trace.append(self.row(seen.now, "fine features", seen.c_px, self.z_estimate(), len(pts), math.nan, u))
            self.phase = "fine reach"
            if not self.select(seen.grey, seen.blob, fine=True):
                return self.end("lost"), u, math.nan, math.nan
        elif len(pts) < int(s.min_features) or tracker.frames_since_selection >= int(
                s.reselect_fine if self.phase == "fine reach" else s.reselect_coarse):
            if not self.select(seen.grey, seen.blob, fine=self.phase == "fine reach"):
                return self.end("lost"), u, math.nan, math.nan
        pts = tracker.points
        f, T, c = self.f, seen.T, seen.c
        y = zoomed_to_centred(pts[:, ::-1]) / f  # (row, col) zoomed -> normalised (x, y)
        rel = y - y.mean(axis=0)
        z_est = self.z_estimate()  # every feature lies on the object's flat top: one depth
        L_pts = np.array([point_interaction(px, py, z_est)[:, :3] for px, py in y])
        L_rel = (L_pts - L_pts.mean(axis=0)).reshape(-1, 3)
        # partitioned: the centroid's rows act through tx, ty only and the approach is
        # left to the relative features (with its tz column, a moving object's steady lag
        # would make the law back away, since approaching magnifies the offset)
        L_c = point_interaction(c[0], c[1], z_est)[:, :3]
        L_c[:, 2] = 0.0
        J = T * np.vstack([L_c, L_rel])
        feat = np.concatenate([c, rel.ravel()])
        feat_des = np.concatenate([[0.0, 0.0], (rel * (z_est / self.z_goal)).ravel()])
        n = len(rel)
        law.Gw = np.diag([1.0, 1.0] + [1.0 / n] * (2 * n))
        jz = float(J[:, 2] @ law.Gw @ J[:, 2])
        law.Gl = np.diag([s.command_weight * (T / z_est) ** 2] * 2 + [s.reach_weight * jz])
        u = law.command(feat, feat_des, J)
        stab = stability_measure(J, law.Gw, law.Gl, on_range=True)
        ok = self.phase == "fine reach" and abs(z_est - self.z_goal) < s.depth_tol_cm and seen.c_px < seen.tol_px
        self.settled = self.settled + 1 if ok else 0
        if self.settled >= int(s.settle_frames):
            self.phase, self.phase_t0 = "grasp", self.plant.now
            law.history.clear()  # from three motions to two
            self.plant.gripper.close()
        elif self.plant.now - self.phase_t0 > s.reach_timeout_s:
            return self.end(f"timeout:{self.phase}"), u, stab, z_est
        return True, u, stab, z_est

    def centre(self, seen: Seen) -> tuple[bool, np.ndarray, float, float]:
        """Align and grasp: the centroid alone, on tx, ty; align hands over to the coarse
        reach, the grasp to the withdraw once both fingers have squeezed ``squeeze_s``.
        Returns as ``reach`` (here the law's command is copied into the twist)."""
        s, law, plant = self.s, self.law, self.plant
        u = np.zeros(3)
        c, T = seen.c, seen.T
        z_est = self.z_estimate()
        J = T * point_interaction(c[0], c[1], z_est)[:, :2]
        law.Gw, law.Gl = np.eye(2), np.eye(2) * s.command_weight * (T / z_est) ** 2
        u[:2] = law.command(c, np.zeros(2), J)
        stab = stability_measure(J, law.Gw, law.Gl)
        if self.phase == "align":
            self.settled = self.settled + 1 if seen.c_px < seen.tol_px and abs(self.roll_err) < s.roll_tol_rad else 0
            if self.settled >= int(s.settle_frames):
                self.settled = 0
                if not self.select(seen.grey, seen.blob, fine=False):
                    return self.end("lost"), u, stab, z_est
                self.phase, self.phase_t0 = "coarse reach", plant.now
                law.history.clear()  # from two motions to three
            elif plant.now - self.phase_t0 > s.align_timeout_s:
                return self.end("timeout:align"), u, stab, z_est
            return True, u, stab, z_est
        left, right = plant.gripper.contacts()
        if "object" in left and "object" in right:
            if self.contact_since is None:
                self.contact_since, self.t_grasp = plant.now, plant.now - self.t0
            if plant.now - self.contact_since >= s.squeeze_s:
                self.phase = "withdraw"
                self.grip_cm = 2.0 * self.g.open_half_gap_cm - float(sum(plant.gripper.travel_cm()))
                return self.end(None), u, stab, z_est
        elif min(plant.gripper.travel_cm()) > self.g.open_half_gap_cm - 0.05:
            return self.end("missed"), u, stab, z_est
        elif plant.now - self.phase_t0 > s.close_timeout_s:
            return self.end("timeout:grasp"), u, stab, z_est
        return True, u, stab, z_est

    def send(self, u: np.ndarray, T: float) -> bool:
        """The speed limits (lateral and approach apart: one norm would let the approach
        starve the centring), then the camera twist (in its own axes, turned into the base's
        by the camera's orientation; with the roll about its axis) to joint rates through
        the arm's Jacobian, integrated over the frame; never below the floor that keeps the
        tips off the table.  False when the target leaves the arm."""
        s = self.s
        # the feed-forward part is added here, not to the law's own array: the law's memory
        # of the commands in flight (its delay term) must hold only what it sent to correct
        # the error, or the target's motion the feed-forward cancels reads as a correction
        total = u.copy()
        total[:2] += self.feedforward(T)
        lat = float(np.hypot(total[0], total[1]))
        if lat > s.max_speed_cm_s:
            total[:2] *= s.max_speed_cm_s / lat
            u[:2] *= s.max_speed_cm_s / lat
        total[2] = u[2] = float(np.clip(u[2], -s.max_approach_cm_s, s.max_approach_cm_s))
        self.sent = total
        v_base = self.R @ total
        v_base[2] = max(v_base[2], (self.z_floor - self.p_cmd[2]) / T)
        rz = 0.0
        if self.phase in ("align", "coarse reach", "fine reach"):
            rz = float(np.clip(s.roll_gain * self.roll_err, -s.max_roll_rad_s, s.max_roll_rad_s))
        try:
            self.q_cmd = stream_twist(self.plant, self.q_cmd, v_base, T, self.R @ np.array([0.0, 0.0, rz]))
        except UnreachableError:
            return self.end("unreachable")
        self.p_cmd = fk(self.q_cmd)[:3, 3]
        return True

    # ------------------------------------------- the strategy of p5cli.servo.loop
    def command(self, seen: Seen):
        """The phase's law on this frame (``reach`` or ``centre``), then the hand's collision
        check: (twist, stability, depth used), or None when the phase ended the loop."""
        step = self.reach if self.phase in ("coarse reach", "fine reach") else self.centre
        go_on, u, stab, z_est = step(seen)
        if not go_on:
            return None
        if self.phase != "grasp":
            left, right = self.plant.gripper.contacts()
            if (left | right) & {"carrier", "table"}:
                self.status = "collision"
                return None
        return u, stab, z_est

    def stream(self, seen: Seen, command) -> bool:
        return self.send(command[0], seen.T)

    def record(self, seen: Seen, command) -> None:
        _, stab, z_est = command
        self.trace.append(self.row(seen.now, self.phase, seen.c_px, z_est,
                                   1 if self.phase in ("align", "grasp") else len(self.tracker.points), stab,
                                   self.sent))

    def run(self) -> str:
        """Frames until a phase ends the attempt (``run_loop``), then the withdraw; the
        attempt's status."""
        run_loop(self.plant, self)
        if self.status is None:  # withdraw: lift, then hold for hold_s; no vision needed
            self.status = self.withdraw()
            if self.status == "ok" and self.task.target == "bar" and \
                    self.grip_cm > min(self.s.bar_sides_cm) + self.s.askew_cm:
                self.status = "askew"  # lifted, but held across its long side or a corner
        return self.status

    def withdraw(self) -> str:
        """Lift ``lift_cm`` and hold: "ok" once the object has been ``lifted_cm`` above its
        resting place with both fingers on it for ``hold_s``; "dropped" otherwise."""
        s, plant = self.s, self.plant
        step = 1.0 / float(self.spec.camera.fps)
        rest_z = plant.scene.carrier_top_cm + self.g.object_height_cm / 2
        lifted = 0.0
        q = np.array(self.q_cmd, dtype=float)
        while lifted < s.lift_cm:  # straight up, through the Jacobian as in the reach
            dz = min(s.lift_cm - lifted, s.lift_speed_cm_s * step)
            q = q + joint_rates(q, [0.0, 0.0, dz])
            lifted += dz
            plant.command(q)
            plant.step(step)
        held_from = None
        t_end = plant.now + s.hold_s + 2.0  # the arm settles at the top, then the hold is timed
        while plant.now < t_end:
            plant.step(step)
            left, right = plant.gripper.contacts()
            held = (plant.scene.object_pose_cm()[2, 3] - rest_z > s.lifted_cm and "object" in left
                    and "object" in right)
            if held:
                held_from = plant.now if held_from is None else held_from
                if plant.now - held_from >= s.hold_s:
                    return "ok"
            elif held_from is not None:
                return "dropped"
        return "dropped"


def failed(status: str) -> bool:
    """An attempt that ended other than ok and not by an injected fault (those count in
    neither the rate nor the failures)."""
    return status != "ok" and not status.startswith("fault:")


def grasp_attempt(task) -> GraspRecord:
    """One grasp attempt (``GraspTask``): its conditions drawn, the object placed on its
    path, the phases, the withdraw; the attempt's record with its conditions, and every
    frame's row when ``keep_trace`` (the first attempt of a target) or when it failed (the
    experiment keeps the first failure's)."""
    rng = np.random.default_rng(task.seed)
    c = draw_conditions(task.target, rng, task.settings)
    if task.speed is not None:  # the speed sweep fixes the speed (and the law)
        c["speed"] = float(task.speed)
    if task.law is not None:
        task = replace(task, settings=replace(task.settings, law=task.law))
    spec = condition_spec(task.spec, c)
    shape = Shape("bar", "rectangle", sides_cm=tuple(task.settings.bar_sides_cm)) if task.target == "bar" else None
    with Plant(seed=task.seed, spec=spec, scene=GraspScene(shape=shape), recorder=task.recorder) as plant:
        plant.laser_on = False
        plant.step(0.5)
        plant.place_object(draw_target(spec, task.target, c, plant.now))
        plant.step(0.2)  # the puck settles on its carrier
        attempt = GraspAttempt(replace(task, spec=spec), plant)
        status = attempt.run()
        sim_s = plant.now
    keep = task.keep_trace or failed(status)
    return GraspRecord(trial=task.trial, seed=task.seed, target=task.target, status=status,
                       time_s=float(attempt.t_grasp) if status == "ok" else math.nan, phase_reached=attempt.phase,
                       frames=len(attempt.trace), sim_s=sim_s, grip_cm=attempt.grip_cm, **c, law=task.settings.law,
                       trace=attempt.trace if keep else [])
