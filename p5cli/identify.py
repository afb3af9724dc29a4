"""``p5 identify``: the plant's open parameters fitted to a fixed training set of the
thesis's numbers; everything else the thesis reports is then a prediction.

The training set, the parameters and their spans (their admissible ranges) are fixed in
``experiments/identify.toml`` before any fit.  A candidate is a plant (and the program's
open settings: the listing's change threshold, the static program's sampling interval);
it is calibrated and runs only the training experiments, at the file's reduced counts,
with the file's seed (common random numbers: two candidates differ by their parameters,
not by their noise).  Its loss is the sum over the training statistics of the squared log
ratio simulated / thesis, each over the variance of that log ratio at the counts used (the
simulation's and the thesis's own sampling uncertainty, ``log_variance``), so a
statistic counts as much as it is known.

The optimiser is Optuna's TPE sampler (multivariate, with the constant liar for the
batches): the objective is expensive (a candidate is a few hundred simulated trials),
noisy in its parameters even under common random numbers (a centre's integer pixel flips),
bounded and mixed (the change threshold is a whole number), and the budget is ~150
evaluations: TPE models where good candidates lie from that many; a differential
evolution over 15 parameters needs a population of that size per generation.  Candidates
are asked ``batch`` at a time, so the fit does not depend on the worker count; resume
replays the study from its seed and reuses every candidate already run (a candidate's
folder keeps its parameters and statistics), so a killed fit continues where it stopped
and ends as an uninterrupted one would.

After the fit the best candidate and the documented plant both run every experiment at
``[heldout_counts]`` (the same seed): ``train.csv`` and ``heldout.csv`` set each statistic
beside the thesis's, ``claims.csv`` checks the thesis's qualitative findings on both,
``parameters.csv`` gives each fitted value with its range and the spread over the
``best`` candidates (how well the data fix it), ``convergence.png`` the loss per
candidate, and ``plant-identified.toml`` is plant.toml with the fitted values.
"""

from __future__ import annotations

import functools
import json
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .config import SpecError, read_toml
from .plant.spec import DOCUMENTED_PLANT_TOML, load_spec
from .sensitivity import _FACTOR, Factor, parse_factor, point_setup, point_statistics, run_plant_point
from .settings import settings_path, shown_path

#: The thesis's trial counts behind its statistics (Table 4.2 rows, the repeatability).
THESIS_TRIALS = 100
#: A simulated statistic below this fraction of the thesis's counts as this fraction (loss_terms).
FLOOR = 0.1
#: A loss for a candidate that could not give a training statistic (a row of lost trials).
FAILED_LOSS = 1.0e4
#: What a candidate's plant may raise in the experiments (a field too small for the look, a
#: pose out of reach, a calibration that cannot see its points): the candidate gets the
#: worst loss, FAILED_LOSS per statistic, and the fit goes on.
def _candidate_errors() -> tuple:
    from .calibration import CalibrationError
    from .kinematics import UnreachableError

    return (SpecError, CalibrationError, UnreachableError)


CANDIDATE_ERRORS = _candidate_errors()
#: The move time as a training statistic: the mean sim time of the training rows' moves (the
#: timing experiment's statistic, which averages every row, is held out with those rows).
MOVE_TIME = "timing | 1000 runs | robot_move_time"
#: Its sampling variance of log: a move time's spread over moves of a few to twenty cm,
#: about a fifth of its mean (cv), over n moves of a row ...
MOVE_TIME_CV = 0.2
#: ... plus the difference between the training rows' moves and the thesis's average over
#: every row and horizon (longer horizons, longer moves): a tenth, as a log's std.
MOVE_TIME_ROWS = 0.1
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


