"""The servo loop on the plant: the laser pointer driven onto the disk, frame by frame.

Features: the disk's area centroid, in normalised coordinates x = (u - cx)/fx of the
full frame (the camera model the controller knows); desired: the laser spot's pixel from
the calibration.  The P-5's camera points down, and one point fixes two motions: the law
(eq 4.13) runs on the tx, ty columns of L with the estimated depth; the command, a camera
velocity (camera x = base x, camera y = base -y), becomes joint rates through the arm's
Jacobian (``kinematics.joint_rates``), integrated over the frame into the next joint
target and streamed to the drive, which keeps moving while the next frame is taken.

Two laws side by side (``servo_run``): the paper's, which lags a moving target and reads
its motion as depth, and a feed-forward one that cancels the target's estimated image
velocity and takes its depth from the outline's growth during a planned dip of the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any
from pathlib import Path

import numpy as np

from ..calibration import Calibration
from ..experiment import Context, Experiment, Outcome
from ..kinematics import UnreachableError, fk, working_joints
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec, Static
from ..plant.targets import thesis_circular, thesis_linear
from ..seeding import derive_seed
from ..settings import SettingsError, flag
from ..servo.control import ControlLaw, FrameGap, TargetMotion, stability_measure, stream_twist
from ..servo.depth import InverseDepthEstimator, ScaleDepth
from ..servo.interaction import point_interaction
from ..servo.loop import run_loop
from ..vision import find_blob, zoomed_to_centred

pd = lazy_module("pandas", __name__, "pd")

#: "linear" moves along base x (Table 4.2's pure-x row), "linear-y" along y.
TARGETS = ("static", "linear", "linear-y", "circular")
#: The servo laws: the paper's eq 4.13 alone, or with the target's estimated image motion fed forward.
LAWS = ("paper", "feedforward")


@dataclass(frozen=True)
class ServoSettings:
    """experiments/servo.toml, and the targets to run."""

    duration_s: float = flag(name="--duration", units="s", shown_range=(1.0, 600.0),
                             help="Sim seconds per run (default: experiments/servo.toml's)")
    command_weight: float
    delay: int
    depth0_cm: float
    depth_p0: float
    depth_s: float
    depth_noise: float
    steady_after_s: float
    max_speed_cm_s: float
    max_missing_frames: int
    laws: tuple[str, ...] = flag(LAWS, name="--law", multiple=True, choices=LAWS,
                                 help="Law(s), repeatable: paper (eq 4.13 alone, the paper's depth estimator) or "
                                      "feedforward (the target's estimated image motion fed forward, depth from the "
                                      "outline during a planned dip); default: experiments/servo.toml's (both)")
    speeds: tuple[float, ...] = flag((1.0,), name="--speed", multiple=True, shown_range=(0.1, 8.0),
                                     help="Target speed(s) as factors of the thesis's, repeatable (default: "
                                          "experiments/servo.toml's 1, 2, 4)")
    target_q: float = 10.0
    target_r: float = 0.01
    excursion_cm: float = 3.0
    excursion_s: float = 1.0
    outline_noise: float = 1.0e-7
    targets: tuple[str, ...] = flag(TARGETS, name="--target", multiple=True, choices=TARGETS,
                                    help="Target motion(s), repeatable (default: all four; linear moves along x, "
                                         "linear-y along y)")

    def __post_init__(self):
        if not self.laws or any(law not in LAWS for law in self.laws):
            raise SettingsError(f"laws must be some of {', '.join(LAWS)}, not {', '.join(map(str, self.laws))}",
                                "--law")
        if not self.speeds or any(not 0.1 <= float(v) <= 8.0 for v in self.speeds):
            raise SettingsError("speeds must be factors of the thesis's target speeds from 0.1 to 8", "--speed")
        if not 0.0 <= self.excursion_cm <= 10.0 or not 0.1 <= self.excursion_s <= self.duration_s:
            raise SettingsError("the excursion must be 0 to 10 cm over 0.1 s to the run's duration")
        if any(t not in TARGETS for t in self.targets) or not self.targets:
            raise SettingsError(f"targets must be some of {', '.join(TARGETS)}", "--target")
        if not 1.0 <= self.duration_s <= 600.0:
            raise SettingsError(f"duration_s must be 1 to 600 s, not {self.duration_s:g}", "--duration")
        if self.delay < 1:
            raise SettingsError(f"delay must be at least 1 period, not {self.delay}")


@dataclass(frozen=True)
class ServoTask:
    spec: PlantSpec
    calibration: Calibration
    seed: int
    target: str
    settings: ServoSettings
    law: str = "paper"
    speed: float = 1.0
    recorder: Any = field(default=None, compare=False, repr=False)  # p5 record's, filming the run's plant


def _target(spec: PlantSpec, kind: str, t0: float, speed: float = 1.0):
    hx, hy = spec.geometry.home_xyz_cm[:2]
    if kind == "static":
        return Static(hx + 4.0, hy - 3.0)
    if kind == "linear":
        return thesis_linear(spec, "x", (hx - 8.0, hy + 2.0), 1.0, t0, speed)
    if kind == "linear-y":
        return thesis_linear(spec, "y", (hx + 2.0, hy - 8.0), 1.0, t0, speed)
    if kind == "circular":
        return thesis_circular(spec, 0.0, t0, speed)
    raise ValueError(f"unknown servo target {kind!r}; choose from {', '.join(TARGETS)}")


#: A depth error past this (%) is an estimate that has run away, not a measurement.
DIVERGED_PCT = 1000.0


def depth_pct(v: float) -> str:
    """A depth error in percent, or "diverged (> 1000%)" for a runaway estimate ("" when none)."""
    if not math.isfinite(v):
        return ""
    return f"diverged (> {DIVERGED_PCT:.0f}%)" if v > DIVERGED_PCT else f"{v:.3g}%"


def run_window(s: ServoSettings, target: str, speed: float) -> tuple[float, float]:
    """(duration, steady from) of one run, s: a linear target covers the same path at
    every speed (the one it covers in ``duration_s`` at the thesis's speed, inside the
    arm's reach), so a faster one's run is shorter by the speed factor; the steady window
    starts at ``steady_after_s`` or half way through the run, whichever is sooner (the
    loop converges in the same time at any speed)."""
    k = float(speed) if target in ("linear", "linear-y") else 1.0
    duration = s.duration_s / k
    return duration, min(s.steady_after_s, duration / 2.0)


def excursion_cm(s: ServoSettings, t_s: float) -> float:
    """The feed-forward law's depth cue: the camera's planned dip along its optical axis
    (cm, + down) at ``t_s`` from the start, a raised cosine of depth ``excursion_cm`` over
    the first ``excursion_s``: the outline's scale change against the encoders' approach
    fixes the depth, and the target's sliding on the table cannot fake it."""
    if not 0.0 < t_s < s.excursion_s:
        return 0.0
    return 0.5 * s.excursion_cm * (1.0 - math.cos(2.0 * math.pi * t_s / s.excursion_s))


@dataclass(frozen=True)
class ServoRecord:
    """One run: its rows (one per frame: trials.csv's lines once the runs' own fields are
    put before each), how it ended, the plant's sim clock, and what ran (target, law,
    the target's speed as a multiple of the thesis's, seed)."""

    rows: list
    status: str                     # "ok", or why the loop stopped early
    sim_s: float
    target: str
    law: str
    speed: float
    seed: int


def servo_run(task: ServoTask) -> ServoRecord:
    """One servo run on one target motion with one law: a row per frame.

    ``paper``: eq 4.13 on the disk's centroid with the paper's depth estimator (eqs
    4.14-4.20) on the centroid's displacement, which reads a moving target's motion as
    depth.  ``feedforward``: the same law plus the camera moving with the target's
    estimated velocity on the table (``TargetMotion``, after the dip), with the depth from
    the outline's scale against the camera's measured approach (``ScaleDepth``) during a
    planned dip along the ray to the disk (``excursion_cm``).  The disk is the largest
    blob (``find_blob``), so the vidicon's impulse pixels elsewhere do not pull it."""
    spec = task.spec
    duration, _ = run_window(task.settings, task.target, task.speed)
    with Plant(seed=task.seed, spec=spec.streaming(), recorder=task.recorder) as plant:  # the servo streams targets to the CAMAC
        plant.laser_on = False
        plant.step(1.0)
        plant.place_object(_target(spec, task.target, plant.now, task.speed))
        loop = ServoLoop(task, plant)
        status = run_loop(plant, loop, until_s=plant.now + duration) or "ok"
        sim_s = plant.now
    return ServoRecord(rows=loop.rows, status=status, sim_s=sim_s, target=task.target, law=task.law,
                       speed=float(task.speed), seed=task.seed)


@dataclass
class _Seen:
    """What one frame gives the servo's law (``ServoLoop.look``)."""

    frame: Any
    X: float        # the disk's centroid, full-frame centred px
    Y: float
    y: np.ndarray   # ... normalised
    T: float        # the frame's period, s
    t_rel: float    # since the loop's start, s
    p_now: np.ndarray  # link 5's position from the encoders, cm
    Z: float        # the depth the law uses, cm


class ServoLoop:
    """The servo's strategy for ``p5cli.servo.loop.run_loop``: its law, depth estimator,
    target filter and the joint target it streams; ``rows`` holds a row per frame."""

    def __init__(self, task: ServoTask, plant: Plant):
        spec, s = task.spec, task.settings
        self.task, self.s, self.plant, self.cal = task, s, plant, task.calibration
        self.ff = task.law == "feedforward"
        K = plant.intrinsics.K_full
        self.f = K[0, 0]  # full-frame px; image coordinates are already centred
        # desired feature: the laser pixel (full-frame centred px) in normalised coordinates
        X_l, Y_l = self.cal.laser_px
        self.y_des = np.array([X_l / self.f, Y_l / self.f])
        # G_l relative to J^T J at the working depth and the frame rate: a weight of 1 takes
        # half the remaining error per frame
        z0 = spec.geometry.home_xyz_cm[2] - spec.mount.drop_cm
        gl = s.command_weight * (1.0 / (float(spec.camera.fps) * z0)) ** 2
        self.law = ControlLaw(np.eye(2), np.eye(2) * gl, int(s.delay))
        if self.ff:
            self.depth = ScaleDepth(s.depth0_cm, s.outline_noise)
            self.z_start = None  # link 5's height at the first frame: the approach is measured from there
        else:
            self.depth = InverseDepthEstimator(1.0 / s.depth0_cm, s.depth_p0, s.depth_s, s.depth_noise)
        self.motion = TargetMotion(s.target_q, s.target_r)
        self.q_cmd = working_joints(*spec.geometry.home_xyz_cm)  # the joint target streamed to the drive
        self.dip = 0.0  # the excursion commanded so far (cm, + down)
        self.t_prev, self.y_prev, self.p_prev = None, None, None
        self.t_start = plant.now
        self.status = None
        self.gap = FrameGap(s.max_missing_frames)
        self.rows: list[dict] = []

    def usable(self, z: float) -> float:
        """An estimate the law can use, else the estimator's start."""
        return z if math.isfinite(z) and z > 1.0 else self.s.depth0_cm

    def look(self, frame) -> _Seen | None:
        """The disk's centroid (the largest blob) and the depth from this frame; None for a
        frame without it (the gap counts it, and may end the run as lost)."""
        f = self.f
        blob = find_blob(frame.binary, 1)
        if blob is None:
            if self.gap.missed():
                self.status = "lost"
            return None
        self.gap.seen()
        X, Y = zoomed_to_centred(np.asarray(blob.centroid))
        y = np.array([X / f, Y / f])
        T = frame.t_s - self.t_prev if self.t_prev is not None else 1.0 / 30
        t_rel = frame.t_s - self.t_start
        p_now = frame.T_base_link5[:3, 3]
        # the camera's actual motion from the encoders (the drive lags the commands):
        # camera axes x = base x, y = -base y, z = -base z (down the optical axis)
        v_base = (p_now - self.p_prev) / T if self.p_prev is not None else np.zeros(3)
        t_cam = np.array([v_base[0], -v_base[1], -v_base[2]])
        if self.ff:
            # zoomed px -> full-frame px -> normalised: the outline's equivalent radius
            self.z_start = p_now[2] if self.z_start is None else self.z_start
            self.depth.observe(math.sqrt(blob.area / math.pi) * 2.0 / f, self.z_start - p_now[2], float(np.hypot(*y)))
        Z = self.usable(self.depth.depth)
        if self.ff:
            self.motion.update(p_now[:2], y, Z, T)
        elif self.y_prev is not None:
            self.depth.update(self.y_prev[0], self.y_prev[1], y - self.y_prev, t_cam, np.zeros(3), T)
            Z = self.usable(self.depth.depth)
        return _Seen(frame, X, Y, y, T, t_rel, p_now, Z)

    def command(self, seen: _Seen):
        """Eq 4.13 on the centroid (with the target's motion fed forward and the planned
        dip, for the feed-forward law), speed-limited: (u, vz, J)."""
        s, y, T = self.s, seen.y, seen.T
        L_t = point_interaction(y[0], y[1], seen.Z)[:, :2]
        J = T * L_t
        u = self.law.command(y, self.y_des, J)
        if self.ff:
            # move with the target, at its velocity when this command takes effect (the loop's delay on),
            # once the dip has measured the depth that places the target on the table
            if seen.t_rel >= (s.excursion_s if s.excursion_cm > 0 else 0.0):
                u = u + self.motion.camera_command(s.delay * T)
        speed = float(np.hypot(*u))
        if speed > s.max_speed_cm_s:
            u = u * s.max_speed_cm_s / speed
        vz = 0.0
        if self.ff:  # the planned dip, as a rate that lands the command on the profile at the next frame ...
            vz = (excursion_cm(s, seen.t_rel + T) - self.dip) / T
            self.dip += vz * T
            # ... along the ray through the disk (t_xy = y tz cancels the approach's flow x tz / Z there),
            # so the dip neither moves the disk in the image nor shows the servo an error
            u = u + y * vz
        return u, vz, J

    def stream(self, seen: _Seen, command) -> bool:
        """The camera twist (camera x = base x, y = -base y, z = -base z) to joint rates
        through the arm's Jacobian, integrated over the frame into the next joint target."""
        u, vz, _ = command
        try:
            self.q_cmd = stream_twist(self.plant, self.q_cmd, [u[0], -u[1], -vz], seen.T)
        except UnreachableError:
            self.status = "unreachable"
            return False
        return True

    def record(self, seen: _Seen, command) -> None:
        u, _, J = command
        spec, plant, law = self.task.spec, self.plant, self.law
        xy_cmd = fk(self.q_cmd)[:2, 3]
        err = (np.array([seen.X, seen.Y]) - self.cal.laser_px)
        z_true = float(plant.camera_pose()[2, 3]) - spec.object.thickness_cm  # to the disk's top on the table
        self.rows.append({"t_s": round(seen.t_rel, 6), "err_x_px": err[0], "err_y_px": err[1],
                          "err_px": float(np.hypot(*err)), "u_x_cm_s": u[0], "u_y_cm_s": u[1],
                          "depth_est_cm": seen.Z, "depth_true_cm": z_true,
                          "stability": stability_measure(J, law.Gw, law.Gl),
                          "cmd_x_cm": xy_cmd[0], "cmd_y_cm": xy_cmd[1]})
        self.t_prev, self.y_prev, self.p_prev = seen.frame.t_s, seen.y, seen.p_now


def run_label(target: str, law: str, speed: float) -> str:
    """summary.csv's row name: the target, the law and (moving targets) the speed factor."""
    return f"{target} {law}" + ("" if target == "static" else f" {float(speed):g}x")


def summarise_runs(results: list, s: ServoSettings) -> tuple[pd.DataFrame, pd.DataFrame]:
    """trials.csv (a row per frame) and summary.csv (a row per run: time to 1 px, the
    steady RMS and maximum error over the steady window (``run_window``), the final depth
    estimate and the largest depth error after the first second, % of the true depth)."""
    trials = pd.DataFrame([{"target": r["target"], "law": r["law"], "speed": r["speed"], "seed": r["seed"],
                            "status": r["status"], **row} for r in results for row in r["rows"]])
    lines = []
    for r in results:
        g = trials[(trials.target == r["target"]) & (trials.law == r["law"]) & (trials.speed == r["speed"])] \
            if len(trials) else trials
        steady = g[g.t_s >= run_window(s, r["target"], r["speed"])[1]]
        below = g[g.err_px < 1.0]
        late = g[g.t_s >= 1.0]
        lines.append({"row": run_label(r["target"], r["law"], r["speed"]), "target": r["target"], "law": r["law"],
                      "speed": r["speed"], "status": r["status"], "frames": len(g),
                      "time_to_1px_s": float(below.t_s.min()) if len(below) else np.nan,
                      "steady_rms_px": float(np.sqrt(np.mean(steady.err_px ** 2))) if len(steady) else np.nan,
                      "steady_max_px": float(steady.err_px.max()) if len(steady) else np.nan,
                      "final_depth_cm": float(g.depth_est_cm.iloc[-1]) if len(g) else np.nan,
                      "depth_err_after_1s_pct": float(100.0 * ((late.depth_est_cm - late.depth_true_cm).abs()
                                                               / late.depth_true_cm).max()) if len(late) else np.nan})
    return trials, pd.DataFrame(lines)


#: The Table 4.2 row each moving servo target is set beside (look-then-move at T = 5 s):
#: experiment, row, the quantities whose vector magnitude is the error along the motion.
LOOK_THEN_MOVE = {"linear": ("intercept-linear", "linear x T=5", ("mean_err_x",)),
                  "linear-y": ("intercept-linear", "linear y T=5", ("mean_err_y",)),
                  "circular": ("intercept-circular", "circular T=5", ("mean_err_x", "mean_err_y"))}


class Servo(Experiment):
    name = "servo"
    title = "Beyond the thesis: closed-loop servoing against look-then-move (full-frame px)"
    help = ("Closed-loop eye-in-hand servoing: the laser driven onto the disk frame by frame (eq 4.13 on the P-5's "
            "tx, ty with on-line depth), by the paper's law and by a feed-forward one, at 1x, 2x and 4x the "
            "thesis's target speeds; error, commands and depth over time.")
    settings_class = ServoSettings
    settings_name = "servo"
    calibration = True
    quick = {"duration_s": 6.0, "speeds": (1.0,)}
    filmable = True
    plots = ("servo.png",)

    def film_key(self, task):
        """A servo run's row is its label (target, law, speed); one trial each."""
        return run_label(task.target, task.law, task.speed), 0
    units = "full-frame px (error = disk centre minus the laser's calibrated pixel); cm/s; cm"
    why_label = "Why it matters"

    def tasks(self, ctx: Context):
        """A run per target, law and speed (the still disk at one speed)."""
        s = ctx.settings
        return [ServoTask(ctx.spec, ctx.calibration, derive_seed(ctx.seed, self.name, tg, law, f"{v:g}"), tg, s,
                          law, float(v))
                for tg in s.targets for law in s.laws for v in (s.speeds[:1] if tg == "static" else s.speeds)]

    trial = staticmethod(servo_run)

    def summarise(self, ctx, records):
        trials, summary = summarise_runs(records, ctx.settings)
        runs = pd.Series([r["status"] for r in records]).value_counts().sort_index()
        return Outcome(trials, summary, sum(r["sim_s"] for r in records),
                       counts={str(k): int(v) for k, v in runs.items()},
                       manifest={"statuses": {run_label(r["target"], r["law"], r["speed"]): r["status"]
                                              for r in records},
                                 "frames": {run_label(r["target"], r["law"], r["speed"]): len(r["rows"])
                                            for r in records}})

    def echo(self, summary: pd.DataFrame) -> list[str]:
        """One line per run: its steady error, when it first came within 1 px, its depth."""
        lines = []
        for r in summary.itertuples():
            reached = f"within 1 px at {r.time_to_1px_s:.2f} s" if math.isfinite(r.time_to_1px_s) else "never within 1 px"
            depth = depth_pct(r.depth_err_after_1s_pct)
            lines.append(f"  {r.row:>24}: {r.status}, steady {r.steady_rms_px:.3g} px RMS (max {r.steady_max_px:.3g}), "
                         f"{reached}" + (f", depth error after 1 s {depth}" if depth else ""))
        return lines

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        trials, summary = outcome.trials, outcome.summary
        fig, axes = pyplot().subplots(1, 3, figsize=(16, 4.2))
        base = trials[trials.speed == min(ctx.settings.speeds)]
        colour = {tg: f"C{i}" for i, tg in enumerate(dict.fromkeys(trials.target))}  # a target's colour, a law's line
        for (tg, law), g in base.groupby(["target", "law"], sort=False):
            ls = "-" if law == "feedforward" else ":"
            axes[0].semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.9, ls=ls, color=colour[tg], label=f"{tg} {law}")
            axes[1].plot(g.t_s, g.depth_est_cm, lw=0.9, ls=ls, color=colour[tg], label=f"{tg} {law}")
        if len(base):
            axes[1].plot(base.t_s, base.depth_true_cm, ",", color="k", label="true")
        axes[0].set(xlabel="t (s)", ylabel="|disk - laser| (full-frame px)",
                    title=f"servo error at {min(ctx.settings.speeds):g}x the thesis's speeds\n"
                          "(colour: target; solid: feedforward, dotted: paper)")
        axes[1].set(xlabel="t (s)", ylabel="estimated depth (cm)", title="on-line depth (true: black dots)",
                    ylim=(0.0, 2.5 * float(base.depth_true_cm.mean())) if len(base) else None)
        moving = summary[summary.target != "static"]
        for (tg, law), g in moving.groupby(["target", "law"], sort=False):
            axes[2].semilogy(g.speed, g.steady_rms_px, "o-" if law == "feedforward" else "s:", color=colour[tg],
                             label=f"{tg} {law}")
        axes[2].axhline(1.0, color="k", lw=0.6, ls="--")
        axes[2].set(xlabel="target speed (x the thesis's)", ylabel="steady RMS (full-frame px)",
                    title="steady error against speed")
        for ax in axes:
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        save(fig, out / "servo.png")


EXPERIMENT = Servo()
