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
from dataclasses import dataclass
from pathlib import Path

import click
import numpy as np
import pandas as pd

from ..calibration import Calibration
from ..experiment import Context, Experiment, Outcome, replace
from ..kinematics import UnreachableError, fk, working_joints
from ..plant import Plant, PlantSpec, Static
from ..plant.targets import thesis_circular, thesis_linear
from ..seeding import derive_seed
from ..servo.control import ControlLaw, FrameGap, stability_measure, stream_twist
from ..servo.depth import InverseDepthEstimator
from ..servo.interaction import point_interaction
from ..vision import centres, zoomed_to_centred

#: "linear" moves along base x (Table 4.2's pure-x row), "linear-y" along y.
TARGETS = ("static", "linear", "linear-y", "circular")


@dataclass(frozen=True)
class ServoSettings:
    """experiments/servo.toml, and the targets to run."""

    duration_s: float
    command_weight: float
    delay: int
    depth0_cm: float
    depth_p0: float
    depth_s: float
    depth_noise: float
    steady_after_s: float
    max_speed_cm_s: float
    max_missing_frames: int
    targets: tuple[str, ...] = TARGETS

    def __post_init__(self):
        from ..settings import SettingsError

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


def servo_run(task: ServoTask) -> dict:
    """One servo run on one target motion: a row per frame."""
    spec, cal, s = task.spec, task.calibration, task.settings
    rows = []
    with Plant(seed=task.seed, spec=spec) as plant:
        K = plant.intrinsics.K_full
        f = K[0, 0]  # full-frame px; image coordinates are already centred
        plant.laser_on = False
        plant.step(1.0)
        plant.place_object(_target(spec, task.target, plant.now))
        # desired feature: the laser pixel (full-frame centred px) in normalised coordinates
        X_l, Y_l = cal.laser_px
        y_des = np.array([X_l / f, Y_l / f])
        # G_l relative to J^T J at the working depth and the frame rate: a weight of 1 takes
        # half the remaining error per frame
        z0 = spec.geometry.home_xyz_cm[2] - spec.mount.drop_cm
        gl = s.command_weight * (1.0 / (float(spec.camera.fps) * z0)) ** 2
        law = ControlLaw(np.eye(2), np.eye(2) * gl, int(s.delay))
        depth = InverseDepthEstimator(1.0 / s.depth0_cm, s.depth_p0, s.depth_s, s.depth_noise)
        q_cmd = working_joints(*spec.geometry.home_xyz_cm)  # the joint target streamed to the drive
        t_prev, y_prev, p_prev = None, None, None
        t_end = plant.now + s.duration_s
        t_start = plant.now
        status = "ok"
        gap = FrameGap(s.max_missing_frames)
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
            Z = depth.depth if math.isfinite(depth.depth) and depth.depth > 1.0 else s.depth0_cm
            J = T * point_interaction(y[0], y[1], Z)[:, :2]
            u = law.command(y, y_des, J)
            speed = float(np.hypot(*u))
            if speed > s.max_speed_cm_s:
                u = u * s.max_speed_cm_s / speed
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
    return {"rows": rows, "status": status, "sim_s": sim_s, "target": task.target, "seed": task.seed}


