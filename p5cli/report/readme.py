"""The README's generated parts (scripts/update_readme.py): the headline table, the first
run, the reproduction's runtime line; and the run's table, films section and counts."""

from __future__ import annotations

import math
from pathlib import Path


from ..lazy import lazy_module
from ..names import Statistic
from ..output import read_manifest
from ..protocols import EXPERIMENTS, of_table, optional, reproduced
from ..protocols.intercept import CIRCULAR
from ..provenance import wall_seconds
from ..reference import thesis_tables
from .run import fitted_statistics

pd = lazy_module("pandas", __name__, "pd")


def headline(root: Path) -> str:
    """The README's headline table from a results folder: Table 4.1's average sigmas and
    Table 4.2's mean |error| per row, simulated / thesis, each line marked fitted (a
    training statistic of the run's identified plant) or predicted."""
    root = Path(root)
    fitted = fitted_statistics(root)

    def role(*stats) -> str:
        return "fitted" if all(s in fitted for s in stats) else "predicted"

    lines = ["| table | row | simulated | thesis | role |", "|---|---|---|---|---|"]
    (t41,) = of_table("4.1")
    c41 = pd.read_csv(root / t41.name / "comparison.csv")
    for r in c41[c41.row == "average"].itertuples():
        lines.append(f"| 4.1 | average {r.quantity} (zoomed px) | {r.simulated:.3f} | {r.thesis:.3f} | "
                     f"{role(Statistic(t41.name, 'average', r.quantity))} |")
    for name in (e.name for e in of_table("4.2")):
        c = pd.read_csv(root / name / "comparison.csv")
        c = c[c.quantity.str.startswith("mean_err")]
        for row, g in c.groupby("row", sort=False):
            g = g.set_index("quantity")
            sim = f"{g.at['mean_err_x', 'simulated']:.1f}, {g.at['mean_err_y', 'simulated']:.1f}"
            th = f"{g.at['mean_err_x', 'thesis']:.2f}, {g.at['mean_err_y', 'thesis']:.2f}"
            lines.append(f"| 4.2 | {row}: mean \\|error\\| x, y (full-frame px) | {sim} | {th} | "
                         f"{role(Statistic(name, row, 'mean_err_x'), Statistic(name, row, 'mean_err_y'))} |")
    return "\n".join(lines) + "\n"


#: The README's first run: a row of Table 4.2 and a reduced count, run from an empty folder.
FIRST_RUN = {"experiment": CIRCULAR.name, "row": "circular T=5", "motion": "circular", "horizon": 5, "trials": 10}


def first_run_numbers(root: Path) -> dict[str, float]:
    """What the README's first run prints, from the reference run in ``root``: the row's mean
    |error| over its first ``trials`` trials (the same trials: each trial's seed derives
    from the run's seed and its index), and the standard error of such a mean (the row's
    standard deviation over the reference's trials, sqrt(1/n - 1/N))."""
    t = pd.read_csv(Path(root) / FIRST_RUN["experiment"] / "trials.csv")
    g = t[(t.row == FIRST_RUN["row"]) & (t.status == "ok")]
    n = FIRST_RUN["trials"]
    out = {}
    for a in ("x", "y"):
        e = g[f"err_{a}"].abs()
        out[f"mean_err_{a}"] = float(e[g.trial < n].mean())
        out[f"se_{a}"] = float(e.std(ddof=1) * math.sqrt(max(1 / n - 1 / len(e), 0.0)))
    return out


def first_run(root: Path) -> str:
    """The README's first run: the commands and what they print, from the reference run."""
    v = first_run_numbers(root)
    th = thesis_tables().set_index(["row", "quantity"]).value
    row, n = FIRST_RUN["row"], FIRST_RUN["trials"]
    return (f"    p5 calibrate                                   # the default plant's calibration -> results/calibration/\n"
            f"    p5 run intercept --motion {FIRST_RUN['motion']} --horizon {FIRST_RUN['horizon']} --trials {n}\n\n"
            f"prints for `{row}` a mean |error| of {v['mean_err_x']:.1f} px in x and {v['mean_err_y']:.1f} in y "
            f"(full-frame px; the thesis's {th[(row, 'mean_err_x')]:.2f} and {th[(row, 'mean_err_y')]:.2f} over its 100 "
            f"trials): the committed reference's first {n} trials of that row, since every trial's seed derives from "
            f"the run's seed and the trial's index. Another {n} trials of the row would give a mean within about "
            f"{v['se_x']:.0f} px (x) and {v['se_y']:.0f} px (y) of the reference row's (one standard error).\n")


