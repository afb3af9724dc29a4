"""Table 4.1: the static image-processing error (thesis ch. IV, p. 69-71).

A run: a plant seeded from (experiment seed, row), the arm holding home under power, the
disk placed so that it is imaged at the thesis's mean pixel for that position, then
``measurements`` fresh frames ``interval_s`` apart, each searched by every centre method.
Centres are zoomed px from the top-left (Table 4.1's unit); R = sqrt(x^2 + y^2).

Then the plant diagnostic Table 4.2 depends on: ``bursts`` three-image bursts of the same
still disk, the interception's snap, wait ``burst_interval_s``, snap, wait, snap, one
every ``BURST_GAP_S``.  The thesis's estimator multiplies the burst's second difference
x3 - 2 x2 + x1 by T/dT, so a still disk's within-burst motion is what its inactive axis
sees: ``bursts.csv`` holds each burst's second difference of the sub-pixel centroid
(moments) and of the listing's INTEGER cross-hairs centre, and summary.csv its RMS and
the fraction of bursts whose INTEGER second difference is non-zero (an "event").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..experiment import Context, Experiment, Outcome, replace
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec, Static
from ..reference import thesis_tables
from ..seeding import derive_seed
from ..settings import SettingsError, flag
from ..vision import METHODS, UnusableFrame, centres, crosshairs_centre

pd = lazy_module("pandas", __name__, "pd")
NAME = "static-imaging"
TABLE = "4.1"
QUANTITIES = ["mean_x", "mean_y", "mean_R", "std_x", "std_y", "std_R"]


def _seconds(text: str) -> float:
    """--held-series's lengths: seconds (the settings check they are two and >= 0)."""
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a length in seconds; give two, FAST,SLOW") from None


@dataclass(frozen=True)
class StaticSettings:
    """experiments/static-imaging.toml."""

    measurements: int
    runs: tuple[str, ...]
    positions: int
    interval_s: float
    settle_s: float
    laser_on: bool
    methods: tuple[str, ...]
    acf_max_lag: int
    held_series_s: tuple[float, float] = flag(
        name="--held-series", multiple=True, unique=False, parse=_seconds, metavar="FAST,SLOW", units="s",
        help="Seconds of the two held-pose series for the Allan deviation: back-to-back snaps, one snap a second "
             "(default 30,1200; 0,0 leaves them out)")
    bursts: int = 0
    burst_interval_s: float = 0.25

    def __post_init__(self):
        if self.measurements < 1:
            raise SettingsError(f"measurements must be at least 1, not {self.measurements}")
        if not 1 <= self.positions <= 5:
            raise SettingsError(f"positions must be 1 to 5 (Table 4.1's), not {self.positions}")
        if any(m not in STATIC_METHODS for m in self.methods) or "crosshairs" not in self.methods:
            raise SettingsError(f"methods must include crosshairs and be some of {', '.join(STATIC_METHODS)}")
        if self.bursts < 0:
            raise SettingsError(f"bursts must be a whole number >= 0, not {self.bursts}")
        if not 0 < self.burst_interval_s <= 5.0:
            raise SettingsError(f"burst_interval_s must be seconds in (0, 5], not {self.burst_interval_s}")
        if len(self.held_series_s) != 2 or not all(0 <= v < math.inf for v in self.held_series_s):
            raise SettingsError(f"held_series_s must be two lengths FAST,SLOW >= 0 s (back to back, one snap a "
                                f"second), not {list(self.held_series_s)}", "--held-series")


@dataclass(frozen=True)
class StaticTask:
    """One run of Table 4.1 (a row: position and run letter)."""

    spec: PlantSpec
    row: str
    position: int
    run: str
    seed: int
    target_px: tuple[float, float]
    measurements: int
    interval_s: float
    settle_s: float
    laser_on: bool
    methods: tuple[str, ...]
    held: bool = False  # a held-pose series (HELD_SERIES) rather than a Table 4.1 run
    bursts: int = 0  # three-image bursts after the measurements (the within-burst diagnostic)
    burst_interval_s: float = 0.25


#: The held-pose series' names (rows of allan.csv's series "held", never of Table 4.1) and
#: the interval between their snaps, s (0: back to back).
HELD_SERIES = {"held-fast": 0.0, "held-slow": 1.0}
#: Their centre method: the area centroid, sub-pixel, so the pixel grid hides no slow motion.
HELD_METHOD = "moments"
#: Sim seconds from the end of one diagnostic burst to the start of the next.
BURST_GAP_S = 1.0


