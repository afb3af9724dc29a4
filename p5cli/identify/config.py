"""The fit's file (experiments/identify.toml): its training set, parameters, counts and
budget, read and checked."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import read_toml, SpecError
from ..points import Factor, parse_factor
from ..settings import settings_path
from .loss import thesis_statistics


#: Counts keys of the [counts] and [heldout_counts] tables (the last two optional: Table 4.1's
#: positions 1..N, default all 5; three-image bursts of the still disk after each run, default none).
COUNT_KEYS = ("static_measurements", "static_runs", "repeatability_trials", "intercept_trials",
              "static_positions", "static_bursts")

#: The optimisers a fit may compare (identify.toml's ``samplers``): Optuna's TPE, CMA-ES
#: (Optuna's CmaEsSampler, on the ``cmaes`` package) and random search.
SAMPLERS = ("tpe", "cmaes", "random")


#: A fitted value this close to a bound (a fraction of its range) is "at the bound".
AT_BOUND = 0.02


@dataclass(frozen=True)
class IdentifyConfig:
    """experiments/identify.toml, checked."""

    seed: int
    candidates: int
    batch: int
    startup: int
    best: int
    training: tuple[str, ...]
    counts: dict
    heldout_counts: dict
    parameters: tuple[Factor, ...]
    source: str
    replicates: int = 1              # seeds per candidate: seed, seed + 1, ... (the same for every candidate)
    samplers: tuple[str, ...] = ("tpe",)  # each runs the whole budget; the best complete candidate of all is kept
    limits: tuple[tuple[str, float, str], ...] = ()  # (statistic, at most, why): one-sided training terms
    fresh: int = 0                   # fresh seeds on which the best and the runner-up are evaluated again


def _counts(table, src: str, name: str) -> dict:
    if not isinstance(table, dict):
        raise SpecError(f"{src}: [{name}] must be a table of {', '.join(COUNT_KEYS)}")
    unknown = set(table) - set(COUNT_KEYS)
    if unknown:
        raise SpecError(f"{src}: [{name}] has unknown key(s) {', '.join(sorted(unknown))}; "
                        f"allowed: {', '.join(COUNT_KEYS)}")
    for key in ("static_measurements", "repeatability_trials", "intercept_trials"):
        v = table.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < 2:
            raise SpecError(f"{src}: [{name}] {key} must be a whole number >= 2, not {v!r}")
    for key, lo, hi in (("static_positions", 1, 5), ("static_bursts", 0, 1000)):
        v = table.get(key, hi if key == "static_positions" else 0)
        if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
            raise SpecError(f"{src}: [{name}] {key} must be a whole number in [{lo}, {hi}], not {v!r}")
        table = {**table, key: v}
    runs = table.get("static_runs", ["A"])
    if not isinstance(runs, list) or not runs or not all(r in ("A", "B") for r in runs):
        raise SpecError(f"{src}: [{name}] static_runs must be a list of Table 4.1's run letters A, B")
    return {**table, "static_runs": runs}


def load_identify(path: str | Path | None = None) -> IdentifyConfig:
    """Read and check an identification file (default: the package's); SpecError names
    what is wrong and what is allowed."""
    path = Path(path) if path is not None else settings_path("identify")
    data = read_toml(path, "identify")
    src = str(path)
    known = {"seed", "candidates", "batch", "startup", "best", "training", "counts", "heldout_counts", "parameters",
             "replicates", "samplers", "limits", "fresh_seeds"}
    extra = set(data) - known
    if extra:
        raise SpecError(f"{src}: unknown key(s) {', '.join(sorted(extra))}; allowed: {', '.join(sorted(known))}")

    def whole(key, lo):
        v = data.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < lo:
            raise SpecError(f"{src}: {key} must be a whole number >= {lo}, not {v!r}")
        return v

    seed, candidates, batch = whole("seed", 0), whole("candidates", 2), whole("batch", 1)
    startup, best = whole("startup", 1), whole("best", 1)
    if best > candidates:
        raise SpecError(f"{src}: best ({best}) must be at most candidates ({candidates})")
    training = data.get("training")
    thesis = thesis_statistics()
    if not isinstance(training, list) or not training:
        raise SpecError(f"{src}: training must be a list of 'experiment | row | quantity' statistics")
    limits = _limits(data.get("limits", {}), src)
    for stat in training:
        if stat not in thesis and stat not in {name for name, _, _ in limits}:
            raise SpecError(f"{src}: training statistic {stat!r} is not one the thesis reports nor one of [limits]; "
                            f"e.g. 'intercept-linear | linear y T=5 | mean_err_x'")
    replicates, fresh = whole("replicates", 1) if "replicates" in data else 1, \
        whole("fresh_seeds", 0) if "fresh_seeds" in data else 0
    samplers = data.get("samplers", ["tpe"])
    if not isinstance(samplers, list) or not samplers or any(x not in SAMPLERS for x in samplers) \
            or len(set(samplers)) != len(samplers):
        raise SpecError(f"{src}: samplers must be a list of distinct names from {', '.join(SAMPLERS)}, "
                        f"not {samplers!r}")
    params = []
    raw = data.get("parameters", {})
    if not isinstance(raw, dict) or not raw:
        raise SpecError(f"{src}: [parameters] must give NAME = [lower, upper] for each parameter to fit")
    for name, bounds in raw.items():
        params.append(parse_factor(name, bounds, src, "parameter", conditions=False))
    return IdentifyConfig(seed, candidates, batch, startup, best, tuple(training),
                          _counts(data.get("counts"), src, "counts"),
                          _counts(data.get("heldout_counts"), src, "heldout_counts"), tuple(params), src,
                          replicates, tuple(samplers), limits, fresh)


def _limits(table, src: str) -> tuple[tuple[str, float, str], ...]:
    """[limits]: "experiment | row | quantity" = [at most, "why"], a bound the thesis implies
    on a statistic it does not report (a fraction of looks, say)."""
    if not isinstance(table, dict):
        raise SpecError(f"{src}: [limits] must be a table of NAME = [at most, \"why\"]")
    out = []
    for name, v in table.items():
        ok = (isinstance(v, list) and len(v) == 2 and isinstance(v[0], (int, float)) and not isinstance(v[0], bool)
              and 0 < v[0] < 1 and isinstance(v[1], str) and v[1])
        if not ok:
            raise SpecError(f"{src}: [limits] {name} must be [a fraction in (0, 1), \"the reason\"], not {v!r}")
        if len(name.split(" | ")) != 3:
            raise SpecError(f"{src}: [limits] {name!r} must be named 'experiment | row | quantity'")
        out.append((name, float(v[0]), v[1]))
    return tuple(out)
