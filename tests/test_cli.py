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
    # its head names the plant and says the counts are reduced; the training cells are marked
    head = report.split("## ", 1)[0]
    assert "**Plant**: the identified plant" in head and "reduced counts in static-imaging" in head
    assert "intercept-linear 10 trials" in head
    assert "| linear y T=5 | " in report and "*fit*" in report.split("| linear y T=5 | ", 1)[1].split("\n", 1)[0]
    assert "*fit*" not in report.split("| linear y T=3 | ", 1)[1].split("\n", 1)[0]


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


#: What a ``--help`` must not load (benchmarks/bench_cli.py times it): ~0.8 s of a 1.0 s start.
HEAVY = ("pandas", "scipy", "pybullet", "matplotlib", "dask", "distributed", "imageio", "optuna", "SALib")


def _heavy_loaded(*argv) -> tuple[str, list]:
    """``p5 ARGV`` in a fresh process: its stdout and which of ``HEAVY`` it imported."""
    import ast
    import subprocess
    import sys

    probe = ("import sys; from p5cli.cli import main\n"
             "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
             f"print(sorted(m for m in {HEAVY!r} if m in sys.modules), file=sys.stderr)")
    res = subprocess.run([sys.executable, "-c", probe, *argv], capture_output=True, text=True, timeout=120)
    return res.stdout, ast.literal_eval(res.stderr.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [["--help"], ["intercept-linear", "--help"], ["reproduce", "--help"],
                                  ["sensitivity", "--help"], ["record", "--help"], ["run", "intercept", "--help"]])
def test_help_loads_no_heavy_library(argv):
    """Every command's help leaves pandas, SciPy, PyBullet, matplotlib and the studies'
    libraries unimported (the lazy imports of ``p5cli.lazy``)."""
    out, heavy = _heavy_loaded(*argv)
    assert "Usage:" in out and heavy == []


def test_a_running_command_loads_what_it_uses(tmp_path):
    """The probe sees an import when there is one: a snapshot renders, so PyBullet is loaded."""
    out, heavy = _heavy_loaded("snapshot", "--out", str(tmp_path / "snap"))
    assert "pybullet" in heavy and "scipy" in heavy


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
              "--plant", plant)
    assert res.exit_code == 0, res.output
    assert json.loads((root / "repeatability" / "manifest.json").read_text())["experiment"] == "repeatability"
    assert (root / "repeatability" / "trials.csv").read_text() == (quick_results / "repeatability" / "trials.csv").read_text()
    for name, mtime in kept.items():
        assert (root / name / "trials.csv").stat().st_mtime_ns == mtime, name
    assert (root / "REPORT.md").exists()


def test_reproduce_says_where_it_is_on_stderr_and_tabulates_the_run(quick_results):
    """Each step announced as [k/n] on stderr, in order, with no control characters when
    stderr is not a terminal; stdout ends with the run's table (experiment, trials, sim s,
    wall s) naming every experiment."""
    from p5cli.protocols import reproduced

    ran = [e.name for e in reproduced()]
    err = (quick_results.parent / "stderr.txt").read_text()
    out = (quick_results.parent / "stdout.txt").read_text()
    names = ["snapshot", "calibration", *ran, "films"]
    n = len(names)
    positions = [err.find(f"[{k + 1}/{n}] {name}") for k, name in enumerate(names)]
    assert all(p >= 0 for p in positions) and positions == sorted(positions), err[:2000]
    assert "\r" not in err and "\x1b" not in err
    table = out[out.index("experiment  "):].splitlines()
    assert table[0].split() == ["experiment", "trials", "sim", "s", "wall", "s"]
    assert [line.split()[0] for line in table[1:]] == ran


def test_reproduce_quiet_keeps_stderr_empty(run, tmp_path, monkeypatch):
    """--quiet: no progress at all (the run itself stubbed: the CLI's side is what is tested)."""
    import p5cli.reproduce as rep

    seen = {}

    def fake(root, progress=None, on_step=None, on_start=None, **kw):
        seen["progress"] = progress
        for name in ("snapshot", "calibration"):
            on_start(name)
            on_step(name, 0.0, None)
        (root / "REPORT.md").write_text("")
        return root / "REPORT.md"

    monkeypatch.setattr(rep, "reproduce_all", fake)
    res = CliRunner().invoke(cli, ["reproduce", "--out", str(tmp_path / "r"), "--quiet"])
    assert res.exit_code == 0, res.output
    assert res.stderr == "" and seen["progress"] is None and "wrote" in res.stdout
    res = CliRunner().invoke(cli, ["reproduce", "--out", str(tmp_path / "s")])
    assert res.exit_code == 0 and "[1/" in res.stderr and "[2/" in res.stderr


