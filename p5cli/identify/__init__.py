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
bounded and mixed (the change threshold is a whole number), and the budget is tens of
evaluations (identify.toml's ``candidates``): TPE models where good candidates lie from
that many; a differential evolution over 15 parameters needs a population of 150 per
generation.  The sampler never sees the budget, so a fit's first N candidates are those
of any longer fit with the same seed (a shorter budget is a prefix, never another fit).  Candidates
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

The package: ``config`` (the fit's file), ``loss`` (the objective), ``claims`` (the thesis's
qualitative findings), ``plantfile`` (the identified plant file); this module runs the
candidates and the fit, and re-exports the rest."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path


from ..calibration import CalibrationError
from ..config import read_toml, SpecError
from ..kinematics import UnreachableError
from ..lazy import lazy_module
from ..plant.spec import load_spec
from ..names import Statistic
from ..protocols import of_table
from ..sensitivity import point_setup, point_statistics, run_plant_point
from ..settings import settings_path, shown_path
from .claims import (_circle_over_diameter, _grows, _inactive_ratio, _ratio, _sigma_y_over_x, CLAIMS, claims_table,
                     THESIS_PX_PER_CM)
from .config import _counts, AT_BOUND, COUNT_KEYS, IdentifyConfig, load_identify
from .loss import (FAILED_LOSS, FLOOR, log_variance, loss_terms, MOVE_TIME, MOVE_TIME_CV, MOVE_TIME_ROWS,
                   thesis_statistics, THESIS_TRIALS)
from .plantfile import _toml_value, identified_plant_text, range_reason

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
    cheap = {k: v for k, v in experiments.items() if k not in INTERCEPTION}
    rest = {k: v for k, v in experiments.items() if k in INTERCEPTION}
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
    from ..sensitivity import POINT_EXPERIMENTS, points_wall_s

    every = {name: {} for name in POINT_EXPERIMENTS}
    stats_doc, _ = run_candidate((), [], cfg.heldout_counts, every, cfg.seed, out / "heldout" / "documented", run, base)
    stats_id, _ = run_candidate((), [], cfg.heldout_counts, every, cfg.seed, out / "heldout" / "identified", run,
                                spec_id)
    heldout_wall = sum(points_wall_s(out / "heldout" / p) for p in ("documented", "identified"))

    thesis = thesis_statistics()

    def table(names, role):
        rows = []
        for s in names:
            st = Statistic.parse(s)
            sim, doc, th = float(stats_id.get(s, math.nan)), float(stats_doc.get(s, math.nan)), thesis[s]
            rows.append({"experiment": st.experiment, "row": st.row, "quantity": st.quantity, "role": role, "simulated": sim,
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
        "wall_seconds": round(fit_wall + heldout_wall, 1), "spec": base.as_dict(),
        "identified_spec": spec_id.as_dict(),
        **run.info(), **provenance()})
    return params


def carry_fit(cfg: IdentifyConfig, out: Path, base, plant_out: Path | None = None) -> str:
    """The identified plant file again, without a fit: the fitted values of ``out``'s
    parameters.csv written into plant ``base`` (the documented plant as it is now).  For a
    plant change that adds a parameter the committed fit has not seen: every key the fit
    did not have keeps ``base``'s documented value, and the file's header says the values
    were carried, not fitted on this plant.  Returns the text (also into ``out`` and
    ``plant_out``); refuses a parameters.csv whose parameters are not ``cfg``'s."""
    params = pd.read_csv(Path(out) / "parameters.csv")
    if list(params.name) != [f.name for f in cfg.parameters]:
        raise ValueError(f"{out}/parameters.csv holds other parameters than {shown_path(cfg.source)}: "
                         "run p5 identify to fit them")
    params["comment"] = params["comment"].fillna("")
    params["fitted"] = [f.value(v) for f, v in zip(cfg.parameters, params.fitted)]
    text = identified_plant_text(cfg, params, base)
    mark = "# Written by p5 identify"
    text = text.replace(mark, "# Carried: the committed fit's values written into the documented plant as it is now, "
                        "without a new fit;\n# every key that fit did not have keeps its documented value (p5 identify "
                        "--rewrite-plant).\n" + mark, 1)
    (Path(out) / "plant-identified.toml").write_text(text)
    load_spec(Path(out) / "plant-identified.toml")  # a valid plant
    if plant_out is not None:
        Path(plant_out).write_text(text)
    return text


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


def plot_convergence(cands: pd.DataFrame, path: Path) -> None:
    """Each candidate's loss and the best so far, against the candidate's index."""
    from ..plots import pyplot, save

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

#: The submodules' names, re-exported for the callers of the old module.
__all__ = [
    "_circle_over_diameter", "_grows", "_inactive_ratio", "_ratio", "_sigma_y_over_x", "CLAIMS", "claims_table",
    "THESIS_PX_PER_CM", "_counts", "AT_BOUND", "COUNT_KEYS", "IdentifyConfig", "load_identify", "FAILED_LOSS",
    "FLOOR", "log_variance", "loss_terms", "MOVE_TIME", "MOVE_TIME_CV", "MOVE_TIME_ROWS", "thesis_statistics",
    "THESIS_TRIALS", "_toml_value", "carry_fit", "identified_plant_text", "range_reason"
]