# ------------------------------------------------------------------ statistics
@functools.lru_cache(maxsize=1)
def thesis_statistics() -> dict[str, float]:
    """Every statistic the thesis reports that a point's experiments compare (name ->
    thesis value; read once per process, read only), named as in the comparison files:
    "experiment | row | quantity", each experiment's rows of its own thesis table (the
    interception's linear and circular blocks split by their rows' motion)."""
    from .protocols import EXPERIMENTS
    from .reference import thesis_tables
    from .sensitivity import POINT_EXPERIMENTS

    t = thesis_tables()
    out = {}
    for exp in POINT_EXPERIMENTS:
        for r in t[t.table == EXPERIMENTS[exp].table].itertuples():
            if exp.startswith("intercept") and (r.row.startswith("circular") != (exp == "intercept-circular")):
                continue
            out[f"{exp} | {r.row} | {r.quantity}"] = float(r.value)
    return out


def log_variance(stat: str, counts: dict) -> float:
    """The variance of log(simulated / thesis) from sampling alone, at ``counts`` and the
    thesis's own counts: a standard deviation over n trials, 1 / (2 (n - 1)); a mean |error|
    over n trials, cv^2 / n with cv the thesis's own std / mean of that row and axis; Table
    4.1's average sigma, the thesis's spread of log sigma over its 10 runs over the number
    of runs averaged (5 per run letter in the simulation, 10 in the thesis)."""
    thesis = thesis_statistics()
    exp, row, q = stat.split(" | ")
    if exp == "static-imaging":
        per_run = [math.log(v) for k, v in thesis.items()
                   if k.startswith("static-imaging | ") and k.endswith(f" | {q}") and " | average | " not in k]
        v = float(np.var(per_run, ddof=1))
        return v / (5 * len(counts["static_runs"])) + v / len(per_run)
    n = counts["repeatability_trials"] if exp == "repeatability" else counts["intercept_trials"]
    if stat == MOVE_TIME:
        return MOVE_TIME_CV ** 2 * (1 / n + 1 / 1000) + MOVE_TIME_ROWS ** 2
    if q.startswith("std"):
        return 1 / (2 * (n - 1)) + 1 / (2 * (THESIS_TRIALS - 1))
    if q.startswith("mean_err_"):
        cv = thesis[f"{exp} | {row} | std_{q[-1]}"] / thesis[stat]
        return cv ** 2 * (1 / n + 1 / THESIS_TRIALS)
    raise SpecError(f"no sampling variance known for training statistic {stat!r}")


def loss_terms(stats: pd.Series, training, counts: dict) -> pd.DataFrame:
    """One line per training statistic: simulated, thesis, ratio, log-variance, and the term
    (log ratio)^2 / variance; a statistic the candidate could not give has term FAILED_LOSS."""
    thesis = thesis_statistics()
    rows = []
    for stat in training:
        sim = float(stats.get(stat, math.nan))
        th = thesis[stat]
        var = log_variance(stat, counts)
        if not math.isfinite(sim):
            term = FAILED_LOSS
        else:
            # a statistic below a tenth of the thesis's (a zero scatter: an integer centre that never flipped)
            # counts as a tenth: far off, yet finite and not outweighing every other term
            term = math.log(max(sim, FLOOR * th) / th) ** 2 / var
        exp, row, q = stat.split(" | ")
        rows.append({"experiment": exp, "row": row, "quantity": q, "simulated": sim, "thesis": th,
                     "ratio": sim / th if math.isfinite(sim) else math.nan, "log_variance": var, "term": term})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ running a candidate
def training_runs(training) -> dict[str, dict]:
    """The experiments the training statistics need, each with the settings that run only
    those rows: {experiment: {setting: value}} (the interception experiments at the training
    rows' horizons only)."""
    runs: dict[str, dict] = {}
    for stat in training:
        exp, row, _ = stat.split(" | ")
        if stat == MOVE_TIME:
            continue  # from the interception rows' moves (training_move_time)
        runs.setdefault(exp, {})
        if exp.startswith("intercept"):
            T = float(re.search(r"T=([\d.]+)", row).group(1))
            runs[exp]["horizons_s"] = tuple(sorted({*runs[exp].get("horizons_s", ()), T}))
    return runs


