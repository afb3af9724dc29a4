"""The fit's file (experiments/identify.toml): its training set, parameters, counts and
budget, read and checked."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import read_toml, SpecError
from ..sensitivity import Factor, parse_factor
from ..settings import settings_path
from .loss import thesis_statistics


#: Counts keys of the [counts] and [heldout_counts] tables.
COUNT_KEYS = ("static_measurements", "static_runs", "repeatability_trials", "intercept_trials")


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


def _counts(table, src: str, name: str) -> dict:
    if not isinstance(table, dict):
        raise SpecError(f"{src}: [{name}] must be a table of {', '.join(COUNT_KEYS)}")
    unknown = set(table) - set(COUNT_KEYS)
    if unknown:
        raise SpecError(f"{src}: [{name}] has unknown key(s) {', '.join(sorted(unknown))}; "
                        f"allowed: {', '.join(COUNT_KEYS)}")
    for key in COUNT_KEYS[:1] + COUNT_KEYS[2:]:
        v = table.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < 2:
            raise SpecError(f"{src}: [{name}] {key} must be a whole number >= 2, not {v!r}")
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
    known = {"seed", "candidates", "batch", "startup", "best", "training", "counts", "heldout_counts", "parameters"}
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
    for stat in training:
        if stat not in thesis:
            raise SpecError(f"{src}: training statistic {stat!r} is not one the thesis reports; e.g. "
                            f"'intercept-linear | linear y T=5 | mean_err_x'")
    params = []
    raw = data.get("parameters", {})
    if not isinstance(raw, dict) or not raw:
        raise SpecError(f"{src}: [parameters] must give NAME = [lower, upper] for each parameter to fit")
    for name, bounds in raw.items():
        params.append(parse_factor(name, bounds, src, "parameter", conditions=False))
    return IdentifyConfig(seed, candidates, batch, startup, best, tuple(training),
                          _counts(data.get("counts"), src, "counts"),
                          _counts(data.get("heldout_counts"), src, "heldout_counts"), tuple(params), src)
