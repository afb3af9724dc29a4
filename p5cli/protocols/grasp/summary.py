"""The grasp's tables from its attempts: the success rate with its Wilson interval, the
time to grasp and the failures by class, per target and condition bin (``Grasp``) or per
target, law and speed (``GraspSweep``)."""

from __future__ import annotations

import math

import numpy as np

from ...lazy import lazy_module
from .records import TRIAL_COLUMNS

pd = lazy_module("pandas", __name__, "pd")

__all__ = ["TRIAL_COLUMNS", "BINNED", "wilson", "wilson_bars", "summarise_attempts", "summarise_sweep"]


#: The conditions summary.csv bins the success rate by (three equal bins over each's range).
BINNED = {"speed": "speed_range", "diameter_cm": "diameter_range_cm", "mass_kg": "mass_range_kg",
          "friction": "friction_range", "light": "light_range", "circle_radius_cm": "circle_radius_cm",
          "start_offset_cm": None}


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate k / n (95% for the default z); (nan, nan)
    for n = 0.  Unlike the normal approximation it stays inside [0, 1] and is honest at
    k = n: 100 of 100 gives [0.963, 1]."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def wilson_bars(g: pd.DataFrame) -> list:
    """matplotlib's yerr for summary rows: each rate's distance to its interval's ends."""
    return [(g.success_rate - g.ci_low).clip(lower=0), (g.ci_high - g.success_rate).clip(lower=0)]


def _line(tg: str, condition: str, bin_: str, g: pd.DataFrame) -> dict:
    ok = g[g.status == "ok"]
    faulted = g.status.str.startswith("fault:")
    fails = g[(g.status != "ok") & ~faulted].status.value_counts().sort_index()
    clean = len(g) - int(faulted.sum())  # attempts an injected fault touched count in neither the rate nor the time
    lo, hi = wilson(len(ok), clean)
    return {"target": tg, "condition": condition, "bin": bin_, "trials": len(g), "successes": len(ok),
            "success_rate": len(ok) / clean if clean else np.nan, "ci_low": lo, "ci_high": hi,
            "mean_time_s": float(ok.time_s.mean()) if len(ok) else np.nan,
            "std_time_s": float(ok.time_s.std(ddof=1)) if len(ok) > 1 else np.nan,
            "failures": "; ".join(f"{k} {v}" for k, v in fails.items()),
            **({"faulted": int(faulted.sum())} if faulted.any() else {})}


def summarise_attempts(trials: pd.DataFrame, targets, settings=None) -> pd.DataFrame:
    """Per target (condition "all"), then per target and condition bin: successes over the
    attempts no injected fault touched with the rate's Wilson 95% interval, the mean time
    to grasp of the successes and its spread, the failures by class."""
    lines = []
    for tg in targets:
        g = trials[trials.target == tg]
        lines.append(_line(tg, "all", "", g))
        if settings is None:
            continue
        for cond, key in BINNED.items():
            if cond == "speed":
                edges = np.asarray(settings.speed_bins, dtype=float)
                values = g[cond]
            elif cond == "start_offset_cm":
                values = np.hypot(g.start_dx_cm, g.start_dy_cm)
                lo, hi = 0.0, float(settings.start_offset_cm) * math.sqrt(2.0)
            else:
                values = g[cond]
                lo, hi = (float(v) for v in getattr(settings, key))
            if cond != "speed":
                if not hi > lo:
                    continue
                edges = np.linspace(lo, hi, 4)
            if values.isna().all():
                continue
            nb = len(edges) - 1
            idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, nb - 1)
            for b in range(nb):
                sel = g[(idx == b) & values.notna()]
                if len(sel):
                    lines.append(_line(tg, cond, f"{edges[b]:.3g}-{edges[b + 1]:.3g}", sel))
    return pd.DataFrame(lines)


def summarise_sweep(trials: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The speed sweep: summary (per target, law and speed: the success rate with its
    Wilson 95% interval and the failures by class) and limits (per target and law: the
    speed factor where the rate falls through 50%, interpolated between the ladder's
    speeds; NaN when it never does, with the top speed's rate)."""
    lines = [{"law": law, "speed": float(v), **_line(tg, "speed", f"{float(v):g}", g)}
             for (tg, law, v), g in trials.groupby(["target", "law", "speed"], sort=False)]
    summary = pd.DataFrame(lines)
    summary = summary[["target", "law", "speed"] + [c for c in summary.columns
                                                    if c not in ("target", "law", "speed", "condition", "bin")]]
    limits = []
    for (tg, law), g in summary.groupby(["target", "law"], sort=False):
        g = g.sort_values("speed")
        v, r = g.speed.to_numpy(), g.success_rate.to_numpy()
        half = math.nan
        below = np.nonzero(r < 0.5)[0]
        if len(below):
            i = int(below[0])
            half = float(v[0]) if i == 0 else float(v[i - 1] + (r[i - 1] - 0.5) / (r[i - 1] - r[i]) * (v[i] - v[i - 1]))
        worst = g.iloc[int(below[0]) if len(below) else -1]
        limits.append({"target": tg, "law": law, "speed_at_50pct": half, "top_speed": float(v[-1]),
                       "rate_at_top": float(r[-1]), "failures_there": worst.failures})
    return summary, pd.DataFrame(limits)
