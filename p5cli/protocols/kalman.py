"""The thesis's Kalman model (p. 75-81, Table 4.3, Figs 4.1-4.3).

- Fig 4.1: error variance against prediction time.  The filter: a constant-velocity
  model per axis, sampled every ``interval_s``, measurement noise from the simulated
  static-imaging run (Table 4.1's cross-hairs scatter, in full-frame px), updated with
  ``fig41_images`` images from a diffuse prior, then pure prediction
  V(k+T) = Phi(T) V Phi(T)^T.  Beside it the simulated system's error variances from the
  linear Table 4.2 runs: X (err_x of the pure-x rows), Y (err_y of the pure-y rows), each
  taken along the motion so runs in both directions pool, and R (r = sqrt(err_x^2 +
  err_y^2), both).
- Fig 4.2: the filter fed real circular-motion observations (the plant's camera at home,
  a snap every 0.25 s for ~22 s), estimates over observations.
- Fig 4.3: the thesis's linear predictor on the same observations, T ahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..estimation import thesis_predict
from ..estimation.kalman import GeneralKalman, constant_velocity, prediction_variance
from ..experiment import Context, Experiment, Input, Outcome
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec
from ..plant.targets import thesis_circular
from ..seeding import derive_seed
from ..vision import crosshairs_centre, zoomed_to_centred

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class KalmanSettings:
    """experiments/kalman.toml."""

    interval_s: float
    prediction_times_s: tuple[float, ...]
    fig41_images: int
    fig41_accel_std_px_s2: float
    circle_duration_s: float
    circle_accel_std_px_s2: float
    fig43_horizon_s: float


@dataclass(frozen=True)
class CircleTask:
    spec: PlantSpec
    seed: int
    duration_s: float
    interval_s: float


def measurement_sigma_px(static_summary: pd.DataFrame, zoom: int) -> float:
    """Full-frame px: the mean of Table 4.1's average sigma_x and sigma_y, times the zoom."""
    avg = static_summary.set_index("row").loc["average"]
    return float(zoom * (avg.std_x + avg.std_y) / 2.0)


def filter_variance_curve(sigma_px: float, times_s, interval_s: float, images: int, accel_std: float) -> pd.DataFrame:
    """Position error variance (px^2) of the CV filter after ``images`` images, at each
    prediction time after the last (Fig 4.1's filter curve)."""
    Phi, Gamma, Vw, H = constant_velocity(interval_s, accel_std)
    kf = GeneralKalman(Phi, H, [0.0, 0.0], np.diag([1e12, 1e12]), Gamma=Gamma, Vw=Vw, Vv=[[sigma_px ** 2]])
    kf.update([0.0])
    for _ in range(images - 1):
        kf.predict()
        kf.update([0.0])
    rows = []
    for T in times_s:
        V = prediction_variance(kf.V, np.array([[1.0, T], [0.0, 1.0]]))
        rows.append({"prediction_time_s": float(T), "filter_var_px2": float(V[0, 0])})
    return pd.DataFrame(rows)


def system_variances(linear_trials: pd.DataFrame) -> pd.DataFrame:
    """Fig 4.1's X, Y, R data: error variances (px^2, ddof=1) of the linear runs per T."""
    ok = linear_trials[linear_trials.status == "ok"]
    rows = []
    for T, g in ok.groupby("horizon"):
        gx, gy = g[g.axis == "x"], g[g.axis == "y"]
        r = np.hypot(g.err_x, g.err_y)
        # along the motion (err times the motion's sign), so runs in opposite directions pool
        ax, ay = gx.err_x * gx.direction_px, gy.err_y * gy.direction_px
        rows.append({"prediction_time_s": float(T), "var_x_px2": float(ax.var(ddof=1)) if len(ax) > 1 else math.nan,
                     "var_y_px2": float(ay.var(ddof=1)) if len(ay) > 1 else math.nan,
                     "var_r_px2": float(r.var(ddof=1)) if len(r) > 1 else math.nan,
                     "n_x": len(gx), "n_y": len(gy)})
    return pd.DataFrame(rows)


