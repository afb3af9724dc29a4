"""The P-5's drives and the CAMAC front end (thesis pp. 59-62), plus the compliant mount.

Two loops, as on the real arm:

1. The CAMAC loop, every ``controller.tick_s``: joint targets are encoder counts
   (zero at Table 3.1's home angles).  With e_i the count error of joint i and
   E = max_i |e_i|, every joint is sent the velocity

       v_i = v_max * e_i / E

   so all joints arrive together: the ratio law of p. 60, "applied repetitively as the
   move progresses", the leading joint at the settable maximum velocity until the move
   is complete, E <= ``tolerance_counts`` (the settable completion tolerance).  Then the
   CAMAC commands zero velocity and the drives coast to a stop through their velocity
   loops' lag: the overshoot and the ring "at the conclusion of the move" (ch. IV) are
   the drive's, and where in the tolerance window the move ended sets where the arm
   stops.  ``ramp_rad`` > 0 adds a slow-down zone, v_i scaled by min(1, E / E_ramp), an
   option the thesis does not describe (off in plant.toml).
   While holding (``controller.hold``): "tolerance" (the default), the completion test
   applied repetitively: a joint that creeps out of the tolerance is driven back by the
   same law until E <= ``tolerance_counts`` again (a slow sawtooth, and the overshoot of
   each correction); "deadband", the same but back to within ``hold_tolerance_counts``
   (hysteresis); "continuous" (needs ``ramp_rad`` > 0), the law acts on every count of
   error, a smooth proportional hold v_i = (v_max / E_ramp) e_i.
2. The analogue drive, every physics step: a tachometer velocity loop with integral
   action, torque clipped at the motor's limit,

       tau_i = Kp_i (v_i - (qdot_i + b_i)) + Ki_i * integral(...)

   with gains set from each joint's inertia at home so every joint has the same
   bandwidth (with gears the rotor's inertia included).  b_i is the tachometer's slowly
   wandering offset (``Smooth``: band-limited, so a held pose drifts on a smooth curve).

With gears (plant.toml [play] model = "gear") the encoders and tachometers are on the
motors: each joint's rotor is a disk on an axle of its own in the URDF's base (``urdf``),
driven by the drive's torque and coupled to its link by the gear's torque,

    tau_gear = -k (delta -+ h) - c delta_dot   outside the dead band |delta| <= h, else 0

with delta the link's angle minus the rotor's and h half the backlash; the link gets
tau_gear and the rotor -tau_gear (PyBullet integrates both).  So a move ends where the
encoders say and the link where the gears let it.  Without gears ("rigid") the encoders
are on the links.

Each encoder may wander slowly against its link (``disturbance.hold_wander_std_rad``, a
band-limited process over minutes, ``Smooth``; off at 0): the CAMAC sees its drive's side plus
the wander, so a held pose moves while its counts stand still.

The camera bracket hangs on two revolute joints driven as a spring-damper about a
slowly drifting rest angle, shaken by broadband motor vibration:

    tau_m = -k (q_m - q_rest(t)) - c qdot_m + I_m * a_vib(t)

(q_rest a ``Smooth`` process, a_vib white per CAMAC tick.)

PyBullet integrates everything; nothing here sets a position except ``teleport``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._quiet import quiet_fds

from ..kinematics import Q_ENCODER_ZERO_RAD, home_joints
from ..lazy import lazy_module
from .spec import PlantSpec, SpecError

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)


@dataclass
class MoveResult:
    """Outcome of ``Plant.move_to``: sim seconds taken, whether it settled, and (if asked)
    a trace with one row per CAMAC tick: (t since start, q1..q5)."""

    duration_s: float
    settled: bool
    trace: np.ndarray | None = None


def movable_joints(bc, body: int) -> list[int]:
    """The body's joints that move (not fixed), in PyBullet's order: the order of every
    joint vector its dynamics take (mass matrix, inverse dynamics)."""
    return [j for j in range(bc.getNumJoints(body)) if bc.getJointInfo(body, j)[2] != pb.JOINT_FIXED]


class Smooth:
    """A band-limited slow process: an Ornstein-Uhlenbeck process (time constant ``tau_s``)
    filtered once more by a first-order lag of the same time constant, sampled exactly at a
    fixed step and started from its stationary distribution.  ``x`` (the filtered stage) has
    std ``sigma`` and a continuous derivative, (u - x) / tau with u the inner stage: no white
    part, so over a 0.5 s three-image burst it moves on a smooth curve (a second difference
    of order (dt / tau)^1.5 sigma, not the first-order process's (dt / tau)^0.5 sigma).  Thermal
    drift, creep and an analogue offset are of this kind; broadband vibration is modelled
    separately.  ``step(z)`` takes the step's standard normals (one per component, driving the
    inner stage) and keeps the state as Python floats, advanced every CAMAC tick:
    u' = a u + s z, x' = a x + (1 - a) u."""

    def __init__(self, rng: np.random.Generator, sigma, tau_s: float, dt_s: float, size: int):
        from scipy.linalg import solve_discrete_lyapunov

        sig = np.broadcast_to(np.asarray(sigma, dtype=float), (size,)).copy()
        a = math.exp(-dt_s / tau_s)
        A = np.array([[a, 0.0], [1.0 - a, a]])  # (u, x) -> (u', x'), x' from the old u
        P1 = solve_discrete_lyapunov(A, np.diag([1.0, 0.0]))  # stationary covariance for s = 1
        L = np.linalg.cholesky(P1 / P1[1, 1])  # ... scaled to a unit std of x
        self.a, self.c = a, 1.0 - a
        self.scale = (sig / math.sqrt(P1[1, 1])).tolist()  # s per component: x's std is sigma
        z0 = rng.standard_normal((2, size))
        u0, x0 = (L @ z0) * sig
        self.u, self.x = u0.tolist(), x0.tolist()

    def step(self, z) -> list[float]:
        a, c = self.a, self.c
        self.x = [a * x + c * u for x, u in zip(self.x, self.u)]
        self.u = [a * u + s * zi for u, s, zi in zip(self.u, self.scale, z)]
        return self.x


class CamacDrive:
    """Joint drives + CAMAC coordinated-velocity loop + compliant camera mount."""

    def __init__(self, bc, robot: int, arm_idx: list[int], mount_idx: list[int], spec: PlantSpec,
                 rng: np.random.Generator, dt_s: float, faults=None,
                 wander_rng: np.random.Generator | None = None, rotor_idx: list[int] | None = None):
        self.bc, self.robot = bc, robot
        self.faults = faults  # an injected joint stall (p5cli.faults), or None
        self.arm_idx, self.mount_idx = list(arm_idx), list(mount_idx)
        # with gears (rotor_idx: the motors' rotors, in the base) the encoders and drives are on the rotors
        self.geared = rotor_idx is not None
        self.rotor_idx = list(rotor_idx) if self.geared else []
        self.all_idx = self.arm_idx + self.mount_idx + self.rotor_idx  # read and driven in one call each
        self._movable = movable_joints(bc, robot)
        # further joints (the gripper's) are driven elsewhere; the dynamics see them at 0 (open)
        self.dt = dt_s
        c, d, m = spec.controller, spec.disturbance, spec.mount
        tick = c.tick_s / dt_s
        if abs(tick - round(tick)) > 1e-6:
            raise SpecError(f"controller.tick_s = {c.tick_s} must be a whole number of physics steps of {dt_s} s")
        self.tick_steps = int(round(tick))
        self.tick_s = self.tick_steps * dt_s
        self.cpr = float(c.counts_per_rad)
        self.tol = int(c.tolerance_counts)
        # "tolerance": back inside the completion tolerance; "deadband": to hold_tolerance_counts
        self.hold_tol = self.tol if c.hold == "tolerance" else int(c.hold_tolerance_counts)
        self.continuous_hold = c.hold == "continuous"  # the hold mode is checked with the plant (spec.check_plant)
        self._correcting = False
        self.v_max = float(c.v_max_rad_s)
        self.ramp_counts = float(c.ramp_rad) * self.cpr
        self.tau_max = np.asarray(c.torque_limit_Nm, dtype=float)
        # switch off PyBullet's default velocity motors: torques are ours
        bc.setJointMotorControlArray(robot, self.all_idx, pb.VELOCITY_CONTROL, forces=[0.0] * len(self.all_idx))
        # gains from the joint-space inertia at home (mass-matrix diagonal, plus the rotors' with gears)
        inertia = self._inertia_at(dict(zip(self.arm_idx, home_joints(spec.geometry.home_xyz_cm))))
        j_drive = np.array([inertia[j] for j in self.arm_idx])
        if self.geared:
            j_drive = j_drive + self._set_gears(spec.play, j_drive, inertia)
        w_v = 2 * math.pi * float(c.velocity_loop_hz)
        w_i = 2 * math.pi * float(c.velocity_integral_hz)
        self.kp = j_drive * w_v
        self.ki = self.kp * w_i
        w_m = 2 * math.pi * float(m.natural_hz)
        self.mount_inertia = np.array([inertia[j] for j in self.mount_idx])
        self.k_mount = self.mount_inertia * w_m * w_m
        self.c_mount = 2 * float(m.damping_ratio) * w_m * self.mount_inertia
        # disturbances, updated every CAMAC tick
        self.tach_bias = Smooth(rng, d.tach_bias_std_rad_s, d.tach_bias_tau_s, self.tick_s, 5)
        self.mount_rest = Smooth(rng, d.mount_drift_std_rad, d.mount_drift_tau_s, self.tick_s, 2)
        self.vib_std = float(d.vibration_accel_std_rad_s2)
        # the encoders' slow wander against their links (off at std 0: then its stream is never drawn)
        w_std = float(d.hold_wander_std_rad)
        if w_std > 0 and wander_rng is None:
            raise ValueError("a held-pose wander (disturbance.hold_wander_std_rad > 0) needs its seeded stream")
        self.wander = Smooth(wander_rng, w_std, float(d.hold_wander_tau_s), self.tick_s, 5) if w_std > 0 else None
        self._wander_rng = wander_rng
        self.rng = rng
        self._z, self._zi = [], 0  # the tick's standard normals, drawn from rng in blocks (see _normals)
        self._vibl = [0.0, 0.0]
        # controller state
        self.target_counts = np.zeros(5, dtype=np.int64)
        self._v = [0.0] * 5  # the CAMAC's velocity command, rad/s
        self.integral = np.zeros(5)
        self.settled = True
        # the physics steps at which a hold correction began (a held joint out of its tolerance
        # driven back): what ``p5 look-noise`` reads a gross image's cause from
        self.correction_starts: list[int] = []
        # the tick and the per-step loop run on Python floats (the same IEEE arithmetic, in the same
        # order, as numpy's on the arrays, without its per-call cost on five numbers) and call
        # PyBullet directly with the client's id
        self._zero = Q_ENCODER_ZERO_RAD.tolist()
        self._kp, self._ki, self._tau_max = self.kp.tolist(), self.ki.tolist(), self.tau_max.tolist()
        self._k_m, self._c_m, self._i_m = self.k_mount.tolist(), self.c_mount.tolist(), self.mount_inertia.tolist()
        # per joint: the drive's gains and torque limit, the gear's half dead band, stiffness and damping
        gears = zip(self._gear_h, self._gear_k, self._gear_c) if self.geared else [(0.0, 0.0, 0.0)] * 5
        self._joint_consts = [(kp, ki, lim, h, k, cg) for kp, ki, lim, (h, k, cg)
                              in zip(self._kp, self._ki, self._tau_max, gears)]
        cid = bc._client
        self._get_states = functools.partial(pb.getJointStates, physicsClientId=cid)
        self._set_torques = functools.partial(pb.setJointMotorControlArray, physicsClientId=cid)
        self._step_simulation = functools.partial(pb.stepSimulation, physicsClientId=cid)

    # ------------------------------------------------------------- the gears
    def _full(self, values: dict[int, float]) -> list[float]:
        """A value for every movable joint, in PyBullet's order (0 where ``values`` has none)."""
        return [float(values.get(j, 0.0)) for j in self._movable]

    def _inertia_at(self, q: dict[int, float]) -> dict[int, float]:
        """Joint index -> the mass matrix's diagonal at ``q`` (kg m^2)."""
        M = self.bc.calculateMassMatrix(self.robot, self._full(q))
        return {j: float(M[k][k]) for k, j in enumerate(self._movable)}

    def _set_gears(self, play, j_link: np.ndarray, inertia: dict[int, float]) -> np.ndarray:
        """The gears that couple each rotor to its link (plant.toml [play]): the stiffness
        puts the link's locked-rotor mode at ``gear_hz`` on the two inertias in series,
        k = J (2 pi f)^2 with J = J_r J_L / (J_r + J_L) (J_L: ``j_link``, the links' at home;
        J_r: the rotors', the mass matrix's diagonal at their axles in ``inertia``), and
        c = 2 zeta sqrt(k J).  Returns the rotors' inertias, kg m^2."""
        j_rotor = np.array([inertia[j] for j in self.rotor_idx])
        self.rotor_inertia = j_rotor
        J = j_rotor * j_link / (j_rotor + j_link)
        k = J * (2 * math.pi * np.asarray(play.gear_hz, dtype=float)) ** 2
        self._gear_k = k.tolist()
        self._gear_c = (2 * float(play.contact_damping_ratio) * np.sqrt(k * J)).tolist()
        self._gear_h = [0.5 * float(b) for b in play.backlash_rad]  # half the dead band each side
        return j_rotor

    def gear_torque(self, delta: float, delta_dot: float, i: int) -> float:
        """The torque the gear of joint ``i`` puts on its link at a play angle ``delta`` (link
        minus rotor, rad; ``delta_dot`` its rate): none inside the dead band, a spring-damper
        once the teeth touch.  The rotor gets the opposite."""
        h = self._gear_h[i]
        if delta > h:
            return -self._gear_k[i] * (delta - h) - self._gear_c[i] * delta_dot
        if delta < -h:
            return -self._gear_k[i] * (delta + h) - self._gear_c[i] * delta_dot
        return 0.0

    def _gear_deflection(self, tau_link: float, i: int) -> float:
        """The play angle (link minus rotor, rad) at which the gear of joint ``i`` holds its link against ``tau_link``
        (the torque the link needs, Nm): past the dead band on the side it pushes, plus the
        teeth's elastic wind-up; in the middle of the band when the link needs none."""
        if abs(tau_link) < 1e-9:
            return 0.0
        return -math.copysign(self._gear_h[i], tau_link) - tau_link / self._gear_k[i]

    #: Ticks' worth of normals drawn at once (9 per tick: 5 tachometer biases, 2 mount rests,
    #: 2 vibrations).  A Generator's ``standard_normal(n)`` gives the same numbers as n
    #: draws of one, in order, so the block changes nothing but the cost.
    _BLOCK_TICKS = 256

    def _normals(self, n: int) -> list[float]:
        if self._zi + n > len(self._z):
            self._z = self._z[self._zi:] + self.rng.standard_normal(9 * self._BLOCK_TICKS).tolist()
            self._zi = 0
        out = self._z[self._zi:self._zi + n]
        self._zi += n
        return out

    @property
    def v_cmd(self) -> np.ndarray:
        """The CAMAC's velocity command to the five drives, rad/s."""
        return np.array(self._v)

    @property
    def vib(self) -> np.ndarray:
        """The mount's vibration acceleration this tick, rad/s^2."""
        return np.array(self._vibl)

    @property
    def integral(self) -> np.ndarray:
        """The velocity loops' integrals of the velocity error, rad (one per arm joint)."""
        return np.array(self._integral)

    @integral.setter
    def integral(self, value) -> None:
        self._integral = [float(v) for v in np.asarray(value, dtype=float).reshape(5)]

    # ----------------------------------------------------------- encoders
    def counts_of(self, q) -> np.ndarray:
        """Encoder counts of joint angles (zero at Table 3.1's home; counters truncate)."""
        return np.floor((np.asarray(q, dtype=float) - Q_ENCODER_ZERO_RAD) * self.cpr).astype(np.int64)

    def motor_positions(self) -> np.ndarray:
        """The five motors' angles, rad: what the encoders measure (with gears the rotors',
        without the links')."""
        idx = self.rotor_idx if self.geared else self.arm_idx
        return np.array([s[0] for s in self.bc.getJointStates(self.robot, idx)])

    def encoder_positions(self) -> np.ndarray:
        """What the five encoders read, rad: the motors' angles plus each encoder's wander."""
        q = self.motor_positions()
        return q if self.wander is None else q + np.array(self.wander.x)

    def arm_positions(self) -> np.ndarray:
        """The five links' angles, rad (PyBullet's state of the arm's joints)."""
        return np.array([s[0] for s in self.bc.getJointStates(self.robot, self.arm_idx)])

    # ------------------------------------------------------------ commands
    def command(self, q) -> None:
        """A new move command: five angles, converted to target counts (p. 60)."""
        self.target_counts = self.counts_of(q)
        self.settled = False

    def teleport(self, q) -> None:
        """Put the arm at rest with its encoders reading ``q`` and the drives already holding
        it there, as a move to ``q`` would leave it (a wandering encoder reads its drive's side
        plus its wander): with gears, each link where its gear holds
        it against gravity (past the dead band on the loaded side, plus the teeth's elastic
        wind-up), a link that needs no torque in the middle of its dead band."""
        q_enc = [float(v) for v in np.asarray(q, dtype=float).reshape(5)]
        # what reads q is the drive's side plus its encoder's wander: the drive's side is at q minus the wander
        q = q_enc if self.wander is None else [v - w for v, w in zip(q_enc, self.wander.x)]
        rest = [float(v) for v in self.mount_rest.x]
        pose = dict(zip(self.arm_idx, q)) | dict(zip(self.mount_idx, rest))
        if self.geared:
            for _ in range(2):  # the links' load at the links' own pose (it moves them by mrad: twice is exact)
                tau = self._gravity_torques(pose)
                for i, (j, qi) in enumerate(zip(self.arm_idx, q)):
                    pose[j] = qi + self._gear_deflection(tau[j], i)
            pose.update(zip(self.rotor_idx, q))
        for j in self.all_idx:
            self.bc.resetJointState(self.robot, j, pose[j], 0.0)
        self.target_counts = self.counts_of(q_enc)
        self._v = [0.0] * 5
        # preload the integrators with the gravity torque so the hold starts balanced
        tau = self._gravity_torques(pose)
        self.integral = np.array([tau[j] for j in self.arm_idx]) / self.ki
        self.settled = True
        self._correcting = False

    def _gravity_torques(self, pose: dict[int, float]) -> dict[int, float]:
        """Joint index -> the torque that holds ``pose`` at rest (PyBullet's inverse dynamics), Nm."""
        full = self._full(pose)
        zeros = [0.0] * len(full)
        tau = self.bc.calculateInverseDynamics(self.robot, full, zeros, zeros)
        return {j: float(t) for j, t in zip(self._movable, tau)}

    # ---------------------------------------------------------------- loops
    def _camac_tick(self, q_arm) -> None:
        """The CAMAC loop (p. 60) on the five encoder counts of ``q_arm`` (rad), then the
        tick's disturbances: tachometer biases, the mount's rest, its vibration."""
        cpr, zero = self.cpr, self._zero
        if self.wander is not None:  # what the encoders read: the link plus their wander
            q_arm = [q + w for q, w in zip(q_arm, self.wander.step(self._wander_rng.standard_normal(5).tolist()))]
        err = [int(t) - math.floor((q - z) * cpr) for t, q, z in zip(self.target_counts.tolist(), q_arm, zero)]
        E = max(abs(e) for e in err)
        if not self.settled:  # a move in progress: complete once inside the tolerance
            drive = E > self.tol
            self.settled = not drive
        elif self.continuous_hold:  # holding: the position loop acts on every count of error
            drive = E > 0
        else:  # holding: correct when the hunting leaves the tolerance, back to within hold_tol
            if E > self.tol:
                self._correcting = True
            elif E <= self.hold_tol:
                self._correcting = False
            drive = self._correcting
        if drive:  # the ratio law; with a slow-down zone (ramp_rad > 0) the lead slows inside it
            s = self.v_max if self.ramp_counts <= 0 else self.v_max * min(1.0, E / self.ramp_counts)
            self._v = [s * e / E for e in err]
        else:
            self._v = [0.0] * 5
        z = self._normals(9)
        self.tach_bias.step(z[:5])
        self.mount_rest.step(z[5:7])
        vs = self.vib_std
        self._vibl = [vs * z[7], vs * z[8]]

    def physics_step(self, step_index: int) -> None:
        """One physics step: the CAMAC tick when due, the analogue loops, then PyBullet.

        Per joint i: ev = v_cmd - (qdot + b); the integrator advances by ev dt unless the
        torque kp ev + ki integral saturates; the torque is clipped at the motor's limit.
        The mount: tau_m = -k (q_m - q_rest) - c qdot_m + I_m a_vib.  With gears the loops read
        the rotors; each link gets its gear's torque, each rotor the drive's torque minus it."""
        states = self._get_states(self.robot, self.all_idx)
        geared = self.geared
        drives = states[7:] if geared else states[:5]  # the encoders and tachometers: rotors or links
        if step_index % self.tick_steps == 0:
            was = self._correcting
            self._camac_tick([s[0] for s in drives])
            if self._correcting and not was:
                self.correction_starts.append(step_index)
            if self.faults is not None:
                j = self.faults.stalled_joint(step_index, self.dt)
                if j is not None:
                    self._v[j] = 0.0  # the stalled joint's drive ignores the CAMAC
        dt, integral = self.dt, self._integral
        tach, v_cmd = self.tach_bias.x, self._v
        drive_f, gear_f = [], []
        # one pass over the joints: the drive's PI loop on its tachometer and, with gears, the
        # gear's torque on the link (``gear_torque``'s arithmetic, inlined)
        for i, (kp, ki, lim, h, gk, gc) in enumerate(self._joint_consts):
            st = drives[i]
            ev = v_cmd[i] - (st[1] + tach[i])
            integ = integral[i] + ev * dt
            tau = kp * ev + ki * integ
            if not abs(tau) > lim:  # integrate only when not saturated
                integral[i] = integ
            tau = min(max(tau, -lim), lim)
            if geared:
                link = states[i]
                delta = link[0] - st[0]
                if delta > h:
                    t = -gk * (delta - h) - gc * (link[1] - st[1])
                elif delta < -h:
                    t = -gk * (delta + h) - gc * (link[1] - st[1])
                else:
                    t = 0.0
                gear_f.append(t)
                drive_f.append(tau - t)
            else:
                drive_f.append(tau)
        mount_f = [-k * (st[0] - rest) - c * st[1] + im * a
                   for st, rest, k, c, im, a in zip(states[5:7], self.mount_rest.x, self._k_m, self._c_m, self._i_m,
                                                    self._vibl)]  # the compliant mount
        # each gear turns its link and holds its rotor back: the motor drives the rotor
        forces = gear_f + mount_f + drive_f if geared else drive_f + mount_f
        self._set_torques(self.robot, self.all_idx, pb.TORQUE_CONTROL, forces=forces)
        self._step_simulation()