def films_section(root: Path) -> list[str]:
    """The run's films (``root/films``, made by ``p5 reproduce`` as ``p5 record`` makes them)."""
    f = Path(root) / "films" / "films.csv"
    if not f.exists():
        return []
    films = pd.read_csv(f)
    text = ["## Films: one trial of each Table 4.2 motion and one grasp per target\n",
            "Each is the run's own trial 0 of its row, rerun with its seed and filmed at sim time (`p5 record`): the "
            "wrist camera's binary frames with the blob's centre crossed, beside an outside view.\n"]
    for r in films.itertuples():
        text.append(f"\n{r.experiment}, {r.row} (trial {r.trial}: {r.status}, {r.frames} frames at {r.fps:g}/s)\n\n"
                    f"![{r.film}](films/{r.film})\n")
    return text


def run_table(root: Path) -> str:
    """A plain-text table of the run in ``root``: experiment, trials, sim s, wall s, from
    each finished folder's manifest, in the registry's order."""
    root = Path(root)
    rows = [(n, read_manifest(root / n)) for n in EXPERIMENTS if (root / n / "manifest.json").exists()]
    width = max([len("experiment")] + [len(n) for n, _ in rows])
    lines = [f"{'experiment':<{width}}  {'trials':>7}  {'sim s':>8}  {'wall s':>7}"]
    for n, m in rows:
        trials = sum(int(v) for v in m.get("counts_by_status", {}).values())
        sim, wall = m.get("sim_seconds", 0.0), m.get("wall_seconds", 0.0)
        lines.append(f"{n:<{width}}  {trials:>7}  {sim:>8.0f}  {wall:>7.0f}")
    return "\n".join(lines)


def _wall(folder: Path) -> float | None:
    """A finished folder's wall seconds (its manifest's), None when it has none."""
    if not (folder / "manifest.json").exists():
        return None
    return wall_seconds(read_manifest(folder))


def run_time(root: Path) -> str:
    """The run's wall time in words, from its manifests: the experiments (the thesis's,
    those beside a thesis table, and the extensions with the costliest of them) and the
    films, in all; then each study as it was made (kept by ``p5 reproduce`` while current)
    and the identification on its own."""
    root = Path(root)
    runs = {e.name: e for e in reproduced() if (root / e.name / "manifest.json").exists()}
    walls = {n: _wall(root / n) for n in ["snapshot", "calibration", *runs]}
    walls = {n: w for n, w in walls.items() if w is not None}
    total = sum(walls.values())
    beyond = {n: walls[n] for n, e in runs.items() if e.table == "none"}
    costliest = max(beyond, key=beyond.get) if beyond else None
    workers = read_manifest(root / of_table("4.1")[0].name).get("workers", "")
    films = _wall(root / "films")
    split = (f" ({(total - sum(beyond.values())) / 60:.1f} for the snapshot, the calibration and the thesis's "
             f"experiments, {sum(beyond.values()) / 60:.1f} for the extensions, of which `p5 {costliest}` "
             f"{beyond[costliest] / 60:.1f})" if costliest else "")
    whole = total + (films or 0.0)
    text = (f"`make reproduce` runs all of them at the thesis's counts: the committed run's experiments took "
            f"{total / 60:.1f} minutes of wall time on {workers} workers"
            + (f" and its films {films / 60:.1f} more, {whole / 60:.1f} in all" if films is not None else "")
            + f", the sum of its manifests' wall seconds{split}.")
    studies = [(f"`p5 {e.name}`", _wall(root / e.name)) for e in optional()]
    studies += [("`p5 sensitivity`", _wall(root / "sensitivity")), ("the speed curve", _wall(root / "speed-curve"))]
    studies = [(what, w) for what, w in studies if w is not None]
    if studies:
        text += (" Its studies took, when they were made: " + ", ".join(f"{what} {w / 60:.1f}" for what, w in studies)
                 + "; `make reproduce` keeps each while the code and the plant that made it are this checkout's "
                 f"(REPORT.md's table of the studies says which are), so on unchanged code it costs the "
                 f"{whole / 60:.1f}.")
    ident = _wall(root / "identify")
    if ident is not None:
        text += f" The committed `p5 identify` (`make identify`, run on its own) took {ident / 60:.1f}."
    return text + "\n"