def circle_observations(task: CircleTask) -> dict:
    """The circling disk seen from home: exposures exactly ``interval_s`` apart (a multiple
    of the field period), cross-hairs centres in full-frame centred px: ``{"rows": [...],
    "sim_s": ...}``."""
    rows = []
    with Plant(seed=task.seed, spec=task.spec) as plant:
        plant.laser_on = False
        plant.step(1.0)
        plant.place_object(thesis_circular(task.spec, phase0_rad=0.0, t0_s=plant.now))
        t0 = plant.now
        for k in range(int(round(task.duration_s / task.interval_s)) + 1):
            plant.step(max(0.0, t0 + k * task.interval_s - plant.now))
            f = plant.snap()
            c = crosshairs_centre(f.binary)
            X, Y = zoomed_to_centred(np.array(c)) if c is not None else (math.nan, math.nan)
            rows.append({"k": k, "t_s": round(f.t_s - t0, 6), "obs_x": float(X), "obs_y": float(Y)})
        return {"rows": rows, "sim_s": plant.now, "seed": task.seed}


def filter_circle(obs: pd.DataFrame, interval_s: float, sigma_px: float, accel_std: float) -> pd.DataFrame:
    """Fig 4.2: a CV filter per axis over the observations; its filtered estimates."""
    Phi, Gamma, Vw, H = constant_velocity(interval_s, accel_std)
    out = obs.copy()
    for axis in ("x", "y"):
        z = obs[f"obs_{axis}"].to_numpy()
        kf = GeneralKalman(Phi, H, [0.0, 0.0], np.diag([1e8, 1e8]), Gamma=Gamma, Vw=Vw, Vv=[[sigma_px ** 2]])
        est, var = [], []
        for k, zk in enumerate(z):
            if k:
                kf.predict()
            if np.isfinite(zk):
                kf.update([zk])
            est.append(kf.x[0])
            var.append(kf.V[0, 0])
        out[f"est_{axis}"] = est
        out[f"var_{axis}"] = var
    out["residual_px"] = np.hypot(out.obs_x - out.est_x, out.obs_y - out.est_y)
    return out


def linear_predictor_on_circle(obs: pd.DataFrame, interval_s: float, horizon_s: float) -> pd.DataFrame:
    """Fig 4.3: the thesis's predictor (listing) from images k-2, k-1, k, T ahead, against
    the observation T later."""
    ahead = int(round(horizon_s / interval_s))
    z = obs[["obs_x", "obs_y"]].to_numpy()
    rows = []
    for k in range(2, len(z) - ahead):
        three = z[k - 2:k + 1]
        if not np.all(np.isfinite(three)) or not np.all(np.isfinite(z[k + ahead])):
            continue
        p = thesis_predict(three, interval_s, horizon_s, variant="listing")
        rows.append({"k": k, "t_s": float(obs.t_s.iloc[k]), "t_target_s": float(obs.t_s.iloc[k + ahead]),
                     "pred_x": p[0], "pred_y": p[1], "obs_x": z[k + ahead, 0], "obs_y": z[k + ahead, 1],
                     "err_px": float(np.hypot(*(z[k + ahead] - p)))})
    return pd.DataFrame(rows)


def plot_figures(fig41: pd.DataFrame, system: pd.DataFrame, fig42: pd.DataFrame, fig43: pd.DataFrame, out) -> None:
    from ..plots import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.semilogy(fig41.prediction_time_s, fig41.filter_var_px2, "k-", label="filter (CV, 3 images)")
    for col, lab, m in (("var_x_px2", "X data", "o"), ("var_y_px2", "Y data", "s"), ("var_r_px2", "R data", "^")):
        ax.semilogy(system.prediction_time_s, system[col], marker=m, ls="--", label=lab)
    ax.set(xlabel="prediction time (s)", ylabel="error variance (full-frame px$^2$)",
           title="Fig 4.1: variance of the estimation error")
    ax.legend()
    save(fig, out / "figure-4.1.png")

    _circle_figure(plt, fig42, fig42.est_x, fig42.est_y, "-", "filter estimates", fig42.t_s, fig42.residual_px,
                   "|observation - estimate| (px)", "the filter locks on",
                   "Fig 4.2: constant-velocity Kalman filter on circular-motion observations", out / "figure-4.2.png")
    _circle_figure(plt, fig42, fig43.pred_x, fig43.pred_y, ".-", "linear predictions", fig43.t_target_s, fig43.err_px,
                   "|observation - prediction| (px)", "error of the linear predictor",
                   "Fig 4.3: the thesis's linear predictor on the same circle", out / "figure-4.3.png")


