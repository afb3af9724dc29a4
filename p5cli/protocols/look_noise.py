"""Beyond the thesis: the noise of the disk's centres inside a look, measured as the
predictors meet it.

Table 4.1's scatter is of measurements 0.1 s apart over minutes with the arm holding; a
Table 4.2 look is a few images 0.25 s apart right after the arm has settled at home, and
what matters to a predictor is how the errors of those images go together: a part common
to the look (where the settle left the arm, the mount's slow sway) shifts every image
alike and moves a prediction by itself; a fast part differs image to image and is what
the motion's velocity and curvature are read against.  A look here is the Table 4.2
trial's own look with its truth known: a plant of its own seed, laser off, the trial's
``settle_s`` at home, the disk still at a random point of the look's start box or moving
as a trial's (a line along x or y, the circle), the look's images at its spacing; the
error of an image is its centre minus the pixel the calibration maps onto the disk's true
place at the image's exposure (what a predictor would have to output to hit it, so the
calibration's own error is in it).  Both centres the predictors take are measured: the
listing's INTEGER zoomed one (the thesis's estimator) and the fractional one (every other).

``summary.csv`` gives the noise per look, centre and motion (a still disk's beside a
moving one's: the same but for rare gross centre errors, a frame whose centre is off by
tens of px, which the moving looks of 8 images carry); covariance.csv pools the moving
motions (what a predictor meets), the second moments E[e_i e_j] about zero (px^2) per
look and centre over the looks with every image found: the matrices the selector and the
IMM of ``p5 compare-estimators`` are told (its bound takes the same moments from its own
trials' looks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..calibration import Calibration
from ..estimation.gate import departures, gross_images, MIN_IMAGES
from ..estimation.gls import fast_variance, second_moments
from ..experiment import Context, Experiment, Outcome
from ..kinematics import fk, home_joints
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec, Static
from ..seeding import derive_seed
from ..settings import SettingsError
from .intercept import centre_px, draw_motion, intercept_look, look_images, look_of, LookSettings

pd = lazy_module("pandas", __name__, "pd")

#: The centres a predictor takes: the listing's INTEGER zoomed one and the fractional one.
CENTRES = ("integer", "fractional")
#: What the disk does during a look: lie still, or move as a Table 4.2 trial's.
MOTIONS = ("still", "linear-x", "linear-y", "circular")


@dataclass(frozen=True)
class LookNoiseSettings:
    """experiments/look-noise.toml; the look's other settings are intercept.toml's."""

    looks: tuple[tuple[int, float], ...]   # (images, wait between snaps in s)
    motions: tuple[str, ...]
    bursts: int                            # looks per look and motion
    look: LookSettings | None = None

    def __post_init__(self):
        if not self.motions or any(m not in MOTIONS for m in self.motions):
            raise SettingsError(f"motions must be some of {', '.join(MOTIONS)}")
        if self.bursts < 2:
            raise SettingsError(f"bursts must be at least 2 (a covariance needs two looks), not {self.bursts}")
        if not self.looks:
            raise SettingsError("looks must name at least one (images, interval) pair")


@dataclass(frozen=True)
class NoiseLook:
    """One look of known truth: the plant, calibration, look settings (images, spacing,
    settle, start box), what the disk does, the look's index among its kind and its seed."""

    spec: PlantSpec
    calibration: Calibration
    look: LookSettings
    motion: str
    burst: int
    seed: int


def since_correction(starts_s: np.ndarray, t_s: float) -> float:
    """Sim s from the start of the drive's last hold correction (a held joint driven back
    into its tolerance, ``CamacDrive.correction_starts``) to ``t_s``; NaN when none came
    before it in this plant's life."""
    before = starts_s[starts_s <= t_s + 1e-9]
    return round(float(t_s - before.max()), 6) if len(before) else math.nan


#: A gross image counts as a hold correction's when its exposure came within this long of
#: a correction's start: the mount's ring (plant.toml [mount]: ~20 Hz, damping ratio 0.06)
#: decays by e in 1 / (2 pi f zeta) ~ 0.14 s, to a tenth in ~0.3 s.
RING_S = 0.3


