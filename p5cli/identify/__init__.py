"""``p5 identify``: the plant's open parameters fitted to a fixed training set of the
thesis's numbers; everything else the thesis reports is then a prediction.

The training set, the parameters and their spans (their admissible ranges) are fixed in
``experiments/identify.toml`` before any fit.  A candidate is a plant (and the program's
open settings: the listing's change threshold, the static program's sampling interval);
it is calibrated and runs only the training experiments, at the file's reduced counts,
on the file's ``replicates`` seeds (seed, seed + 1, ...: common random numbers, the same
seeds for every candidate, so two candidates differ by their parameters, not by their
noise).  A seed's loss is the sum over the training statistics of the squared log ratio
simulated / thesis, each over the variance of that log ratio at the counts used (the
simulation's and the thesis's own sampling uncertainty, ``log_variance``), so a
statistic counts as much as it is known; a statistic the thesis implies a bound on
(``[limits]``: a share of looks) adds a one-sided term.  The candidate's loss is the
mean over its seeds (their sd beside it in candidates.csv).

The optimisers (``samplers``, each on the same budget, the best complete candidate of all
kept): Optuna's TPE (multivariate, with the constant liar for the batches), CMA-ES
(Optuna's CmaEsSampler) and random search.  The objective is expensive (a candidate is a
few hundred simulated trials per seed), noisy in its parameters even under common random
numbers (a centre's integer pixel flips), bounded and mixed (the change threshold is a
whole number), and the budget is tens of evaluations (``candidates``); which of them
does best on it is measured, not assumed (manifest.json's ``sampler_best``).  A sampler
never sees the budget, so a fit's first N candidates are those of any longer fit with the
same seed (a shorter budget is a prefix, never another fit).  Candidates are asked
``batch`` at a time, so the fit does not depend on the worker count; resume replays the
study from its seed and reuses every candidate already run (a candidate's folder keeps its
parameters and statistics), so a killed fit continues where it stopped and ends as an
uninterrupted one would.  The best candidate and the runner-up then run again on
``fresh_seeds`` seeds no candidate saw (fresh.csv): a winner's fit-time loss is low by its
luck among the candidates; the fresh mean is not.

After the fit the best candidate and the documented plant both run every experiment at
``[heldout_counts]`` (the same seed): ``train.csv`` and ``heldout.csv`` set each statistic
beside the thesis's, ``claims.csv`` checks the thesis's qualitative findings on both,
``parameters.csv`` gives each fitted value with its range and the spread over the
``best`` candidates (how well the data fix it), ``convergence.png`` the loss per
candidate, and ``plant-identified.toml`` is plant.toml with the fitted values.

The package: ``config`` (the fit's file), ``loss`` (the objective), ``claims`` (the thesis's
qualitative findings), ``plantfile`` (the identified plant file, and ``carry_fit``: a fit's
values written into a changed documented plant), ``tables`` (parameters.csv, the
convergence figure, the samplers); this module runs the candidates and the fit, and
re-exports the rest."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np


from ..calibration import CalibrationError
from ..config import read_toml, SpecError
from ..kinematics import UnreachableError
from ..lazy import lazy_module
from ..plant.spec import load_spec
from ..names import Statistic
from ..protocols import of_table
from ..points import point_setup, point_statistics, run_plant_point
from ..settings import settings_path, shown_path
from .claims import (_circle_over_diameter, _grows, _inactive_ratio, _ratio, _sigma_y_over_x, CLAIMS, claims_table,
                     THESIS_PX_PER_CM)
from .config import _counts, AT_BOUND, COUNT_KEYS, IdentifyConfig, load_identify
from .loss import (FAILED_LOSS, FLOOR, log_variance, loss_terms, MOVE_TIME, MOVE_TIME_CV, MOVE_TIME_ROWS,
                   thesis_statistics, THESIS_TRIALS)
from .plantfile import _toml_value, carry_fit, identified_plant_text, range_reason
from .tables import make_sampler, parameters_table, plot_convergence

pd = lazy_module("pandas", __name__, "pd")


#: The interception experiments (Table 4.2's): the costly runs of a candidate, and its moves.
INTERCEPTION = frozenset(e.name for e in of_table("4.2"))

#: What a candidate's plant may raise in the experiments (a field too small for the look, a
#: pose out of reach, a calibration that cannot see its points): the candidate gets the
#: worst loss, FAILED_LOSS per statistic, and the fit goes on.
CANDIDATE_ERRORS = (SpecError, CalibrationError, UnreachableError)


# ------------------------------------------------------------------ running a candidate
def training_runs(training) -> dict[str, dict]:
    """The experiments the training statistics need, each with the settings that run only
    those rows: {experiment: {setting: value}} (the interception experiments at the training
    rows' horizons only)."""
    runs: dict[str, dict] = {}
    for stat in training:
        if stat == MOVE_TIME:
            continue  # from the interception rows' moves (training_move_time)
        st = Statistic.parse(stat)
        runs.setdefault(st.experiment, {})
        if st.table42 is not None:
            horizons = runs[st.experiment].get("horizons_s", ())
            runs[st.experiment]["horizons_s"] = tuple(sorted({*horizons, st.table42.horizon_s}))
    return runs


def run_candidate(factors, x, counts: dict, experiments: dict, seed, folder: Path, run, base=None,
                  training=(), prune_above: float = math.inf, limits=()) -> tuple[pd.Series, bool]:
    """A candidate's plant (``factors`` at ``x`` around ``base``) calibrated, then
    ``experiments`` at ``counts`` with ``seed``, into ``folder``; (its statistics, every
    Table 4.1 run's sigmas included; whether it was pruned).  ``seed`` may be a list of seeds
    (the fit's replicates, into ``folder/seed-S`` each): the statistics are then the
    replicates' means, with each replicate's training loss as ``loss | seed S``.  Finished
    experiments are kept on resume.

    Pruning on a partial evaluation: the cheap experiments (the static and repeatability
    runs) go first; when the mean over the replicates of the loss of the ``training``
    statistics they give already exceeds ``prune_above`` (the best complete candidate's loss
    so far: every term is >= 0, so such a candidate cannot be the best) the interception
    runs are skipped and the statistics are those of the cheap runs alone.  Which candidate
    is best is unchanged."""
    seeds = [seed] if isinstance(seed, int) else list(seed)
    folders = [Path(folder)] if isinstance(seed, int) else [Path(folder) / f"seed-{s}" for s in seeds]
    cheap = {k: v for k, v in experiments.items() if k not in INTERCEPTION}
    rest = {k: v for k, v in experiments.items() if k in INTERCEPTION}
    if cheap and rest and math.isfinite(prune_above):
        parts = []
        for s, f in zip(seeds, folders):
            run_plant_point(factors, x, counts, cheap, s, f, run, base)
            parts.append(point_statistics(f, cheap, static_rows="all", events=True))
        given = [t for t in training if all(t in p.index and math.isfinite(p[t]) for p in parts)]
        if given and _mean_loss(parts, given, counts, limits)[0] > prune_above:
            return _replicate_means(parts, given, counts, limits, seeds), True
    stats = []
    for s, f in zip(seeds, folders):
        run_plant_point(factors, x, counts, experiments, s, f, run, base)
        st = point_statistics(f, experiments, static_rows="all", events=True)
        st[MOVE_TIME] = training_move_time(f, experiments)
        stats.append(st)
    if isinstance(seed, int):
        return stats[0], False
    return _replicate_means(stats, list(training), counts, limits, seeds), False


def _mean_loss(stats: list, training, counts: dict, limits) -> tuple[float, list[float]]:
    """The mean over the replicates of each one's training loss, and the losses."""
    losses = [float(loss_terms(st, training, counts, limits).term.sum()) for st in stats]
    return float(np.mean(losses)), losses


def _replicate_means(stats: list, training, counts: dict, limits, seeds) -> pd.Series:
    """The replicates' mean of every statistic, and each replicate's loss (``loss | seed S``)."""
    out = pd.concat(stats, axis=1).mean(axis=1)
    if training:
        for s, v in zip(seeds, _mean_loss(stats, training, counts, limits)[1]):
            out[f"loss | seed {s}"] = v
    return out


def candidate_loss(stats: pd.Series, training, counts: dict, limits=()) -> float:
    """A candidate's loss: the mean of its replicates' losses where ``stats`` carries them
    (``run_candidate`` with several seeds), else the loss of ``stats`` themselves."""
    per_seed = [v for k, v in stats.items() if str(k).startswith("loss | seed ")]
    if per_seed:
        return float(np.mean(per_seed))
    return float(loss_terms(stats, training, counts, limits).term.sum())


def training_move_time(folder: Path, experiments) -> float:
    """The mean sim time of the moves (ok, not held by the catch-up guard) in the
    interception runs of ``folder``, s: the timing experiment's statistic on those rows."""
    moves = []
    for name in experiments:
        if name in INTERCEPTION:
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
        a = f.address
        if a.in_plant:
            v = plant[a.section][a.key]
            if isinstance(v, list):
                v = v[a.start or 0]
        else:
            v = base.settings_for(a.section).get(a.key, read_toml(settings_path(a.section), "settings")[a.key])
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

    from ..provenance import provenance
    from ..output import write_csv, write_json_atomic

    base = load_spec("documented") if base is None else base
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    runs = training_runs(cfg.training)
    seeds = replicate_seeds(cfg)
    records, cache = [], {}
    for name in cfg.samplers:
        records += _fit_with(name, cfg, out, run, base, runs, seeds, records, cache, on_candidate)
    cands = pd.DataFrame(records)
    write_csv(out / "candidates.csv", cands)
    fit_wall = float(cands.wall_s.sum())

    best_i = int(cands.loss.idxmin())  # a pruned candidate's loss is NaN (its lower bound is beside it)
    x_doc = documented_values(cfg.parameters, base)
    params = parameters_table(cfg, cands, x_doc)
    write_csv(out / "parameters.csv", params)
    plot_convergence(cands, out / "convergence.png")
    text = identified_plant_text(cfg, params, base)
    (out / "plant-identified.toml").write_text(text)
    spec_id = load_spec(out / "plant-identified.toml")  # the written file is a valid plant, and what runs below
    if plant_out is not None:
        Path(plant_out).write_text(text)
    fresh = fresh_evaluations(cfg, cands, out, run, base, runs)
    fresh_wall = float(fresh.wall_s.sum()) if len(fresh) else 0.0
    if not fresh.empty:
        write_csv(out / "fresh.csv", fresh)
    if not heldout:
        return params
    # held out: both plants as their files give them, every experiment, every row, the same seed
    from ..points import POINT_EXPERIMENTS, points_wall_s

    every = {name: {} for name in POINT_EXPERIMENTS}
    stats_doc, _ = run_candidate((), [], cfg.heldout_counts, every, cfg.seed, out / "heldout" / "documented", run, base)
    stats_id, _ = run_candidate((), [], cfg.heldout_counts, every, cfg.seed, out / "heldout" / "identified", run,
                                spec_id)
    heldout_wall = sum(points_wall_s(out / "heldout" / p) for p in ("documented", "identified"))

    thesis = thesis_statistics()

    bounds = {name: at_most for name, at_most, _ in cfg.limits}

    def table(names, role):
        rows = []
        for s in names:
            st = Statistic.parse(s)
            th = bounds[s] if s in bounds else thesis[s]  # a [limits] statistic: its bound, "at most"
            sim, doc = float(stats_id.get(s, math.nan)), float(stats_doc.get(s, math.nan))
            rows.append({"experiment": st.experiment, "row": st.row, "quantity": st.quantity, "role": role, "simulated": sim,
                         "thesis": th, "ratio": sim / th if th else math.nan, "documented": doc,
                         "documented_ratio": doc / th if th else math.nan, "bound": "at most" if s in bounds else ""})
        return pd.DataFrame(rows)

    train = table(cfg.training, "train")
    train["log_variance"] = loss_terms(stats_id, cfg.training, cfg.counts, cfg.limits).log_variance.to_numpy()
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
        "replicates": cfg.replicates, "samplers": list(cfg.samplers), "limits": {n: v for n, v, _ in cfg.limits},
        "best_candidate": int(cands.candidate[best_i]), "best_sampler": str(cands.sampler[best_i]),
        "best_loss": float(cands.loss[best_i]), "documented_loss": float(cands.loss[0]),
        "sampler_best": {n: float(g.loss.min()) for n, g in cands.groupby("sampler")},
        "fresh": fresh.to_dict(orient="records"),
        "plausible": bool(not params.at_bound.any()),
        # the candidates' own wall seconds (so a resumed fit counts what its candidates took) and the held-out runs'
        "fit_wall_s": round(fit_wall, 1), "fresh_wall_s": round(fresh_wall, 1),
        "heldout_wall_s": round(heldout_wall, 1), "wall_seconds": round(fit_wall + fresh_wall + heldout_wall, 1),
        "spec": base.as_dict(),
        "identified_spec": spec_id.as_dict(),
        **run.info(), **provenance()})
    return params