def run_candidate(factors, x, counts: dict, experiments: dict, seed: int, folder: Path, run, base=None,
                  training=(), prune_above: float = math.inf) -> tuple[pd.Series, bool]:
    """A candidate's plant (``factors`` at ``x`` around ``base``) calibrated, then
    ``experiments`` at ``counts`` with ``seed``, into ``folder``; (its statistics, every
    Table 4.1 run's sigmas included; whether it was pruned).  Finished experiments are kept
    on resume.

    Pruning on a partial evaluation: the cheap experiments (the static and repeatability
    runs) go first; when the loss of the ``training`` statistics they give already exceeds
    ``prune_above`` (the best complete candidate's loss so far: every term is >= 0, so such
    a candidate cannot be the best) the interception runs are skipped and the statistics
    are those of the cheap runs alone.  Which candidate is best is unchanged."""
    cheap = {k: v for k, v in experiments.items() if not k.startswith("intercept")}
    rest = {k: v for k, v in experiments.items() if k.startswith("intercept")}
    if cheap and rest and math.isfinite(prune_above):
        run_plant_point(factors, x, counts, cheap, seed, folder, run, base)
        part = point_statistics(folder, cheap, static_rows="all")
        given = [t for t in training if t in part.index and math.isfinite(part[t])]
        if given and float(loss_terms(part, given, counts).term.sum()) > prune_above:
            return part, True
    run_plant_point(factors, x, counts, experiments, seed, folder, run, base)
    stats = point_statistics(folder, experiments, static_rows="all")
    stats[MOVE_TIME] = training_move_time(folder, experiments)
    return stats, False


def training_move_time(folder: Path, experiments) -> float:
    """The mean sim time of the moves (ok, not held by the catch-up guard) in the
    interception runs of ``folder``, s: the timing experiment's statistic on those rows."""
    moves = []
    for name in experiments:
        if name.startswith("intercept"):
            t = pd.read_csv(Path(folder) / name / "trials.csv")
            moves.append(t[(t.status == "ok") & ~t.hold.astype(bool)].move_s)
    moves = pd.concat(moves) if moves else pd.Series(dtype=float)
    return float(moves.mean()) if len(moves) else math.nan


def _values(factors, params: dict) -> list:
    return [params[f.name] for f in factors]


def _plant_key(factors, params: dict, base) -> str:
    """A fingerprint of a candidate's whole plant (its parameters on its base plant)."""
    import hashlib

    spec, changes = point_setup(factors, _values(factors, params), base)
    return hashlib.sha256(json.dumps([spec.as_dict(), changes], sort_keys=True).encode()).hexdigest()[:16]


def _read_candidate(folder: Path, params: dict, key: str):
    """A finished candidate's loss and statistics when its folder holds the same plant."""
    f = folder / "candidate.json"
    if not f.exists():
        return None
    data = json.loads(f.read_text())
    if data.get("params") != params or data.get("plant_key") != key:
        return None
    return data


def documented_values(factors, base) -> list:
    """The documented plant's value of each factor (a slice of a vector: its first element)."""
    plant = base.as_dict()
    out = []
    for f in factors:
        m = _FACTOR.match(f.name)
        if m.group(1):
            v = plant[m.group(2)][m.group(3)]
            if isinstance(v, list):
                v = v[int(m.group(4) or 0)]
        else:
            v = base.settings_for(m.group(7)).get(m.group(8), read_toml(settings_path(m.group(7)), "settings")[m.group(8)])
        out.append(f.value(v))
    return out


