"""The linear rows against the linear motion's speed: how much of Table 4.2 the speed's
last figure moves (``p5 reproduce`` writes it into ``results/speed-curve``).

The thesis gives the speed as "measured at 36 pixels/sec" (ch. IV), a figure of a 1985
measurement whose method it does not give, so the plant's ``targets.linear_speed_px_s``
is an identified number inside [31.7, 36.5] (plant.toml's [ranges]).  What the speed does
to the thesis's estimator is mostly geometry: the disk moves v x 17/60 s / 2 zoomed px
between images, and when that is not a whole number the INTEGER centres' second
difference (the estimator's correction, multiplied by T/dT) is non-zero in a share of the
looks that depends on the sub-pixel phase: an "event".  So the event fraction and the
rows' means and standard deviations are run at each speed of ``speeds_px_s`` on the
run's plant (the same seed at every speed: common random numbers), the thesis's own
numbers beside them.

``curve.csv``: one line per speed, row and axis: mean, median and std of |error|, the
event fraction, the catch-up share, the thesis's mean and std; ``speed-curve.png``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path


from .lazy import lazy_module
from .plant.spec import SpecError
from .settings import SettingsError, load_settings

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class SpeedCurveSettings:
    """experiments/speed-curve.toml."""

    speeds_px_s: tuple[float, ...]
    horizons_s: tuple[float, ...]
    trials: int

    def __post_init__(self):
        if len(self.speeds_px_s) < 2:
            raise SettingsError("speeds_px_s must give at least two speeds")
        if self.trials < 2:
            raise SettingsError(f"trials must be at least 2, not {self.trials}")
        if not self.horizons_s:
            raise SettingsError("horizons_s must give at least one estimation time")


def load_speed_curve(path=None) -> SpeedCurveSettings:
    return load_settings(SpeedCurveSettings, "speed-curve", path)


def speed_folder(v: float) -> str:
    return f"v{v:.2f}".replace(".", "_")


def run_speed_curve(spec, cal, seed: int, out: Path, run, settings: SpeedCurveSettings | None = None,
                    progress=None) -> pd.DataFrame:
    """The linear rows at every speed into ``out/vNN_NN`` (each the output contract of
    ``p5 intercept-linear``), then ``curve.csv`` and ``speed-curve.png`` in ``out``; a
    speed the plant refuses (its change threshold would call the motion still, or the disk
    would leave the field) is a line with its reason and no numbers.  On ``run.resume`` a
    finished speed of the same plant is kept."""
    from .experiment import Context
    from .output import write_csv, write_json_atomic
    from .protocols.intercept import LINEAR
    from .provenance import provenance
    from .runner import is_complete, made_by, run_experiment

    s = settings or load_speed_curve()
    t_wall = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = dataclasses.replace(LINEAR.default_settings(spec=spec), horizons_s=tuple(s.horizons_s), trials=s.trials)
    lines = []
    for i, v in enumerate(s.speeds_px_s):
        d = out / speed_folder(v)
        try:
            sp = spec.with_overrides({"targets": {"linear_speed_px_s": float(v)}})
            if not (run.resume and is_complete(d) and made_by(d, sp)):
                d.mkdir(parents=True, exist_ok=True)
                run_experiment(LINEAR, d, Context(sp, seed, base, cal),
                               dataclasses.replace(run, progress=progress(f"{v:g} px/s") if progress else None),
                               plots=False)
        except SpecError as exc:
            lines.append({"speed_px_s": float(v), "refused": str(exc)})
            continue
        lines += curve_lines(v, d)
    curve = pd.DataFrame(lines)
    write_csv(out / "curve.csv", curve)
    plot_curve(curve, out / "speed-curve.png", float(spec.targets.linear_speed_px_s))
    write_json_atomic(out / "manifest.json", {
        "experiment": "speed-curve", **provenance(), "seed": seed, "speeds_px_s": [float(v) for v in s.speeds_px_s],
        "horizons_s": [float(h) for h in s.horizons_s], "trials": s.trials,
        "wall_seconds": round(time.perf_counter() - t_wall, 3), **run.info(), "spec": spec.as_dict()})
    return curve


def curve_lines(v: float, folder: Path) -> list[dict]:
    """The lines of one speed's run: per row and axis its statistics beside the thesis's."""
    from .reference import thesis_tables

    ref = thesis_tables()
    ref = ref[ref.table == "4.2"].set_index(["row", "quantity"]).value
    summary = pd.read_csv(folder / "summary.csv")
    out = []
    for r in summary.itertuples():
        for a in ("x", "y"):
            role = "active" if a == r.axis else "inactive"
            out.append({"speed_px_s": float(v), "row": r.row, "axis": a, "role": role,
                        "mean_err": getattr(r, f"mean_err_{a}"), "median_err": getattr(r, f"median_err_{a}"),
                        "std": getattr(r, f"std_{a}"), "event_fraction": getattr(r, f"events_{a}"),
                        "catch_up": r.catch_up, "ok": r.ok,
                        "thesis_mean_err": float(ref.get((r.row, f"mean_err_{a}"), math.nan)),
                        "thesis_std": float(ref.get((r.row, f"std_{a}"), math.nan)), "refused": ""})
    return out


def plot_curve(curve: pd.DataFrame, path: Path, plant_speed: float) -> None:
    """Event fraction, mean |error| and std against the speed, per row and axis, the
    thesis's numbers dashed and the plant's own speed marked."""
    from .plots import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ok = curve[curve.refused == ""] if len(curve) else curve  # every line has "refused"
    for k, ((row, axis), g) in enumerate(ok.groupby(["row", "axis"], sort=False) if len(ok) else []):
        g = g.sort_values("speed_px_s")
        label = f"{row}, {axis} ({g.role.iloc[0]})"
        colour = f"C{k}"
        axes[0].plot(g.speed_px_s, g.event_fraction, "o-", color=colour, label=label)
        axes[1].plot(g.speed_px_s, g.mean_err, "o-", color=colour)
        axes[1].axhline(g.thesis_mean_err.iloc[0], color=colour, ls="--", lw=0.8)
        axes[2].plot(g.speed_px_s, g["std"], "o-", color=colour)
        axes[2].axhline(g.thesis_std.iloc[0], color=colour, ls="--", lw=0.8)
    for ax, what in zip(axes, ("event fraction (INTEGER second difference != 0)", "mean |error| (full-frame px)",
                               "std of |error| (full-frame px)")):
        ax.axvline(plant_speed, color="k", lw=0.6)
        ax.set(xlabel="linear speed (full-frame px/s)", title=what)
    axes[0].legend(fontsize=7)
    fig.suptitle("The linear rows against the speed (dashed: the thesis; vertical: the plant's speed)")
    save(fig, path)
