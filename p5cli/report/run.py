"""What a run was, in REPORT.md's words: its plant (which packaged plant, what it was
fitted to), its counts, and the settings fitted with the plant."""

from __future__ import annotations

import json

from pathlib import Path

from ..config import read_toml, settings_path
from ..identify import load_identify
from ..names import Statistic
from ..output import read_manifest
from ..plant.spec import plant_name
from ..protocols import EXPERIMENTS
from .format import FIT_MARK, fmt


def run_spec(root: Path) -> dict | None:
    """The plant (its manifest dict) the experiments in ``root`` ran on: the first
    experiment manifest's."""
    for name in EXPERIMENTS:
        if (Path(root) / name / "manifest.json").exists():
            return read_manifest(Path(root) / name).get("spec")
    return None


def fitted_statistics(root: Path) -> frozenset:
    """The statistics (``Statistic``) the run's plant was fitted to: the
    identification's training set (experiments/identify.toml) when the run in ``root``
    ran on the packaged identified plant; none for the documented plant or another file
    (whose fit, if any, this project cannot know)."""
    if plant_name(run_spec(root)) != "identified":
        return frozenset()
    return frozenset(Statistic.parse(stat) for stat in fit_training(root))


def fit_training(root: Path) -> tuple[str, ...]:
    """The training set of the fit that made the identified plant: the one ``root/identify``
    records (its manifest), where the run's folder holds it, else experiments/identify.toml's
    (the file changes before its next fit lands; the fit is what the plant was fitted to)."""
    man = Path(root) / "identify" / "manifest.json"
    if man.exists():
        training = json.loads(man.read_text()).get("training")
        if training:
            return tuple(training)
    return tuple(load_identify().training)


def plant_words(root: Path) -> str:
    """The run's plant in words, for REPORT.md's head."""
    name = plant_name(run_spec(root))
    if name == "identified":
        n = len(fit_training(root))
        return (f"the identified plant (`--plant identified`, the default: experiments/plant-identified.toml, the "
                f"documented plant.toml with its open parameters fitted by `p5 identify` to {n} training statistics "
                f"of the thesis; the cells marked {FIT_MARK} are those statistics, every other number is a "
                f"prediction)")
    if name == "documented":
        return "the documented plant (`--plant documented`: plant.toml's chosen values, none fitted to the thesis)"
    return "a plant file of its own (neither packaged plant: its manifest's spec is below)"


def counts_words(root: Path) -> str:
    """Each experiment's count (its ``--trials`` setting) as the run's manifests hold it,
    and whether those are the thesis's (the settings files') or reduced."""
    parts, reduced = [], []
    for name, exp in EXPERIMENTS.items():
        d = Path(root) / name
        if exp.count is None or not (d / "manifest.json").exists():
            continue
        have = read_manifest(d).get("settings", {}).get(exp.count)
        default = getattr(exp.default_settings(), exp.count)
        parts.append(f"{name} {have} {exp.count}")
        if have != default:
            reduced.append(name)
    if not parts:
        return ""
    which = ("the full counts of the settings files (the thesis's where it gives one)" if not reduced else
             f"reduced counts in {', '.join(reduced)} (e.g. `p5 reproduce --quick`): not the thesis's")
    return f"{which}: {'; '.join(parts)}"


def fitted_settings_line(exp, folder: Path) -> str:
    """The experiment's settings its run's plant fixed (an identified plant's
    ``[settings.NAME]``: identified with the plant), beside the settings file's values;
    empty when none."""
    spec = read_manifest(folder).get("spec") or {}
    fixed = (spec.get("settings") or {}).get(exp.settings_name) or {}
    if not fixed:
        return ""
    default = read_toml(settings_path(exp.settings_name), "settings")
    said = ", ".join(f"{k} = {fmt(v) if isinstance(v, float) else v} (the settings file's "
                     f"{default.get(k)})" for k, v in fixed.items())
    return (f"\nSettings fitted with the plant (its [settings.{exp.settings_name}]): {said}; the numbers above ran "
            f"with them.\n")


#: The study folders a run's root may hold beside its experiments, and what makes each.
_STUDIES = (("sensitivity", "`p5 sensitivity` (`make sensitivity`)"),
            ("speed-curve", "`p5 reproduce --with-speed-curve`"),
            ("identify", "`p5 identify` (`make identify`)"))


def studies_provenance(root: Path) -> list[str]:
    """REPORT.md's table of where each study in ``root`` came from: which commit made it,
    when, its wall time, and whether this code on the run's plant would make it again
    (``p5cli.provenance.study_state``; the identification against the documented plant
    it starts from).  A stale study is named stale, with why."""
    from ..plant.spec import load_spec
    from ..protocols import optional
    from ..provenance import code_digest, study_state

    root = Path(root)
    plant = run_spec(root)
    rows = [(e.name, f"`p5 {e.name}` (`p5 reproduce --with-{e.name}`)", plant) for e in optional()]
    rows += [(name, how, load_spec("documented").as_dict() if name == "identify" else plant) for name, how in _STUDIES]
    lines = []
    for name, how, against in rows:
        if not (root / name / "manifest.json").exists():
            continue
        st = study_state(root / name, against)
        state = "current: this code makes it on this plant" if st.current else f"**stale**: {st.why}"
        commit = f"`{st.git_commit[:10]}`" if st.git_commit else "unknown"
        wall = f"{st.wall_s:.0f}" if st.wall_s is not None else ""
        lines.append(f"| {name} | {how} | {commit} | {st.made_utc or 'unknown'} | {wall} | {state} |")
    if not lines:
        return []
    return ["Where the studies come from (a study is kept by `p5 reproduce` while this code, digest "
            f"`{code_digest()}`, on this plant would make it again; a stale one is run again when asked for):\n\n"
            "| study | made by | commit | made (UTC) | wall s | state |\n|---|---|---|---|---|---|\n"
            + "\n".join(lines) + "\n"]