def run_identify(cfg: IdentifyConfig, out: Path, run, base=None, on_candidate=None,
                 plant_out: Path | None = None, heldout: bool = True) -> pd.DataFrame:
    """The fit into ``out/candidates/NNN``, then the held-out runs of the documented and the
    identified plant into ``out/heldout/``; writes candidates.csv, parameters.csv, train.csv,
    heldout.csv, claims.csv, convergence.png, plant-identified.toml (also to ``plant_out``)
    and manifest.json; returns parameters.csv's frame.  ``heldout=False``: the fit alone
    (candidates.csv, parameters.csv, convergence.png, plant-identified.toml)."""
    import optuna

    from . import __version__
    from .output import write_csv, write_json_atomic

    base = load_spec("documented") if base is None else base
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    runs = training_runs(cfg.training)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(
        seed=cfg.seed, n_startup_trials=cfg.startup, multivariate=True, constant_liar=True))
    study.enqueue_trial({f.name: v for f, v in zip(cfg.parameters, documented_values(cfg.parameters, base))})
    records = []
    k = 0
    while k < cfg.candidates:
        batch = [study.ask() for _ in range(min(cfg.batch, cfg.candidates - k))]
        for trial in batch:
            params = {f.name: (trial.suggest_int(f.name, int(f.lower), int(f.upper)) if f.integer
                               else trial.suggest_float(f.name, f.lower, f.upper)) for f in cfg.parameters}
            folder = out / "candidates" / f"{k:03d}"
            key = _plant_key(cfg.parameters, params, base)
            done = _read_candidate(folder, params, key) if run.resume else None
            if done is None:
                t_c = time.perf_counter()
                failed, pruned = "", False
                complete = [r["loss"] for r in records if not r["pruned"] and not r["failed"]]
                try:
                    stats, pruned = run_candidate(cfg.parameters, _values(cfg.parameters, params), cfg.counts, runs,
                                                  cfg.seed, folder, run, base, cfg.training,
                                                  min(complete) if complete else math.inf)
                except CANDIDATE_ERRORS as exc:  # a plant the experiments refuse (its field, its reach): the worst loss
                    stats, failed = pd.Series(dtype=float), f"{type(exc).__name__}: {exc}"
                given = [t for t in cfg.training if t in stats.index] if pruned else list(cfg.training)
                terms = loss_terms(stats, given, cfg.counts)
                done = {"params": params, "plant_key": key, "loss": float(terms.term.sum()), "failed": failed,
                        "pruned": pruned, "statistics": {s: float(stats.get(s, math.nan)) for s in cfg.training},
                        "wall_s": round(time.perf_counter() - t_c, 2)}
                folder.mkdir(parents=True, exist_ok=True)
                write_json_atomic(folder / "candidate.json", done)
            records.append({"candidate": k, "loss": done["loss"], "pruned": bool(done.get("pruned", False)),
                            "failed": bool(done["failed"]), **params, **done["statistics"],
                            "wall_s": done["wall_s"]})  # a failed candidate: its loss, and why in candidate.json
            study.tell(trial, done["loss"])
            if on_candidate:
                on_candidate(k, cfg.candidates, done["loss"], min(r["loss"] for r in records))
            k += 1
    cands = pd.DataFrame(records)
    write_csv(out / "candidates.csv", cands)
    fit_wall = float(cands.wall_s.sum())

    best_i = int(cands.loss.idxmin())
    x_doc = documented_values(cfg.parameters, base)
    params = parameters_table(cfg, cands, x_doc)
    write_csv(out / "parameters.csv", params)
    plot_convergence(cands, out / "convergence.png")
    text = identified_plant_text(cfg, params, base)
    (out / "plant-identified.toml").write_text(text)
    spec_id = load_spec(out / "plant-identified.toml")  # the written file is a valid plant, and what runs below
    if plant_out is not None:
        Path(plant_out).write_text(text)
    if not heldout:
        return params
    # held out: both plants as their files give them, every experiment, every row, the same seed
    from .sensitivity import POINT_EXPERIMENTS, points_wall_s

    every = {name: {} for name in POINT_EXPERIMENTS}
    stats_doc, _ = run_candidate((), [], cfg.heldout_counts, every, cfg.seed, out / "heldout" / "documented", run, base)
    stats_id, _ = run_candidate((), [], cfg.heldout_counts, every, cfg.seed, out / "heldout" / "identified", run,
                                spec_id)
    heldout_wall = sum(points_wall_s(out / "heldout" / p) for p in ("documented", "identified"))

    thesis = thesis_statistics()

    def table(names, role):
        rows = []
        for s in names:
            exp, row, q = s.split(" | ")
            sim, doc, th = float(stats_id.get(s, math.nan)), float(stats_doc.get(s, math.nan)), thesis[s]
            rows.append({"experiment": exp, "row": row, "quantity": q, "role": role, "simulated": sim,
                         "thesis": th, "ratio": sim / th if th else math.nan, "documented": doc,
                         "documented_ratio": doc / th if th else math.nan})
        return pd.DataFrame(rows)

    train = table(cfg.training, "train")
    train["log_variance"] = [log_variance(s, cfg.counts) for s in cfg.training]
    held_names = [s for s in stats_id.index if s in thesis and s not in cfg.training]
    heldout = table(held_names, "heldout")
    write_csv(out / "train.csv", train)
    write_csv(out / "heldout.csv", heldout)
    write_csv(out / "claims.csv", claims_table(stats_doc, stats_id, base, spec_id))
    write_json_atomic(out / "manifest.json", {
        "experiment": "identify", "optimiser": f"optuna {optuna.__version__} TPE (multivariate, constant liar)",
        "source": shown_path(cfg.source), "seed": cfg.seed, "candidates": cfg.candidates, "batch": cfg.batch,
        "startup": cfg.startup, "best": cfg.best, "training": list(cfg.training), "counts": cfg.counts,
        "heldout_counts": cfg.heldout_counts,
        "parameters": {f.name: [f.lower, f.upper] for f in cfg.parameters},
        "best_candidate": best_i, "best_loss": float(cands.loss[best_i]), "documented_loss": float(cands.loss[0]),
        "plausible": bool(not params.at_bound.any()),
        # the candidates' own wall seconds (so a resumed fit counts what its candidates took) and the held-out runs'
        "fit_wall_s": round(fit_wall, 1), "heldout_wall_s": round(heldout_wall, 1),
        "wall_s": round(fit_wall + heldout_wall, 1), "spec": base.as_dict(),
        "identified_spec": spec_id.as_dict(),
        **run.info(), "version": __version__})
    return params