#: Fresh seeds start here above the fit's seed: none of them is a replicate's.
FRESH_SEED_OFFSET = 1000


def fresh_evaluations(cfg: IdentifyConfig, cands: pd.DataFrame, out: Path, run, base, runs) -> pd.DataFrame:
    """The best complete candidate and the runner-up evaluated again on ``cfg.fresh`` seeds
    none of the fit saw (``FRESH_SEED_OFFSET`` above its seed), into ``out/fresh/``: one
    line each with the fit-time loss (the mean over its replicates, and their sd) beside the
    fresh seeds' losses, their mean and sd.  A winner's fit-time loss is low by its luck
    among the candidates; the fresh mean is not.  Empty when ``cfg.fresh`` is 0."""
    if cfg.fresh == 0:
        return pd.DataFrame()
    seeds = [cfg.seed + FRESH_SEED_OFFSET + r for r in range(cfg.fresh)]
    complete = cands[~cands.pruned.astype(bool) & ~cands.failed.astype(bool)].nsmallest(2, "loss")
    rows = []
    for role, (_, c) in zip(("best", "runner-up"), complete.iterrows()):
        params = {f.name: c[f.name] for f in cfg.parameters}
        t0 = time.perf_counter()
        folder = out / "fresh" / role
        stats, _ = run_candidate(cfg.parameters, _values(cfg.parameters, params), cfg.counts, runs, seeds, folder,
                                 run, base, cfg.training, math.inf, cfg.limits)
        losses = [float(stats[f"loss | seed {s}"]) for s in seeds]
        rows.append({"role": role, "sampler": c.sampler, "candidate": int(c.candidate), "fit_loss": float(c.loss),
                     "fit_loss_sd": float(c.loss_sd), "fresh_mean": float(np.mean(losses)),
                     "fresh_sd": float(np.std(losses, ddof=1)) if len(losses) > 1 else math.nan,
                     **{f"fresh_seed_{s}": v for s, v in zip(seeds, losses)},
                     "wall_s": round(time.perf_counter() - t0, 2)})
    return pd.DataFrame(rows)


