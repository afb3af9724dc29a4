"""``p5 sensitivity``: which open parameter moves which thesis statistic.

The plant's unknowns (plant.toml, each with its admissible range) and the experiments'
open settings (the listing's illegible change threshold, the target speeds the thesis
states loosely) are the factors; every statistic the thesis reports (Table 4.1's average
sigmas, the repeatability sigmas, the robot move time, every Table 4.2 mean |error| and
standard deviation) is an output.  The design is Morris's elementary effects
(SALib's ``morris.sample``: ``trajectories`` one-at-a-time paths over a grid of
``levels`` levels per factor, (k + 1) points each); at every point the plant is
calibrated and the thesis's experiments run at the reduced counts of
``experiments/sensitivity.toml`` with the *same seed* (common random numbers: two points
differ by their parameters, not by their noise).  ``SALib.analyze.morris`` then gives per
statistic and factor mu* (the mean absolute elementary effect, in the statistic's unit,
over the factor's whole range) and sigma (its spread: interaction or nonlinearity).

Writes ``effects.csv`` (statistic, parameter, mu_star, mu_star_conf, sigma, mu, for the
Table 4.2 means their standard error at the design's trial count (``noise_se``), the run
counts), ``points.csv`` (the design), ``values.csv`` (every statistic at every point),
``effects.png`` (the heat map, statistic x parameter, mu* over each statistic's largest)
and ``manifest.json``; each point's experiment folders go under ``points/`` (the
resumable working files; ``--resume`` keeps finished points).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import SpecError, read_toml
from .lazy import lazy_module
from .names import Statistic, Table42Row
from .plant.spec import load_spec
from .points import Factor, parse_factor, point_statistics, POINT_EXPERIMENTS, points_wall_s, run_plant_point
from .settings import settings_path

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class SensitivityConfig:
    """experiments/sensitivity.toml, checked."""

    trajectories: int
    levels: int
    seed: int
    counts: dict
    factors: tuple[Factor, ...]
    source: str

    @property
    def points(self) -> int:
        return self.trajectories * (len(self.factors) + 1)


def load_sensitivity(path: str | Path | None = None) -> SensitivityConfig:
    """Read and check a sensitivity file (default: the package's); SpecError names what is
    wrong and what is allowed."""
    path = Path(path) if path is not None else settings_path("sensitivity")
    data = read_toml(path, "sensitivity")
    src = str(path)
    known = {"method", "trajectories", "levels", "seed", "counts", "factors"}
    extra = set(data) - known
    if extra:
        raise SpecError(f"{src}: unknown key(s) {', '.join(sorted(extra))}; allowed: {', '.join(sorted(known))}")
    if data.get("method", "morris") != "morris":
        raise SpecError(f"{src}: method must be 'morris' (elementary effects), not {data['method']!r}")

    def whole(key, lo, default=None):
        v = data.get(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < lo:
            raise SpecError(f"{src}: {key} must be a whole number >= {lo}, not {v!r}")
        return v

    trajectories, levels, seed = whole("trajectories", 2), whole("levels", 2), whole("seed", 0, 0)
    if levels % 2:
        raise SpecError(f"{src}: levels must be even (Morris's grid jump is levels / 2), not {levels}")
    counts = data.get("counts", {})
    need = {"static_measurements": 2, "repeatability_trials": 2, "intercept_trials": 2}
    for key, lo in need.items():
        v = counts.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < lo:
            raise SpecError(f"{src}: [counts] {key} must be a whole number >= {lo}, not {v!r}")
    runs = counts.get("static_runs", ["A"])
    if not isinstance(runs, list) or not runs or not all(isinstance(r, str) for r in runs):
        raise SpecError(f"{src}: [counts] static_runs must be a list of run letters, e.g. [\"A\"]")
    unknown = set(counts) - set(need) - {"static_runs"}
    if unknown:
        raise SpecError(f"{src}: [counts] has unknown key(s) {', '.join(sorted(unknown))}; "
                        f"allowed: {', '.join([*need, 'static_runs'])}")
    factors = []
    raw = data.get("factors", {})
    if not isinstance(raw, dict) or len(raw) < 2:
        raise SpecError(f"{src}: [factors] must give at least two factors, NAME = [lower, upper]")
    for name, bounds in raw.items():
        factors.append(parse_factor(name, bounds, src))
    return SensitivityConfig(trajectories, levels, seed, {**counts, "static_runs": runs}, tuple(factors), src)


# ------------------------------------------------------------------ design
def problem(cfg: SensitivityConfig) -> dict:
    """SALib's problem: the factors and their bounds."""
    return {"num_vars": len(cfg.factors), "names": [f.name for f in cfg.factors],
            "bounds": [[f.lower, f.upper] for f in cfg.factors]}


def design(cfg: SensitivityConfig) -> np.ndarray:
    """The Morris design, (points, factors): ``trajectories`` paths on ``levels`` levels
    (SALib, seeded by the file's seed: the same file gives the same points)."""
    from SALib.sample import morris as morris_sample

    return morris_sample.sample(problem(cfg), N=cfg.trajectories, num_levels=cfg.levels, seed=cfg.seed)


def run_point(cfg: SensitivityConfig, x, folder: Path, run, base=None) -> pd.Series:
    """One design point: its plant calibrated, the thesis's experiments at the point's
    counts, all with the file's seed; its statistics.  A finished point is kept on resume."""
    run_plant_point(cfg.factors, x, cfg.counts, {name: {} for name in POINT_EXPERIMENTS}, cfg.seed, folder, run, base)
    return point_statistics(folder)


def run_sensitivity(cfg: SensitivityConfig, out: Path, run, on_point=None, base=None) -> pd.DataFrame:
    """Every point of the design into ``out/points/NNN``, then effects.csv, points.csv,
    values.csv, effects.png and manifest.json in ``out``; returns effects.csv's frame.
    ``base``: the plant the factors vary around (default the identified plant)."""
    base = load_spec() if base is None else base
    from SALib.analyze import morris as morris_analyze

    from .provenance import provenance
    from .output import write_csv, write_json_atomic

    X = design(cfg)
    names = [f.name for f in cfg.factors]
    points = pd.DataFrame(X, columns=names)
    points.insert(0, "point", [f"{i:03d}" for i in range(len(X))])
    from .calibration import CalibrationError

    rows, failed = [], {}
    for i, x in enumerate(X):
        try:
            rows.append(dict(run_point(cfg, x, out / "points" / f"{i:03d}", run, base)))
        except CalibrationError as exc:  # an admissible plant the thesis's calibration cannot run
            rows.append({})
            failed[i] = str(exc)
        if on_point:
            on_point(i, len(X))
    keep = complete_trajectories(len(X), len(cfg.factors), failed)
    if not keep.any():
        raise SpecError(f"every trajectory of the design has a point the calibration cannot run: {failed}")
    t_analysis = time.perf_counter()
    values = pd.DataFrame(rows)
    values.insert(0, "point", points.point)
    points["refused"] = [failed.get(i, "") for i in range(len(X))]
    effects = []
    noise = standard_errors(values, cfg)
    kept = int(keep.sum()) // (len(cfg.factors) + 1)
    for stat in values.columns[1:]:
        y = values[stat].to_numpy(dtype=float)[keep]
        if not np.isfinite(y).all():
            continue  # a statistic some point could not give (a row of lost trials) has no effects
        si = morris_analyze.analyze(problem(cfg), X[keep], y, num_levels=cfg.levels, seed=cfg.seed)
        for k, name in enumerate(names):
            effects.append({"statistic": stat, "parameter": name, "mu_star": float(si["mu_star"][k]),
                            "mu_star_conf": float(si["mu_star_conf"][k]), "sigma": float(si["sigma"][k]),
                            "mu": float(si["mu"][k]), "noise_se": noise.get(stat, float("nan")),
                            "points": int(keep.sum()), "trajectories": kept,
                            "levels": cfg.levels, "static_measurements": cfg.counts["static_measurements"],
                            "repeatability_trials": cfg.counts["repeatability_trials"],
                            "intercept_trials_per_row": cfg.counts["intercept_trials"]})
    effects = pd.DataFrame(effects)
    write_csv(out / "points.csv", points)
    write_csv(out / "values.csv", values)
    write_csv(out / "effects.csv", effects)
    plot_effects(effects, out / "effects.png")
    write_json_atomic(out / "manifest.json", {
        "experiment": "sensitivity", "method": "morris (SALib)", "source": cfg.source, "seed": cfg.seed,
        "trajectories": cfg.trajectories, "levels": cfg.levels, "points": len(X), "counts": cfg.counts,
        "trajectories_used": kept, "refused_points": {f"{i:03d}": why for i, why in failed.items()},
        "factors": {f.name: [f.lower, f.upper] for f in cfg.factors},
        # the points' own wall seconds (so a resumed run counts what its points took) and the analysis's
        "wall_seconds": round(sum(points_wall_s(out / "points" / p) for i, p in enumerate(points.point) if i not in failed)
                        + time.perf_counter() - t_analysis, 1),
        "spec": base.as_dict(),
        **run.info(), **provenance()})
    return effects


def complete_trajectories(n_points: int, factors: int, failed) -> np.ndarray:
    """Which design points to analyse: those of every trajectory (``factors`` + 1
    consecutive points of Morris's design) none of whose points ``failed`` (indices).  An
    elementary effect needs both ends of its step, so a trajectory with a point the
    experiments could not run is left out whole and the effects rest on the others."""
    per = factors + 1
    keep = np.ones(n_points, dtype=bool)
    for i in failed:
        t = int(i) // per
        keep[t * per:(t + 1) * per] = False
    return keep


def standard_errors(values: pd.DataFrame, cfg: SensitivityConfig) -> dict:
    """Each Table 4.2 mean |error|'s standard error at the design's trial count, px: its row's
    standard deviation over sqrt(trials), the median over the points.  An elementary effect
    of a mean is a difference of two such means, so mu* much below ~1.4 x this is within the
    trials' own noise (common random numbers make it less, but only where the change keeps
    the same pixels crossed)."""
    out = {}
    n = cfg.counts["intercept_trials"]
    for stat in values.columns[1:]:
        st = Statistic.parse(stat)
        if st.table42 is not None and st.quantity.startswith("mean_err_"):
            sd = str(st.with_quantity(f"std_{st.axis}"))
            if sd in values:
                out[stat] = float(np.nanmedian(values[sd].to_numpy(dtype=float)) / np.sqrt(n))
    return out


def plot_effects(effects: pd.DataFrame, path: Path) -> None:
    """The heat map: statistic x parameter, mu* over the thesis's value of the statistic
    (an effect as a fraction of what is measured, so colours compare across rows), on a
    log scale; a statistic the thesis gives no number for is left blank."""
    from matplotlib.colors import LogNorm

    from .plots import pyplot, save
    from .reference import thesis_tables

    m = effects.pivot(index="statistic", columns="parameter", values="mu_star")
    m = m[[c for c in effects.parameter.unique()]].loc[list(dict.fromkeys(effects.statistic))]
    ref = thesis_tables()
    stats = [Statistic.parse(s) for s in m.index]
    thesis = {}
    for st in stats:
        hit = ref[(ref.row == st.row) & (ref.quantity == st.quantity)]
        thesis[str(st)] = abs(float(hit.value.iloc[0])) if len(hit) else np.nan
    rel = m.div(pd.Series(thesis).reindex(m.index).replace(0, np.nan), axis=0)
    values = rel.to_numpy(dtype=float)
    shown = values[np.isfinite(values) & (values > 0)]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(3 + 0.45 * rel.shape[1], 2 + 0.25 * rel.shape[0]))
    norm = LogNorm(vmin=max(float(shown.min()), 1e-3 * float(shown.max())), vmax=float(shown.max())) if len(shown) else None
    im = ax.imshow(np.where(values > 0, values, np.nan), aspect="auto", cmap="viridis", norm=norm)
    ax.set_xticks(range(rel.shape[1]), [c.replace("plant.", "").replace("settings.", "") for c in rel.columns],
                  rotation=70, ha="right", fontsize=7)
    ax.set_yticks(range(rel.shape[0]), [f"{st.experiment}, {st.row}: {st.quantity}" for st in stats], fontsize=7)
    fig.colorbar(im, ax=ax, label="mu* / the thesis's value (log; blank: no effect)")
    ax.set_title("What moves what: Morris elementary effects, as a fraction of the thesis's number")
    save(fig, path)


def top_effects(effects: pd.DataFrame, statistics, n: int = 5) -> pd.DataFrame:
    """The ``n`` parameters with the largest mean mu* over ``statistics`` (names in
    effects.csv): parameter, mean mu_star, mean sigma."""
    e = effects[effects.statistic.isin(list(statistics))]
    g = e.groupby("parameter")[["mu_star", "sigma"]].mean().sort_values("mu_star", ascending=False)
    return g.head(n).reset_index()


def axis_role(row: str, quantity: str) -> str | None:
    """"active" or "inactive" for a linear Table 4.2 row's mean |error| on the axis of its
    motion or the other one (``linear x T=3``, ``mean_err_y``: inactive); None otherwise."""
    r = Table42Row.maybe(row)
    if r is None or r.motion != "linear" or quantity not in ("mean_err_x", "mean_err_y"):
        return None
    return r.role(quantity[-1])


def inactive_statistics(effects: pd.DataFrame) -> list[str]:
    """The Table 4.2 statistics of the inactive axis: x on the linear-y rows, y on linear-x."""
    return [str(st) for st in map(Statistic.parse, effects.statistic.unique())
            if axis_role(st.row, st.quantity) == "inactive"]