def row_names(positions: int, runs) -> list[str]:
    return [f"{p}{r}" for p in range(1, positions + 1) for r in runs]


def thesis_position_px(position: int) -> tuple[float, float]:
    """Where the thesis saw the object at position ``position``: its mean (x, y) over runs
    A and B of Table 4.1, zoomed px (used only to place the disk)."""
    ref = thesis_tables()
    ref = ref[(ref.table == TABLE) & ref.row.str.startswith(str(position))]
    return (float(ref[ref.quantity == "mean_x"].value.mean()), float(ref[ref.quantity == "mean_y"].value.mean()))


def object_xy_for_pixel(plant: Plant, px) -> tuple[float, float]:
    """Base (x, y) cm at which the disk's top face is imaged at zoomed pixel ``px`` from the
    camera's present pose (the operator placing the object; pinhole K, no measurement)."""
    T_base_cam = plant.camera_pose()
    ray_cam = np.linalg.solve(plant.intrinsics.K_zoom, [px[0], px[1], 1.0])
    ray_base = T_base_cam[:3, :3] @ ray_cam
    top_z = plant.spec.object.thickness_cm
    s = (top_z - T_base_cam[2, 3]) / ray_base[2]
    p = T_base_cam[:3, 3] + s * ray_base
    return float(p[0]), float(p[1])


#: Table 4.1's centre methods: "crosshairs" is the listing's (INTEGER zoomed pixels, every
#: midpoint and average truncated, as the program printed them: every mean in Table 4.1 is
#: a multiple of 0.001 over 1000 samples); "crosshairs-half" keeps the half-pixel midpoints.
STATIC_METHODS = ("crosshairs", "crosshairs-half", *(m for m in METHODS if m != "crosshairs"))


def centre_of(binary, method: str):
    """The first object's centre by ``method`` (zoomed px), or None."""
    if method in ("crosshairs", "crosshairs-half"):
        return crosshairs_centre(binary, integer=method == "crosshairs")
    try:
        found = centres(binary, method=method, first=True)
    except UnusableFrame:  # outlines past the turtle's budget: no centre in this frame
        return None
    return found[0] if found else None


def static_run(task: StaticTask) -> dict:
    """One run of Table 4.1: ``{"rows": [one record per measurement and method], "sim_s":
    sim seconds used}``."""
    rows = []
    with Plant(seed=task.seed, spec=task.spec) as plant:
        plant.laser_on = bool(task.laser_on)
        plant.step(task.settle_s)  # the drives settle (and the mount sags) before the disk is placed
        xy = object_xy_for_pixel(plant, task.target_px)
        plant.place_object(Static(*xy))
        if task.held:  # the still disk straight under the camera, sampled for its time structure
            return {"held": [{"series": task.row, "t_s": m["t_s"], "x": m["x"], "y": m["y"]}
                             for m in measure_still(plant, task.measurements, task.interval_s, task.methods)],
                    "sim_s": plant.now}
        for m in measure_still(plant, task.measurements, task.interval_s, task.methods):
            rows.append({"row": task.row, "position": task.position, "run": task.run,
                         "seed": task.seed, **m, "R": math.hypot(m["x"], m["y"]),
                         "object_x_cm": xy[0], "object_y_cm": xy[1]})
        bursts = [{"row": task.row, **b} for b in measure_bursts(plant, task.bursts, task.burst_interval_s)]
        return {"rows": rows, "bursts": bursts, "sim_s": plant.now}


def measure_bursts(plant: Plant, bursts: int, interval_s: float):
    """``bursts`` three-image bursts of the still disk as the interception takes them (snap,
    wait ``interval_s``, snap, wait, snap), ``BURST_GAP_S`` apart: yields {burst, t_s,
    d2_x, d2_y (the sub-pixel centroid's second difference x3 - 2 x2 + x1, zoomed px; NaN
    if a frame lost the disk), d2i_x, d2i_y (the INTEGER cross-hairs centres')}."""
    for b in range(int(bursts)):
        if b:
            plant.step(BURST_GAP_S)
        sub, whole, t0 = [], [], plant.now
        for k in range(3):
            if k:
                plant.step(interval_s)
            frame = plant.snap()
            sub.append(centre_of(frame.binary, "moments"))
            whole.append(centre_of(frame.binary, "crosshairs"))
        rec = {"burst": b, "t_s": round(t0, 6)}
        for name, cs in (("d2", sub), ("d2i", whole)):
            ok = all(c is not None for c in cs)
            for i, a in enumerate("xy"):
                rec[f"{name}_{a}"] = float(cs[2][i] - 2 * cs[1][i] + cs[0][i]) if ok else math.nan
        yield rec