def summarise_runs(results: list, steady_after_s: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """trials.csv (a row per frame) and summary.csv (a row per target: time to 1 px, the
    steady RMS and maximum error from ``steady_after_s``, the final depth estimate)."""
    trials = pd.DataFrame([{"target": r["target"], "seed": r["seed"], "status": r["status"], **row}
                           for r in results for row in r["rows"]])
    lines = []
    for r in results:
        g = trials[trials.target == r["target"]]
        steady = g[g.t_s >= steady_after_s]
        below = g[g.err_px < 1.0]
        lines.append({"row": r["target"], "status": r["status"], "frames": len(g),
                      "time_to_1px_s": float(below.t_s.min()) if len(below) else np.nan,
                      "steady_rms_px": float(np.sqrt(np.mean(steady.err_px ** 2))) if len(steady) else np.nan,
                      "steady_max_px": float(steady.err_px.max()) if len(steady) else np.nan,
                      "final_depth_cm": float(g.depth_est_cm.iloc[-1]) if len(g) else np.nan})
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
            "tx, ty with on-line depth); error, commands and depth over time.")
    settings_class = ServoSettings
    settings_name = "servo"
    calibration = True
    quick = {"duration_s": 6.0}
    plots = ("servo.png",)
    units = "full-frame px (error = disk centre minus the laser's calibrated pixel); cm/s; cm"
    why_label = "Why it matters"

    def options(self):
        return [click.option("--target", "targets", type=click.Choice(list(TARGETS)), multiple=True,
                             help="Target motion(s), repeatable (default: all four; linear moves along x, "
                                  "linear-y along y)."),
                click.option("--duration", "duration_s", type=click.FloatRange(1.0, 600.0), default=None,
                             help="Sim seconds per run (default: experiments/servo.toml's).")]

    def configure(self, settings, opts):
        changes = {}
        if opts.get("targets"):
            changes["targets"] = tuple(opts["targets"])
        if opts.get("duration_s") is not None:
            changes["duration_s"] = float(opts["duration_s"])
        return replace(settings, changes, "--target") if changes else settings

    def tasks(self, ctx: Context):
        return [ServoTask(ctx.spec, ctx.calibration, derive_seed(ctx.seed, self.name, tg), tg, ctx.settings)
                for tg in ctx.settings.targets]

    trial = staticmethod(servo_run)

    def summarise(self, ctx, records):
        trials, summary = summarise_runs(records, ctx.settings.steady_after_s)
        runs = pd.Series([r["status"] for r in records]).value_counts().sort_index()
        return Outcome(trials, summary, sum(r["sim_s"] for r in records),
                       counts={str(k): int(v) for k, v in runs.items()},
                       manifest={"statuses": {r["target"]: r["status"] for r in records},
                                 "frames": {r["target"]: len(r["rows"]) for r in records}})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        z = ctx.spec.geometry.home_xyz_cm[2] - ctx.spec.mount.drop_cm
        fig, axes = pyplot().subplots(1, 3, figsize=(15, 4))
        for tg, g in outcome.trials.groupby("target", sort=False):
            axes[0].semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8, label=tg)
            axes[1].plot(g.t_s, np.hypot(g.u_x_cm_s, g.u_y_cm_s), lw=0.8, label=tg)
            axes[2].plot(g.t_s, g.depth_est_cm, lw=0.8, label=tg)
        axes[0].set(xlabel="t (s)", ylabel="|disk - laser| (full-frame px)", title="servo error")
        axes[1].set(xlabel="t (s)", ylabel="|camera velocity command| (cm/s)", title="commands")
        axes[2].set(xlabel="t (s)", ylabel="estimated depth (cm)", title=f"on-line depth (true: {z:g} cm)")
        for ax in axes:
            ax.legend(fontsize=8)
        save(fig, out / "servo.png")

    def report_body(self, folder: Path, root: Path) -> str:
        """Servo steady error beside look-then-move at T = 5 s (simulated run and thesis)."""
        from ..reference import thesis_tables
        from ..report import fmt

        ref = thesis_tables()
        ref = ref[ref.table == "4.2"].set_index(["row", "quantity"]).value
        lines = ["| target | servo steady RMS | servo max | time to 1 px (s) | look-then-move T=5, simulated | "
                 "look-then-move T=5, thesis |", "|---|---|---|---|---|---|"]
        for r in pd.read_csv(folder / "summary.csv").itertuples():
            sim = th = ""
            if r.row in LOOK_THEN_MOVE:
                name, row, qs = LOOK_THEN_MOVE[r.row]
                f = root / name / "summary.csv"
                if f.exists():
                    s = pd.read_csv(f).set_index("row")
                    if row in s.index:
                        sim = fmt(float(np.hypot.reduce([s.at[row, q] for q in qs])))
                th = fmt(float(np.hypot.reduce([ref[(row, q)] for q in qs])))
            lines.append(f"| {r.row} | {fmt(r.steady_rms_px)} | {fmt(r.steady_max_px)} | {fmt(r.time_to_1px_s)} | "
                         f"{sim} | {th} |")
        return "\n".join(lines) + "\n"

    def why(self, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv").set_index("row")
        moving = s.drop(index=[t for t in ("static",) if t in s.index])
        text = ("The second source's closed loop on the same plant and motions: the laser follows the disk frame by "
                "frame, so the error is the loop's steady lag, not a prediction T seconds ahead. The look-then-move "
                "columns are Table 4.2's mean |error| at T = 5 s (the pure x row for 'linear', the pure y row for "
                "'linear-y', both along the motion; the vector magnitude of the x and y means for the circle).")
        if "static" in s.index and len(moving):
            text += (f" On the still disk the steady RMS is {s.at['static', 'steady_rms_px']:.2g} px; on the moving "
                     f"targets {moving.steady_rms_px.min():.2g}-{moving.steady_rms_px.max():.2g} px, the lag of a "
                     f"law with no model of the target's motion; the depth estimate ends at "
                     f"{moving.final_depth_cm.min():.0f}-{moving.final_depth_cm.max():.0f} cm on them (target "
                     f"motion reads as depth to the estimator).")
        return text


EXPERIMENT = Servo()