def look_label(images: int, interval_s: float) -> str:
    """A look's name in the files: "3 images 0.25 s"."""
    return f"{int(images)} images {float(interval_s):g} s"


def noise_look(task: NoiseLook) -> dict:
    """The look's images and each image's error against the calibrated pixel of the disk's
    true place at its exposure."""
    spec, cal, look = task.spec, task.calibration, task.look
    rng = np.random.default_rng([task.seed, 1])
    T05 = fk(home_joints(spec.geometry.home_xyz_cm))  # the pose the program commands at home
    rows = []
    with Plant(seed=task.seed, spec=spec) as plant:
        plant.laser_on = False
        plant.step(look.settle_s)
        if task.motion == "still":
            hx, hy = spec.geometry.home_xyz_cm[:2]
            box = float(look.start_box_cm)
            target = Static(hx + rng.uniform(-box, box), hy + rng.uniform(-box, box))
        else:  # as a trial draws it (look_and_move)
            target = draw_motion(spec, task.motion, rng, look.start_box_cm, plant.now)
        plant.place_object(target)
        frames, _ = look_images(plant, look)
        starts = np.array(plant.drive.correction_starts, dtype=float) * plant.dt
        for k, f in enumerate(frames):
            x, y = target.xy_cm(f.t_s)
            true_px = cal.pixel_of((x, y), T05)
            row = {"look": look_label(look.images, look.interval_s), "images": look.images,
                   "interval_s": look.interval_s, "motion": task.motion, "burst": task.burst, "seed": task.seed,
                   "image": k, "t_s": round(f.t_s - frames[-1].t_s, 6), "object_x_cm": x, "object_y_cm": y,
                   "true_x": float(true_px[0]), "true_y": float(true_px[1]),
                   "since_correction_s": since_correction(starts, f.t_s)}
            for kind in CENTRES:
                c = centre_px(f, integer=kind == "integer")
                row[f"{kind}_x"], row[f"{kind}_y"] = (float(c[0]), float(c[1])) if c is not None else (math.nan,) * 2
            row["status"] = "ok" if all(np.isfinite([row[f"{k}_{a}"] for k in CENTRES for a in "xy"])) else "lost"
            rows.append(row)
        return {"rows": rows, "sim_s": plant.now}


#: The looks covariance.csv pools: those of a moving disk (what a predictor meets).
MOVING = ("linear-x", "linear-y", "circular")


def _look_errors(trials: pd.DataFrame, images: int, interval_s: float, kind: str, motions):
    """The looks of ``motions`` with every image found, in (motion, burst, image) order:
    their rows and the (looks, images) errors (px) of ``kind`` centres on x and y."""
    g = trials[(trials.images == images) & np.isclose(trials.interval_s, interval_s) & trials.motion.isin(motions)]
    whole = g.groupby(["motion", "burst"]).status.transform(lambda s: (s == "ok").all())
    g = g[whole.astype(bool)].sort_values(["motion", "burst", "image"])
    ex, ey = ((g[f"{kind}_{a}"] - g[f"true_{a}"]).to_numpy().reshape(-1, int(images)) for a in "xy")
    return g, ex, ey