def range_reason(name: str) -> str:
    """The reason its file gives for parameter ``name``'s admissible range (the comment on
    its line in the [ranges] table of plant.toml or of its settings file)."""
    m = _FACTOR.match(name)
    path, key = (DOCUMENTED_PLANT_TOML, m.group(3)) if m.group(1) else (settings_path(m.group(7)), m.group(8))
    in_ranges = False
    lines = Path(path).read_text().splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^\[ranges\]", line):
            in_ranges = True
        elif line.startswith("["):
            in_ranges = False
        elif in_ranges and re.match(rf"^{key}\s*=", line) and "#" in line:
            parts = [line.split("#", 1)[1].strip()]
            for more in lines[i + 1:]:  # its comment's continuation lines
                if not re.match(r"^\s+#", more):
                    break
                parts.append(more.split("#", 1)[1].strip())
            return " ".join(parts)
    return ""


def parameters_table(cfg: IdentifyConfig, cands: pd.DataFrame, x_doc) -> pd.DataFrame:
    """name, lower, upper, documented, fitted, the spread over the ``best`` candidates (min,
    max, and its width over the range: how loosely the data fix the value), whether the
    fitted value sits at a bound, and then a comment: the range's own reason, why it is
    kept rather than widened."""
    complete = cands[~cands.pruned.astype(bool)] if "pruned" in cands else cands  # a pruned loss is a lower bound
    top = complete.nsmallest(cfg.best, "loss")
    rows = []
    best = cands.loc[cands.loss.idxmin()]
    for f, doc in zip(cfg.parameters, x_doc):
        v = float(best[f.name])
        lo, hi = float(top[f.name].min()), float(top[f.name].max())
        span = f.upper - f.lower
        at = "lower" if v - f.lower <= AT_BOUND * span else "upper" if f.upper - v <= AT_BOUND * span else ""
        comment = (f"at its {at} bound: the training set pushes it past the admissible range, which is kept "
                   f"({range_reason(f.name) or 'the range its file gives'})") if at else ""
        rows.append({"name": f.name, "lower": f.lower, "upper": f.upper, "documented": doc, "fitted": f.value(v),
                     "best_min": lo, "best_max": hi, "best_spread": (hi - lo) / span, "at_bound": bool(at),
                     "bound": at, "comment": comment})
    return pd.DataFrame(rows)


