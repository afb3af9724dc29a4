"""The fit's tables and figure: each fitted parameter with its range and how well the
best candidates fix it (parameters.csv), the optimiser's convergence (convergence.png),
and the optimisers' factory."""

from __future__ import annotations

from pathlib import Path

from ..lazy import lazy_module
from .config import AT_BOUND, IdentifyConfig
from .plantfile import range_reason

pd = lazy_module("pandas", __name__, "pd")


def make_sampler(name: str, cfg: IdentifyConfig):
    """Optuna's sampler ``name`` (config.SAMPLERS) seeded with the fit's seed: TPE
    (multivariate, the constant liar for the batches), CMA-ES (the ``cmaes`` package; with
    integer parameters rounded) or random search."""
    import optuna

    if name == "tpe":
        return optuna.samplers.TPESampler(seed=cfg.seed, n_startup_trials=cfg.startup, multivariate=True,
                                          constant_liar=True)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=cfg.seed, n_startup_trials=1, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=cfg.seed)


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