def measure_still(plant: Plant, measurements: int, interval_s: float, methods):
    """Fresh frames ``interval_s`` apart, each through every centre method: yields
    {measurement, t_s, method, status, x, y} (zoomed px; NaN when lost).  With injected
    faults each row also has ``fault``: the frame fault that touched it ("" if none), and
    such a row's status is ``fault:KIND`` (p5cli.faults)."""
    t0 = plant.now
    marked = plant.faults.active
    for i in range(int(measurements)):
        plant.step(max(0.0, t0 + i * interval_s - plant.now))
        frame = plant.snap()
        for method in methods:
            c = centre_of(frame.binary, method)
            x, y = c if c is not None else (math.nan, math.nan)
            row = {"measurement": i, "t_s": round(frame.t_s, 6), "method": method,
                   "status": "ok" if c is not None else "lost", "x": x, "y": y}
            if marked:
                row["fault"] = frame.fault or ""
                if frame.fault:
                    row["status"] = f"fault:{frame.fault}"
            yield row


def make_tasks(spec: PlantSpec, settings: StaticSettings, seed: int) -> list[StaticTask]:
    """Table 4.1's runs, then the two held-pose series (``HELD_SERIES``; none of length 0)."""
    tasks = [StaticTask(spec, f"{p}{r}", p, r, derive_seed(seed, NAME, f"{p}{r}"), thesis_position_px(p),
                        settings.measurements, float(settings.interval_s), float(settings.settle_s),
                        bool(settings.laser_on), tuple(settings.methods), bursts=int(settings.bursts),
                        burst_interval_s=float(settings.burst_interval_s))
             for p in range(1, int(settings.positions) + 1) for r in settings.runs]
    snap_s = max(1, int(spec.camera.readout_frames)) / float(spec.camera.fps)  # back to back: a snap's readout
    w, h = (n / spec.camera.zoom for n in spec.camera.full_size_px)
    centre = (w / 2 - 0.5, h / 2 - 0.5)  # the zoomed image's centre, px from the top-left pixel's centre
    for (name, interval), length in zip(HELD_SERIES.items(), settings.held_series_s):
        n = int(length / max(interval, snap_s))
        if n >= 1:
            tasks.append(StaticTask(spec, name, 0, "", derive_seed(seed, NAME, name), centre, n, interval,
                                    float(settings.settle_s), False, (HELD_METHOD,), held=True))
    return tasks


# ----------------------------------------------------------------- analysis
def _stats(df: pd.DataFrame) -> dict:
    ok = df[df.status == "ok"]
    out = {"n_ok": len(ok), "n_lost": int((df.status != "ok").sum())}
    for q in ("x", "y", "R"):
        out[f"mean_{q}"] = float(ok[q].mean()) if len(ok) else math.nan
        out[f"std_{q}"] = float(ok[q].std(ddof=1)) if len(ok) > 1 else math.nan
    return out


def summarise(trials: pd.DataFrame, method: str = "crosshairs") -> pd.DataFrame:
    """Table 4.1: one line per run (1A ... 5B) plus ``average`` (the mean of the runs' standard
    deviations, as the thesis averages), for one centre method."""
    t = trials[trials.method == method]
    lines = [{"row": row, "method": method, **_stats(g)} for row, g in t.groupby("row", sort=False)]
    df = pd.DataFrame(lines)
    avg = {"row": "average", "method": method, "n_ok": int(df.n_ok.sum()), "n_lost": int(df.n_lost.sum())}
    for q in QUANTITIES:
        avg[q] = float(df[q].mean()) if q.startswith("std") else math.nan
    df = pd.concat([df, pd.DataFrame([avg])], ignore_index=True)
    return df[["row", "method", *QUANTITIES, "n_ok", "n_lost"]]


