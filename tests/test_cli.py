"""The p5 command line, end to end (click's runner, no subprocess)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib import image as mpimg
from scipy import ndimage

from p5cli.cli import cli


@pytest.fixture
def run():
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, list(args))


def test_snapshot_writes_frames(run, tmp_path):
    out = tmp_path / "snap"
    res = run("snapshot", "--out", str(out), "--object", "95,5", "--seed", "2")
    assert res.exit_code == 0, res.output
    grey = mpimg.imread(out / "grey.png")
    binary = mpimg.imread(out / "binary.png")
    assert grey.shape[:2] == (240, 256) and binary.shape[:2] == (240, 256)
    info = json.loads((out / "snapshot.json").read_text())
    assert info["object_xy_cm"] == [95.0, 5.0]
    # the disk (radius ~10 zoomed px) is the biggest blob, 5 cm right of and 5 cm above the
    # image centre (image y runs along base -y), at ~8 zoomed px per cm
    lab, n = ndimage.label(binary[..., 0] > 0.5)
    sizes = ndimage.sum_labels(np.ones_like(lab), lab, range(1, n + 1))
    big = 1 + int(np.argmax(sizes))
    cy, cx = ndimage.center_of_mass(lab == big)
    assert 250 < sizes.max() < 450
    # (within the few px by which the arm's sag on its gears under gravity moves the view)
    assert abs(cx - (127.5 + 40.2)) < 6 and abs(cy - (119.5 - 40.2)) < 6


def test_snapshot_with_joints(run, tmp_path):
    res = run("snapshot", "--out", str(tmp_path / "s"), "--joints", "5,57.3,-101.3,43.9,5")
    assert res.exit_code == 0, res.output
    info = json.loads((tmp_path / "s" / "snapshot.json").read_text())
    assert abs(info["joints_deg"][0] - 5.0) < 0.1


@pytest.mark.parametrize("args, needle", [
    (["--object", "1,2,3"], "X,Y"),
    (["--object", "a,b"], "X,Y"),
    (["--joints", "0,0,0"], "TH1"),
    (["--joints", "0,0,0,200,0"], "joint 4"),
    (["--seed", "-1"], "seed"),
    (["--settle", "-2"], "settle"),
])
def test_snapshot_bad_input_is_a_usage_error(run, tmp_path, args, needle):
    out = tmp_path / "bad"
    res = run("snapshot", "--out", str(out), *args)
    assert res.exit_code == 2
    assert needle in res.output and "Traceback" not in res.output
    assert not (out / "grey.png").exists()


def test_snapshot_refuses_full_folder_without_force(run, tmp_path):
    out = tmp_path / "o"
    assert run("snapshot", "--out", str(out)).exit_code == 0
    res = run("snapshot", "--out", str(out))
    assert res.exit_code == 2 and "--force" in res.output
    assert run("snapshot", "--out", str(out), "--force").exit_code == 0


def test_missing_plant_file_is_one_line_error(run, tmp_path):
    res = run("snapshot", "--out", str(tmp_path / "x"), "--plant", str(tmp_path / "none.toml"))
    assert res.exit_code == 1
    assert "not found" in res.output and "Traceback" not in res.output


def test_quick_reproduce_runs_every_experiment(quick_results):
    root = quick_results
    assert (root / "snapshot" / "grey.png").exists()
    assert (root / "calibration" / "calibration.json").exists()
    for name in ("static-imaging", "repeatability", "timing", "intercept-linear", "intercept-circular", "kalman",
                 "compare-estimators", "shape-bias", "laser-depth", "servo", "grasp"):
        for f in ("trials.csv", "summary.csv", "comparison.csv", "manifest.json"):
            assert (root / name / f).exists(), (name, f)
        assert json.loads((root / name / "manifest.json").read_text())["experiment"] == name
        assert not (root / name / "trials.partial.jsonl").exists()
    report = (root / "REPORT.md").read_text()
    for title in ("Table 4.1", "Repeatability", "Timing", "Table 4.2", "Figs 4.1-4.3", "predictors compared",
                  "non-symmetric objects", "holding a height", "closed-loop servoing", "grasping static and moving",
                  "Plant parameters"):
        assert title in report
    assert "![table-4.2.png](intercept-linear/table-4.2.png)" in report


def test_reproduce_refuses_a_bad_plant_file_before_touching_the_folder(run, tmp_path):
    bad = tmp_path / "plant.toml"
    bad.write_text("[settings.intercept]\nchange_px = 99\n")
    res = run("reproduce", "--quick", "--out", str(tmp_path / "r"), "--plant", str(bad))
    assert res.exit_code == 1 and "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_reproduce_refuses_a_full_folder(run, tmp_path):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "REPORT.md").write_text("keep")
    res = run("reproduce", "--quick", "--out", str(tmp_path / "r"))
    assert res.exit_code == 2 and "--force" in res.output
    assert (tmp_path / "r" / "REPORT.md").read_text() == "keep"


def test_help_lists_commands(run):
    res = run("--help")
    assert res.exit_code == 0 and "snapshot" in res.output and "reproduce" in res.output


def test_reproduce_resume_keeps_finished_experiments(run, quick_results, tmp_path):
    import shutil

    root = tmp_path / "r"
    shutil.copytree(quick_results, root)
    # the repeatability run "was interrupted": no manifest, a journal of some trials
    (root / "repeatability" / "manifest.json").unlink()
    kept = {name: (root / name / "trials.csv").stat().st_mtime_ns
            for name in ("static-imaging", "timing", "intercept-linear", "intercept-circular")}
    from conftest import reference_plant_file

    plant = reference_plant_file()  # the quick run's plant
    res = run("reproduce", "--quick", "--out", str(root), "--resume", "--workers", "1",
              *(["--plant", plant] if plant else []))
    assert res.exit_code == 0, res.output
    assert json.loads((root / "repeatability" / "manifest.json").read_text())["experiment"] == "repeatability"
    assert (root / "repeatability" / "trials.csv").read_text() == (quick_results / "repeatability" / "trials.csv").read_text()
    for name, mtime in kept.items():
        assert (root / name / "trials.csv").stat().st_mtime_ns == mtime, name
    assert (root / "REPORT.md").exists()
