"""`p5 sweep`: a grid of cells, one folder each, a combined CSV, bad specs refused."""

import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli

SPEC = """
experiment = "intercept"
motions = ["linear-x"]
trials = 2
seed = 4
[grid]
horizon = [3.0]
estimator = ["thesis", "thesis-text"]
"plant.targets.linear_speed_px_s" = [32.0]
"""


def _run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_sweep_runs_every_cell(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sw"
    res = _run("sweep", spec, "--out", out)
    assert res.exit_code == 0, res.output
    cells = pd.read_csv(out / "cells.csv")
    assert list(cells.cell) == ["cell-000", "cell-001"] and list(cells.estimator) == ["thesis", "thesis-text"]
    combined = pd.read_csv(out / "sweep.csv")
    assert len(combined) == 2 and list(combined.columns[:4]) == ["cell", "horizon", "estimator",
                                                                  "plant.targets.linear_speed_px_s"]
    assert (combined.row == "linear x T=3").all() and (combined.trials == 2).all()
    for c in cells.cell:
        for f in ("trials.csv", "summary.csv", "comparison.csv", "manifest.json", "calibration/calibration.json"):
            assert (out / c / f).exists()
    # the plant override reached the plant: the slower speed in the manifest
    import json
    man = json.loads((out / "cell-000" / "manifest.json").read_text())
    assert man["spec"]["targets"]["linear_speed_px_s"] == 32.0
    # resume keeps finished cells
    res = _run("sweep", spec, "--out", out, "--resume")
    assert res.exit_code == 0 and pd.read_csv(out / "sweep.csv").equals(combined)


@pytest.mark.parametrize("text, needle", [
    ('experiment = "timing"\n[grid]\nhorizon=[3.0]\n', "only sweepable"),
    ('[grid]\nspeed=[1]\n', "unknown grid key"),
    ('[grid]\n"plant.camera.nope"=[1]\n', "nope"),
    ('[grid]\nhorizon=[-1.0]\n', "horizon"),
    ('[grid]\nestimator=["kalman"]\n', "estimator"),
    ('motions=["spiral"]\n[grid]\nhorizon=[3.0]\n', "motions"),
    ('trials=0\n[grid]\nhorizon=[3.0]\n', "trials"),
    ('colour="red"\n[grid]\nhorizon=[3.0]\n', "unknown key"),
    ('[grid\n', "not valid TOML"),
    ('[grid]\nimages=[8]\n', "exactly 3 images"),
])
def test_bad_sweep_specs(tmp_path, text, needle):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    res = _run("sweep", spec, "--out", tmp_path / "o")
    assert res.exit_code == 1 and needle in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()