def test_reproduce_films_the_run_s_own_trials(quick_results):
    """films/: a GIF per filmed trial (a quick run: one Table 4.2 row, one grasp) with the frame count films.csv
    gives, each film's trial the run's own (its status is the one trials.csv holds for trial
    0 of that row), and REPORT.md shows them."""
    import pandas as pd
    from PIL import Image

    from p5cli.record import QUICK_FILMS

    films = pd.read_csv(quick_results / "films" / "films.csv")
    assert list(zip(films.experiment, films.row)) == list(QUICK_FILMS)
    report = (quick_results / "REPORT.md").read_text()
    for r in films.itertuples():
        with Image.open(quick_results / "films" / r.film) as im:
            assert im.n_frames == r.frames > 10
        t = pd.read_csv(quick_results / r.experiment / "trials.csv")
        key = "row" if r.experiment.startswith("intercept") else "target"
        assert t[(t[key] == r.row) & (t.trial == 0)].status.iloc[0] == r.status
        assert f"(films/{r.film})" in report


def test_gui_without_a_display_is_one_line_and_exit_1(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    res = CliRunner().invoke(cli, ["--gui", "snapshot", "--out", str(tmp_path / "s")])
    assert res.exit_code == 1 and "--gui needs a display" in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1 and not (tmp_path / "s").exists()


def test_the_plants_go_by_name_and_the_identified_one_is_the_default(tmp_path):
    from p5cli.plant.spec import DOCUMENTED_PLANT_TOML, IDENTIFIED_PLANT_TOML, load_spec, plant_name

    assert load_spec().as_dict() == load_spec("identified").as_dict() == load_spec(IDENTIFIED_PLANT_TOML).as_dict()
    assert load_spec("documented").as_dict() == load_spec(DOCUMENTED_PLANT_TOML).as_dict()
    assert load_spec().as_dict() != load_spec("documented").as_dict()
    assert plant_name(load_spec().with_faults({"drop": 0.1}).as_dict()) == "identified"
    assert plant_name(load_spec("documented").with_overrides({"camera": {"fps": 24.0}}).as_dict()) is None
    res = CliRunner().invoke(cli, ["snapshot", "--out", str(tmp_path / "x"), "--plant", "identifed"])
    assert res.exit_code == 1 and "identified, documented or a plant FILE" in res.output


def test_a_calibration_of_another_plant_is_refused(run, tmp_path):
    cal = tmp_path / "cal"
    assert run("calibrate", "--points", "4", "--out", str(cal), "--plant", "documented").exit_code == 0
    res = run("repeatability", "--trials", "1", "--out", str(tmp_path / "o"), "--calibration",
              str(cal / "calibration.json"))
    assert res.exit_code == 1 and "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1
    assert "made on the documented plant, not this run's (identified)" in res.output
    assert not (tmp_path / "o").exists()
    ok = run("repeatability", "--trials", "1", "--out", str(tmp_path / "o"), "--calibration",
             str(cal / "calibration.json"), "--plant", "documented")
    assert ok.exit_code == 0, ok.output


def test_report_marks_what_the_run_s_plant_was_fitted_to(tmp_path):
    """The identified plant's runs mark the identification's training statistics; a run of
    the documented plant (nothing fitted) marks none."""
    import json

    from p5cli.names import Statistic
    from p5cli.plant import load_spec
    from p5cli.report import fitted_statistics

    from p5cli.identify import load_identify

    d = tmp_path / "intercept-linear"
    d.mkdir()
    for plant, n in (("identified", len(load_identify().training)), ("documented", 0)):
        (d / "manifest.json").write_text(json.dumps({"spec": load_spec(plant).as_dict()}))
        fitted = fitted_statistics(tmp_path)
        assert len(fitted) == n, plant
    (d / "manifest.json").write_text(json.dumps({"spec": load_spec("identified").as_dict()}))
    assert Statistic("intercept-circular", "circular T=3", "mean_err_x") in fitted_statistics(tmp_path)
    # the fit the run's folder holds says what the plant was fitted to, whatever identify.toml says now
    (tmp_path / "identify").mkdir()
    (tmp_path / "identify" / "manifest.json").write_text(json.dumps(
        {"training": ["repeatability | 100 trials | std_x"]}))
    assert fitted_statistics(tmp_path) == {Statistic("repeatability", "100 trials", "std_x")}


def test_p5_run_name_is_p5_name_for_every_command():
    from p5cli.cli import cli as group

    run_group = group.commands["run"]
    for name, cmd in group.commands.items():
        if name != "run":
            assert run_group.commands.get(name) is cmd, name
    res = CliRunner().invoke(group, ["run", "snapshot", "--help"])
    assert res.exit_code == 0 and "--joints" in res.output


def test_progress_in_a_pipe_moves_in_plain_lines():
    """Off a terminal the progress is lines that advance (every tenth and every every_s),
    each with the count, the share and an ETA, and the last says all done."""
    import io

    from p5cli.cli.progress import LineProgress

    t = [0.0]
    out = io.StringIO()
    with LineProgress(20, "[3/17] static-imaging", file=out, every_s=5.0, clock=lambda: t[0]) as bar:
        for _ in range(20):
            t[0] += 1.0
            bar.update(1)
    lines = out.getvalue().splitlines()
    assert lines[0] == "[3/17] static-imaging: 0/20 done (0%), 0 s"
    assert "2/20 done (10%), 2 s, ETA 18 s" in lines[1]
    assert lines[-1].endswith("20/20 done (100%), 20 s") and len(lines) == 11
    assert "\r" not in out.getvalue() and "\x1b" not in out.getvalue()