def claims_table(stats_doc: pd.Series, stats_id: pd.Series, spec_doc, spec_id) -> pd.DataFrame:
    """The thesis's qualitative findings (ch. IV), on the thesis's numbers and both plants:
    the inactive direction under a third of the active one at every T, the error growing
    with T on the moving axes, the circle's error above an object diameter at T = 3 s, and
    Table 4.1's sigma_y below sigma_x on average.  The object's diameter in full-frame px
    is each plant's own (its px/cm); the thesis's, its 1-inch disk at the listing's ~20 px/cm."""
    thesis = pd.Series(thesis_statistics())
    rows = []
    for name, (fn, limit, side) in CLAIMS.items():
        figures = {"thesis": fn(thesis, None), "documented": fn(stats_doc, spec_doc), "identified": fn(stats_id, spec_id)}
        rows.append({"claim": name, "limit": limit, "holds_when": side, **figures,
                     **{f"{k}_holds": bool(v < limit if side == "below" else v > limit) for k, v in figures.items()}})
    return pd.DataFrame(rows)


def _ratio(a, b) -> float:
    return float(a) / float(b) if float(b) != 0 else math.inf


def _inactive_ratio(s: pd.Series, spec=None) -> float:
    """The largest inactive / active mean |error| over the linear rows and horizons."""
    worst = 0.0
    for motion in ("x", "y"):
        other = "y" if motion == "x" else "x"
        for T in (3, 5, 7, 9):
            k = f"intercept-linear | linear {motion} T={T} | mean_err_"
            worst = max(worst, _ratio(s[k + other], s[k + motion]))
    return worst


def _grows(s: pd.Series, spec=None) -> float:
    """The fraction of consecutive horizons (active axes of the linear rows, both axes of the
    circle's) over which the mean |error| grows."""
    ups = []
    for exp, row, axes in (("intercept-linear", "linear x", "x"), ("intercept-linear", "linear y", "y"),
                           ("intercept-circular", "circular", "xy")):
        for a in axes:
            v = [float(s[f"{exp} | {row} T={T} | mean_err_{a}"]) for T in (3, 5, 7, 9)]
            ups += [b > a_ for a_, b in zip(v, v[1:])]
    return float(np.mean(ups))


#: The thesis's scale where its own plant has none: the listing's field bounds it near 20 full-frame px/cm.
THESIS_PX_PER_CM = 20.0


def _circle_over_diameter(s: pd.Series, spec=None) -> float:
    """The circle's smaller mean |error| at T = 3 s over an object diameter (full-frame px,
    the plant's own scale; the 1-inch disk at THESIS_PX_PER_CM for the thesis)."""
    diameter_px = 2.54 * THESIS_PX_PER_CM if spec is None else 2 * spec.object.radius_cm * spec.camera.px_per_cm_full
    return min(float(s["intercept-circular | circular T=3 | mean_err_x"]),
               float(s["intercept-circular | circular T=3 | mean_err_y"])) / diameter_px


def _sigma_y_over_x(s: pd.Series, spec=None) -> float:
    return _ratio(s["static-imaging | average | std_y"], s["static-imaging | average | std_x"])