def burst_statistics(bursts: pd.DataFrame, rows) -> pd.DataFrame:
    """Per run and on average (the mean over runs, as Table 4.1 averages): the RMS of the
    still disk's within-burst second difference of the sub-pixel centroid (``d2_rms_x``,
    ``d2_rms_y``, zoomed px) and the fraction of bursts whose INTEGER cross-hairs second
    difference is non-zero (``events_x``, ``events_y``); NaN where a run took no bursts."""
    cols = ["d2_rms_x", "d2_rms_y", "events_x", "events_y", "bursts"]
    out = []
    for row in rows:
        g = bursts[bursts.row == row] if len(bursts) else bursts
        line = {"row": row, "bursts": len(g)}
        for a in "xy":
            d = g[f"d2_{a}"].dropna() if len(g) else pd.Series(dtype=float)
            di = g[f"d2i_{a}"].dropna() if len(g) else pd.Series(dtype=float)
            line[f"d2_rms_{a}"] = float(np.sqrt(np.mean(d ** 2))) if len(d) else math.nan
            line[f"events_{a}"] = float((di != 0).mean()) if len(di) else math.nan
        out.append(line)
    df = pd.DataFrame(out, columns=["row", *cols])
    avg = {c: float(df[c].mean()) for c in cols[:4]} | {"row": "average", "bursts": int(df.bursts.sum())}
    return pd.concat([df, pd.DataFrame([avg])], ignore_index=True)


def methods_table(trials: pd.DataFrame) -> pd.DataFrame:
    """Every method's Table 4.1 side by side (std of x, y, R per run and averaged)."""
    return pd.concat([summarise(trials, m) for m in trials.method.unique()], ignore_index=True)


def _acf(v: np.ndarray, max_lag: int) -> np.ndarray:
    """Sample autocorrelation of a series with gaps (NaN), lags 0..max_lag."""
    v = np.asarray(v, dtype=float)
    ok = np.isfinite(v)
    d = np.where(ok, v - np.nanmean(v), 0.0)
    var = np.sum(d * d) / max(ok.sum(), 1)
    out = []
    for k in range(max_lag + 1):
        both = ok[: len(v) - k] & ok[k:]
        out.append(np.sum(d[: len(v) - k] * d[k:]) / max(both.sum(), 1) / var if var > 0 else math.nan)
    return np.array(out)


