"""docs/adding-an-experiment.md works as written: its example module, loaded as a module
of p5cli.protocols with its TOML passed by --settings, becomes a command through the
same code every registered experiment uses, and runs to the output contract."""

import json
import re
import sys
import types
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]


def _blocks(text: str) -> list[str]:
    """The doc's indented code blocks, dedented."""
    out, cur = [], []
    for line in text.split("\n"):
        if line.startswith("    ") or (cur and not line.strip()):
            cur.append(line[4:])
        else:
            if any(c.strip() for c in cur):
                out.append("\n".join(cur).strip("\n"))
            cur = []
    return out


@pytest.mark.slow
def test_the_recipe_makes_a_working_experiment(tmp_path, monkeypatch):
    from p5cli.cli import make_command

    doc = (ROOT / "docs" / "adding-an-experiment.md").read_text()
    blocks = _blocks(doc)
    toml = next(b for b in blocks if b.startswith("# How far"))
    code = next(b for b in blocks if "class Drift(Experiment)" in b)
    (tmp_path / "drift.toml").write_text(re.sub(r"\s+#.*", "", toml) + "\n")
    mod = types.ModuleType("p5cli.protocols.drift")
    mod.__package__ = "p5cli.protocols"
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    exec(compile(code, "docs/adding-an-experiment.md", "exec"), mod.__dict__)
    exp = mod.EXPERIMENT
    page_code = next(b for b in blocks if "class DriftPage(Page)" in b)
    from p5cli.report.pages import PAGES, page_for

    monkeypatch.setattr("p5cli.report.pages.base.PAGES", dict(PAGES))
    exec(compile(page_code, "docs/adding-an-experiment.md", "exec"), {"__name__": "p5cli.report.pages.drift"})
    out = tmp_path / "out"
    cmd = make_command(exp)
    bad = CliRunner().invoke(cmd, ["--settings", str(tmp_path / "drift.toml"), "--trials", "0", "--out", str(out)])
    assert bad.exit_code == 2 and "--trials" in bad.output  # a usage error names its option
    # one worker: the recipe's module lives in this process only (a real one is a file every worker imports)
    res = CliRunner().invoke(cmd, ["--settings", str(tmp_path / "drift.toml"), "--trials", "2", "--duration", "30",
                                   "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    trials = pd.read_csv(out / "trials.csv")
    assert set(trials.status) == {"ok"} and trials.seed.nunique() == 2
    assert len(trials) == 2 * 60  # --duration 30 s at a frame every 0.5 s, per run
    summary = pd.read_csv(out / "summary.csv")
    assert (summary.std_x > 0).all() and (summary.std_x < 5).all()  # the held camera drifts, by pixels at most
    man = json.loads((out / "manifest.json").read_text())
    assert man["experiment"] == "drift" and man["settings"]["runs"] == 2
    assert "scatter over a hold" in page_for(exp).why(exp, out, tmp_path)