#: claim -> (its figure, the limit, whether the claim holds "below" or "above" the limit).
CLAIMS = {"inactive / active mean |error|, linear rows, worst T": (_inactive_ratio, 1 / 3, "below"),
          "fraction of horizon steps where the error grows": (_grows, 0.5, "above"),
          "circular T=3 mean |error| over an object diameter": (_circle_over_diameter, 1.0, "above"),
          "Table 4.1 average sigma_y / sigma_x": (_sigma_y_over_x, 1.0, "below")}


def plot_convergence(cands: pd.DataFrame, path: Path) -> None:
    """Each candidate's loss and the best so far, against the candidate's index."""
    from .plots import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.semilogy(cands.candidate, cands.loss, ".", color="0.6", label="candidate")
    ax.semilogy(cands.candidate, cands.loss.cummin(), "-", color="C3", label="best so far")
    ax.semilogy([0], [cands.loss.iloc[0]], "o", color="C0", label="the documented plant (candidate 0)")
    ax.set_xlabel("candidate")
    ax.set_ylabel("loss: sum of (log ratio)^2 / its variance")
    ax.set_title("p5 identify: TPE on common random numbers")
    ax.legend(fontsize=8)
    save(fig, path)


def _toml_value(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(f"{v:.6g}"))


def identified_plant_text(cfg: IdentifyConfig, params: pd.DataFrame, base) -> str:
    """plant.toml's text with each fitted key's value replaced and a comment saying it was
    identified and from what; the fitted program settings in ``[settings.NAME]`` tables."""
    spec, changes = point_setup(cfg.parameters, list(params.fitted), base)
    fitted = spec.as_dict()
    doc = base.as_dict()
    names = {}
    for f in cfg.parameters:
        m = _FACTOR.match(f.name)
        if m.group(1):
            names.setdefault((m.group(2), m.group(3)), []).append(f.name)
    source = Path(base.source) if Path(base.source).exists() else DOCUMENTED_PLANT_TOML
    lines = source.read_text().splitlines()
    out = [f"# The plant identified by `p5 identify` ({shown_path(cfg.source)}): the documented plant.toml with the fitted",
           "# values of its open parameters (each marked 'identified'), fitted inside their admissible ranges to",
           "# the training statistics alone: " + "; ".join(cfg.training[:2]) + " ... (" + str(len(cfg.training)) +
           " in all, results/identify/train.csv); every other number is a prediction (results/identify/heldout.csv).",
           "# Written by p5 identify: regenerate it rather than editing it."]
    section = None
    for line in lines:
        m = re.match(r"^\[(\w+)\]\s*$", line)
        if m:
            section = m.group(1)
        k = re.match(r"^(\w+)(\s*=\s*)(\[[^\]]*\]|[^#\s]+)(\s*)(#.*)?$", line)
        if k and section and (section, k.group(1)) in names and section in fitted:
            key = k.group(1)
            value = fitted[section][key]
            bounds = "; ".join(c for c in params[params.name.isin(names[(section, key)])].comment if c)
            comment = (f"# identified (from the training set): was {_toml_value(doc[section][key])}; "
                       + (f"{bounds}; " if bounds else "") + (k.group(5) or "").lstrip("# "))
            line = f"{key}{k.group(2)}{_toml_value(value)}   {comment}".rstrip()
        out.append(line)
    if changes:
        out.append("")
        out.append("# The program's open settings, identified with the plant (they override the settings files'")
        out.append("# values when this plant runs without an explicit --settings file).")
        for name, keys in changes.items():
            out.append(f"[settings.{name}]")
            for key, value in keys.items():
                was = read_toml(settings_path(name), "settings")[key]
                bounds = "".join(params[params.name == f"settings.{name}.{key}"].comment)
                out.append(f"{key} = {_toml_value(value)}   # identified (from the training set): {name}.toml has "
                           f"{_toml_value(was)}" + (f"; {bounds}" if bounds else ""))
    return "\n".join(out) + "\n"