def _allan(v: np.ndarray, interval_s: float) -> list[tuple[float, float]]:
    """Non-overlapping Allan deviation at tau = m interval_s, m = 1, 2, 4, ... (gaps dropped)."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    out = []
    m = 1
    while len(v) // m >= 4:
        means = v[: (len(v) // m) * m].reshape(-1, m).mean(axis=1)
        out.append((m * interval_s, float(np.sqrt(0.5 * np.mean(np.diff(means) ** 2)))))
        m *= 2
    return out


def time_scales(trials: pd.DataFrame, interval_s: float, max_lag: int, method: str = "crosshairs"):
    """Autocorrelation and Allan deviation of the centre over each run: (acf, allan) frames."""
    acf_rows, allan_rows = [], []
    t = trials[trials.method == method]
    for row, g in t.groupby("row", sort=False):
        g = g.sort_values("measurement")
        for axis in ("x", "y"):
            v = g[axis].to_numpy()
            for k, r in enumerate(_acf(v, min(max_lag, len(v) - 1))):
                acf_rows.append({"row": row, "axis": axis, "lag": k, "lag_s": k * interval_s, "acf": r})
            for tau, adev in _allan(v, interval_s):
                allan_rows.append({"row": row, "axis": axis, "tau_s": tau, "allan_dev_px": adev})
    return pd.DataFrame(acf_rows), pd.DataFrame(allan_rows)


def held_allan(records: list) -> pd.DataFrame:
    """The held-pose series' Allan deviation, both series on one axis of averaging time:
    each from its own snap period up, the fast series where its averaging time is below
    the slow one's interval.  Rows as ``time_scales``'s, row = the series, series "held"."""
    rows = []
    for rec in records:
        if "held" not in rec or not rec["held"]:
            continue
        h = pd.DataFrame(rec["held"])
        name = h.series.iloc[0]
        period = float(np.mean(np.diff(h.t_s))) if len(h) > 1 else math.nan
        limit = HELD_SERIES["held-slow"] if name == "held-fast" else math.inf
        for axis in ("x", "y"):
            for tau, adev in _allan(h[axis].to_numpy(), period):
                if tau < limit:
                    rows.append({"row": name, "axis": axis, "tau_s": tau, "allan_dev_px": adev, "series": "held"})
    return pd.DataFrame(rows, columns=["row", "axis", "tau_s", "allan_dev_px", "series"])


def rows_of(results: list) -> pd.DataFrame:
    """The per-frame records of runs that return ``{"rows": [...], "sim_s": ...}``."""
    return pd.DataFrame([r for res in results for r in res["rows"]])


class StaticImaging(Experiment):
    name = NAME
    title = "Table 4.1: static image-processing error (zoomed px)"
    help = ("Table 4.1: centre scatter of a still object at 5 field positions, runs A and B.\n\nWrites trials.csv "
            "(one row per measurement and centre method), summary.csv (Table 4.1, cross-hairs, zoomed px), "
            "methods.csv (every method's scatter), comparison.csv, acf/allan CSV and PNG (the scatter's time scale) "
            "and manifest.json.")
    settings_class = StaticSettings
    settings_name = NAME
    table = TABLE
    count = "measurements"
    count_help = ("Measurements per run (default 1000, the thesis's); the held-pose series and the bursts "
                  "scale with it unless --held-series gives their lengths (--trials 50: 1.5 s, 60 s, 1 burst).")
    ran_column = "n_ok"
    quick = {"measurements": 50, "held_series_s": (10.0, 120.0), "bursts": 5}
    studied = True

    def configure(self, settings, opts: dict):
        """``--trials N`` scales the held-pose series and the bursts by N over the settings'
        measurements (a shorter run asks for shorter series: the Allan deviation then reaches
        a quarter of the shorter slow series), unless ``--held-series`` gives their lengths."""
        configured = super().configure(settings, opts)
        if opts.get("trials") is None or opts.get("held_series_s"):
            return configured
        scale = configured.measurements / settings.measurements
        if scale >= 1.0:
            return configured
        bursts = max(1, round(settings.bursts * scale)) if settings.bursts else 0
        return replace(configured, {"held_series_s": tuple(round(v * scale, 3) for v in settings.held_series_s),
                                    "bursts": bursts}, "--trials")

    def study_settings(self, settings, counts):
        """The studies' Table 4.1: their measurements, runs and positions (default all five),
        the cross-hairs alone, no held-pose series, and bursts of the still disk only where
        asked (``static_bursts``: their event fractions are then statistics too)."""
        return replace(settings, {"measurements": counts["static_measurements"], "runs": tuple(counts["static_runs"]),
                                  "positions": int(counts.get("static_positions", settings.positions)),
                                  "methods": ("crosshairs",), "held_series_s": (0.0, 0.0),
                                  "bursts": int(counts.get("static_bursts", 0))}, "[counts]")

    def study_statistics(self, comparison, every_row=False):
        """The sigmas (the means are where the disk was put), of the average unless ``every_row``."""
        keep = comparison.quantity.str.startswith("std") & (every_row | (comparison.row == "average"))
        return comparison[keep]

    plots = ("acf.png", "allan.png")
    units = "zoomed px from the top-left pixel's centre (Table 4.1); std with ddof=1"

    def tasks(self, ctx: Context):
        return make_tasks(ctx.spec, ctx.settings, ctx.seed)

    trial = staticmethod(static_run)

    def summarise(self, ctx, records):
        trials = rows_of([r for r in records if "rows" in r])
        acf, allan = time_scales(trials, float(ctx.settings.interval_s), int(ctx.settings.acf_max_lag))
        allan = pd.concat([allan.assign(series="table"), held_allan(records)], ignore_index=True)
        bursts = pd.DataFrame([b for r in records for b in r.get("bursts", [])],
                              columns=["row", "burst", "t_s", "d2_x", "d2_y", "d2i_x", "d2i_y"])
        summary = summarise(trials)
        summary = summary.merge(burst_statistics(bursts, summary.row[summary.row != "average"]), on="row", how="left")
        from ..output import status_counts

        return Outcome(trials, summary, sum(r["sim_s"] for r in records),
                       files={"methods.csv": methods_table(trials), "acf.csv": acf, "allan.csv": allan,
                              "bursts.csv": bursts},
                       counts=status_counts(trials[trials.method == "crosshairs"]),
                       manifest={"counts_by_method": {m: status_counts(g) for m, g in trials.groupby("method")}})

    def plot(self, ctx, outcome, out: Path) -> None:
        from .static_plots import plot_time_scales

        plot_time_scales(outcome.files["acf.csv"], outcome.files["allan.csv"], out / "acf.png", out / "allan.png",
                         f"held pose ({HELD_METHOD})")

    def headline(self, comparison):
        return comparison[comparison.row == "average"]


EXPERIMENT = StaticImaging()