def look_errors(trials: pd.DataFrame, images: int, interval_s: float, kind: str, motions=MOVING,
                gross_px: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The (looks, images) errors (px) of one look and centre on x and y, over the looks of
    ``motions`` with every image found; with ``gross_px``, only the looks without a gross
    image (``gate.gross_images`` with ``gate.MIN_IMAGES``: in a look too short for the
    predictors' gate to leave one out, none is)."""
    _, ex, ey = _look_errors(trials, images, interval_s, kind, motions)
    if gross_px is None:
        return ex, ey
    clean = ~gross_images(ex, ey, gross_px, MIN_IMAGES).any(axis=1)
    return ex[clean], ey[clean]


def gross_counts(trials: pd.DataFrame, images: int, interval_s: float, kind: str, motions, gross_px: float) -> dict:
    """How many of the looks (every image found) hold a gross image (``gate.gross_images``,
    whatever the look's length), how many gross images they hold, the largest departure
    from the line through its look's other images' errors (``gate.departures``, px), and
    how many of the gross images were exposed within ``RING_S`` of a hold correction's
    start."""
    g, ex, ey = _look_errors(trials, images, interval_s, kind, motions)
    flags = gross_images(ex, ey, gross_px)
    dev = np.maximum(np.abs(departures(ex)), np.abs(departures(ey))) if ex.size else np.zeros((0, 0))
    since = g.since_correction_s.to_numpy(dtype=float).reshape(-1, int(images))
    with np.errstate(invalid="ignore"):
        jolted = int(np.sum(flags & (since <= RING_S)))
    return {"gross_looks": int(flags.any(axis=1).sum()), "gross_images": int(flags.sum()),
            "gross_max_px": float(dev[flags].max()) if flags.any() else 0.0, "gross_after_correction": jolted}


def covariance_table(trials: pd.DataFrame, looks, gross_px: float) -> pd.DataFrame:
    """Long form of the second moments of the moving looks without a gross image: look,
    images, interval_s, centre, axis, i, j, moment_px2 (E[e_i e_j] about zero), looks (how
    many made it)."""
    lines = []
    for images, interval in looks:
        for kind in CENTRES:
            e = dict(zip("xy", look_errors(trials, images, interval, kind, gross_px=gross_px)))
            for axis in "xy":
                S = second_moments(e[axis])
                for i in range(int(images)):
                    for j in range(int(images)):
                        lines.append({"look": look_label(images, interval), "images": int(images),
                                      "interval_s": float(interval), "centre": kind, "axis": axis, "i": i, "j": j,
                                      "moment_px2": float(S[i, j]), "looks": len(e[axis])})
    return pd.DataFrame(lines)


def _noise_rows(cov: pd.DataFrame, images: int, interval_s: float, kind: str) -> pd.DataFrame:
    """covariance.csv's rows of one look and centre (KeyError naming the looks it holds when
    it has not this one)."""
    g = cov[(cov.images == int(images)) & np.isclose(cov.interval_s, float(interval_s)) & (cov.centre == kind)]
    if g.empty:
        held = ", ".join(dict.fromkeys(cov.look))
        raise KeyError(f"no {kind} centres of a look of {look_label(images, interval_s)} (it holds: {held})")
    return g


def noise_looks(cov: pd.DataFrame, images: int, interval_s: float, kind: str) -> int:
    """How many looks are behind one look's and centre's moments in covariance.csv."""
    return int(_noise_rows(cov, images, interval_s, kind).looks.iloc[0])


def noise_matrices(cov: pd.DataFrame, images: int, interval_s: float, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(Sx, Sy), px^2, of one look and centre from covariance.csv (KeyError naming the looks
    it holds when it has not this one)."""
    g = _noise_rows(cov, images, interval_s, kind)
    out = []
    for axis in "xy":
        a = g[g.axis == axis]
        S = np.zeros((int(images), int(images)))
        S[a.i.to_numpy(), a.j.to_numpy()] = a.moment_px2.to_numpy()
        out.append(S)
    return out[0], out[1]


def summarise_noise(trials: pd.DataFrame, looks, gross_px: float) -> pd.DataFrame:
    """Per centre, look and motion (and the moving ones pooled, covariance.csv's): how many
    looks hold a gross image (``gross_counts``), and over the looks without one (``looks``)
    the RMS error of an image, the part common to the look (RMS of each look's mean error),
    the fast part (``fast_variance``'s root), the correlation of the first and last images'
    errors and the mean drift from the first image to the last (px)."""
    groups = [(m, (m,)) for m in dict.fromkeys(trials.motion)] + [("moving", MOVING)]
    lines = []
    for images, interval in looks:
        for kind in CENTRES:
            for name, motions in groups:
                e = dict(zip("xy", look_errors(trials, images, interval, kind, motions, gross_px)))
                if not len(e["x"]):
                    continue
                line = {"row": f"{kind} {look_label(images, interval)} {name}", "look": look_label(images, interval),
                        "images": int(images), "interval_s": float(interval), "centre": kind, "motion": name,
                        "looks": len(e["x"]), **gross_counts(trials, images, interval, kind, motions, gross_px)}
                for axis in "xy":
                    ea = e[axis]
                    S = second_moments(ea)
                    first, last = ea[:, 0], ea[:, -1]
                    corr = float(np.corrcoef(first, last)[0, 1]) if len(ea) > 2 and first.std() > 0 and \
                        last.std() > 0 else math.nan
                    line.update({f"rms_{axis}": float(np.sqrt(np.mean(np.diag(S)))),
                                 f"common_{axis}": float(np.sqrt(np.mean(ea.mean(axis=1) ** 2))),
                                 f"fast_{axis}": math.sqrt(max(fast_variance(S), 0.0)),
                                 f"corr_first_last_{axis}": corr, f"drift_{axis}": float(np.mean(last - first))})
                lines.append(line)
    return pd.DataFrame(lines)


class LookNoise(Experiment):
    name = "look-noise"
    title = "Beyond the thesis: the noise inside a look (full-frame px)"
    help = ("The centres' errors inside a Table 4.2 look of known truth: the trial's settle at home, the disk still "
            "or moving as a trial's, the look's images at its spacing, each image against the calibrated pixel of "
            "the disk's true place (covariance.csv: the noise p5 compare-estimators' selector and IMM are told).")
    settings_class = LookNoiseSettings
    settings_name = "look-noise"
    calibration = True
    count = "bursts"
    count_help = "Looks per look and motion (default 96)."
    quick = {"bursts": 4}
    plots = ("look-noise.png",)
    units = ("full-frame px; an image's error = its centre minus the pixel the calibration maps onto the disk's "
             "true place; common = RMS of a look's mean error, fast = the frame-to-frame part "
             "(half the mean square of consecutive differences, rooted)")
    why_label = "Why it matters"

    def default_settings(self, path=None, spec=None):
        return replace(super().default_settings(path, spec), look=intercept_look(spec))

    def tasks(self, ctx: Context):
        s = ctx.settings
        tasks = []
        for images, interval in s.looks:
            look = look_of(s.look, ctx.spec, images, interval, estimator="cv")
            tasks += [NoiseLook(ctx.spec, ctx.calibration, look, m, b,
                                derive_seed(ctx.seed, self.name, look_label(images, interval), m, b))
                      for m in s.motions for b in range(s.bursts)]
        return tasks

    trial = staticmethod(noise_look)

    def summarise(self, ctx, records):
        trials = pd.DataFrame([r for rec in records for r in rec["rows"]])
        looks, gross = ctx.settings.looks, ctx.settings.look.gross_px
        return Outcome(trials, summarise_noise(trials, looks, gross), float(sum(r["sim_s"] for r in records)),
                       files={"covariance.csv": covariance_table(trials, looks, gross)})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        s = outcome.summary[outcome.summary.centre == "fractional"]
        fig, axes = pyplot().subplots(2, 1, figsize=(max(8.0, 0.8 * len(s)), 7), squeeze=False)
        for ax, axis in zip(axes[:, 0], "xy"):
            pos = np.arange(len(s))
            ax.bar(pos - 0.2, s[f"common_{axis}"], 0.4, label="common to the look (RMS of its mean)")
            ax.bar(pos + 0.2, s[f"fast_{axis}"], 0.4, label="frame to frame")
            ax.set_xticks(pos, [f"{r.images} img\n{r.motion}" for r in s.itertuples()], fontsize=7)
            ax.set(ylabel=f"error in {axis} (full-frame px)",
                   title=f"the noise inside a look, {axis} (fractional centres)")
            ax.legend(fontsize=7)
        save(fig, out / "look-noise.png")


EXPERIMENT = LookNoise()