def _circle_figure(plt, obs, path_x, path_y, style, label, t, err, err_label, err_title, title, path) -> None:
    """The observed circle with an estimated path over it, and the error against time."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    axes[0].plot(obs.obs_x, obs.obs_y, "o", ms=3, label="observations")
    axes[0].plot(path_x, path_y, style, lw=0.8, label=label)
    axes[0].set(xlabel="X (full-frame px)", ylabel="Y (full-frame px)", aspect="equal", title="circular motion")
    axes[0].invert_yaxis()
    axes[0].legend()
    axes[1].plot(t, err, "-")
    axes[1].set(xlabel="time (s)", ylabel=err_label, title=err_title)
    fig.suptitle(title)
    from ..plots import save

    save(fig, path)


class Kalman(Experiment):
    name = "kalman"
    title = "Figs 4.1-4.3: the Kalman model"
    help = ("Figs 4.1-4.3: the Kalman model's error variance against the linear runs, and the filter and the "
            "thesis's predictor on circular motion.")
    settings_class = KalmanSettings
    settings_name = "kalman"
    plots = ("figure-4.1.png", "figure-4.2.png", "figure-4.3.png")
    inputs = (Input("--linear", "intercept-linear", ("trials.csv",), "Folder of a `p5 intercept-linear` run "
                    "(Fig 4.1's data)."),
              Input("--static", "static-imaging", ("summary.csv",), "Folder of a `p5 static-imaging` run (the "
                    "measurement noise)."))
    units = "full-frame px; variances px^2; the thesis gives Figs 4.1-4.3 as plots only (no numbers to compare)"

    def tasks(self, ctx: Context):
        s = ctx.settings
        return [CircleTask(ctx.spec, derive_seed(ctx.seed, self.name, "circle"), float(s.circle_duration_s),
                           float(s.interval_s))]

    trial = staticmethod(circle_observations)

    def summarise(self, ctx, records):
        s = ctx.settings
        linear = pd.read_csv(ctx.input("intercept-linear") / "trials.csv")
        static = pd.read_csv(ctx.input("static-imaging") / "summary.csv")
        sigma = measurement_sigma_px(static, int(ctx.spec.camera.zoom))
        dt = float(s.interval_s)
        curve = filter_variance_curve(sigma, s.prediction_times_s, dt, int(s.fig41_images),
                                      float(s.fig41_accel_std_px_s2))
        fig41 = curve.merge(system_variances(linear), on="prediction_time_s", how="outer").sort_values("prediction_time_s")
        obs = pd.DataFrame(records[0]["rows"])
        fig42 = filter_circle(obs, dt, sigma, float(s.circle_accel_std_px_s2))
        fig43 = linear_predictor_on_circle(obs, dt, float(s.fig43_horizon_s))
        trials = obs.assign(seed=records[0]["seed"], status=np.where(obs.obs_x.notna(), "ok", "lost"))
        return Outcome(trials, fig41.assign(row=[f"T={t:g}" for t in fig41.prediction_time_s]),
                       float(s.circle_duration_s) + 1.0,
                       files={"figure-4.1.csv": fig41, "figure-4.2.csv": fig42, "figure-4.3.csv": fig43},
                       manifest={"measurement_sigma_px": sigma})

    def plot(self, ctx, outcome, out: Path) -> None:
        f = outcome.files
        fig41 = f["figure-4.1.csv"]
        cols = ["var_x_px2", "var_y_px2", "var_r_px2"]
        plot_figures(fig41[["prediction_time_s", "filter_var_px2"]].dropna(),
                     fig41.dropna(subset=cols, how="all")[["prediction_time_s", *cols]],
                     f["figure-4.2.csv"], f["figure-4.3.csv"], out)


EXPERIMENT = Kalman()