def replicate_seeds(cfg: IdentifyConfig) -> list[int] | int:
    """The seeds every candidate runs on (common random numbers): the file's seed alone, or
    ``replicates`` seeds from it."""
    return cfg.seed if cfg.replicates == 1 else [cfg.seed + r for r in range(cfg.replicates)]


def _fit_with(sampler: str, cfg: IdentifyConfig, out: Path, run, base, runs, seeds, earlier: list, cache: dict,
              on_candidate) -> list[dict]:
    """One sampler's fit of ``cfg.candidates`` candidates, the documented plant first, into
    ``out/candidates/NNN`` (``out/candidates/SAMPLER/NNN`` when the file compares several).
    A plant already evaluated (``cache``, by its plant key: the documented plant every
    sampler starts from) is not run again.  Pruning compares with the best complete
    candidate of every sampler so far (``earlier`` and this one's)."""
    import optuna

    from ..output import write_json_atomic

    study = optuna.create_study(direction="minimize", sampler=make_sampler(sampler, cfg))
    study.enqueue_trial({f.name: v for f, v in zip(cfg.parameters, documented_values(cfg.parameters, base))})
    root = out / "candidates" if len(cfg.samplers) == 1 else out / "candidates" / sampler
    records = []
    k = 0
    while k < cfg.candidates:
        batch = [study.ask() for _ in range(min(cfg.batch, cfg.candidates - k))]
        for trial in batch:
            params = {f.name: (trial.suggest_int(f.name, int(f.lower), int(f.upper)) if f.integer
                               else trial.suggest_float(f.name, f.lower, f.upper)) for f in cfg.parameters}
            folder = root / f"{k:03d}"
            key = _plant_key(cfg.parameters, params, base)
            done = cache.get(key) or (_read_candidate(folder, params, key) if run.resume else None)
            if done is None:
                t_c = time.perf_counter()
                failed, pruned = "", False
                complete = [r["loss"] for r in earlier + records if not r["pruned"] and not r["failed"]]
                try:
                    stats, pruned = run_candidate(cfg.parameters, _values(cfg.parameters, params), cfg.counts, runs,
                                                  seeds, folder, run, base, cfg.training,
                                                  min(complete) if complete else math.inf, cfg.limits)
                except CANDIDATE_ERRORS as exc:  # a plant the experiments refuse (its field, its reach): the worst loss
                    stats, failed = pd.Series(dtype=float), f"{type(exc).__name__}: {exc}"
                given = [t for t in cfg.training if t in stats.index] if pruned else list(cfg.training)
                loss = candidate_loss(stats, given, cfg.counts, cfg.limits)
                per_seed = {k2: float(v) for k2, v in stats.items() if str(k2).startswith("loss | seed ")}
                done = {"params": params, "plant_key": key, "loss": loss, "failed": failed, "pruned": pruned,
                        "loss_sd": float(np.std(list(per_seed.values()), ddof=1)) if len(per_seed) > 1 else math.nan,
                        "statistics": {s: float(stats.get(s, math.nan)) for s in cfg.training},
                        "seed_losses": per_seed, "wall_s": round(time.perf_counter() - t_c, 2)}
                folder.mkdir(parents=True, exist_ok=True)
                write_json_atomic(folder / "candidate.json", done)
            cache.setdefault(key, done)
            pruned = bool(done.get("pruned", False))
            # a pruned candidate's sum is a lower bound, not a loss: it stands as lower_bound, its loss empty
            records.append({"sampler": sampler, "candidate": k, "loss": math.nan if pruned else done["loss"],
                            "lower_bound": done["loss"] if pruned else math.nan,
                            "loss_sd": done.get("loss_sd", math.nan), "pruned": pruned,
                            "failed": bool(done["failed"]), **params, **done["statistics"],
                            "wall_s": done["wall_s"]})  # a failed candidate: its loss, and why in candidate.json
            study.tell(trial, done["loss"])  # the sampler is told the bound: above the best, so never the best
            if on_candidate:
                on_candidate(k, cfg.candidates, done["loss"],
                             min(r["loss"] for r in earlier + records if not math.isnan(r["loss"])), sampler)
            k += 1
    return records


#: The submodules' names, re-exported for the callers of the old module.
__all__ = [
    "_circle_over_diameter", "_grows", "_inactive_ratio", "_ratio", "_sigma_y_over_x", "CLAIMS", "claims_table",
    "THESIS_PX_PER_CM", "_counts", "AT_BOUND", "COUNT_KEYS", "IdentifyConfig", "load_identify", "FAILED_LOSS",
    "FLOOR", "log_variance", "loss_terms", "MOVE_TIME", "MOVE_TIME_CV", "MOVE_TIME_ROWS", "thesis_statistics",
    "THESIS_TRIALS", "_toml_value", "carry_fit", "identified_plant_text", "range_reason"
]
