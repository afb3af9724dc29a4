"""Issue 8: bad input through the CLI, injected faults, and nothing lost or duplicated.

Every bad-input case below goes through the real command line (click's runner): one line
naming the input and what is allowed, exit code 2 (usage) or 1 (runtime), no traceback,
and no result file left behind.
"""

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli import faults, runner
from p5cli.cli import cli
from p5cli.plant import Plant, Static, load_spec
from p5cli.plant.spec import DOCUMENTED_PLANT_TOML

RESULT_FILES = ("trials.csv", "summary.csv", "comparison.csv", "manifest.json", "calibration.json", "sweep.csv",
                "REPORT.md", "grey.png")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Broken inputs: plant files, calibrations, sweep specs, a file where a folder goes."""
    d = tmp_path_factory.mktemp("bad")
    good = DOCUMENTED_PLANT_TOML.read_text()
    (d / "corrupt.toml").write_text("not = [valid\n")
    (d / "wrongtype.toml").write_text(good.replace("fps = 30.0", 'fps = "thirty"', 1))
    (d / "unknownsec.toml").write_text(good + "\n[camera2]\nfoo = 1\n")
    (d / "unknownkey.toml").write_text(good.replace("zoom = 2\n", "zoom = 2\nzoom_extra = 3\n", 1))
    (d / "missingkey.toml").write_text("\n".join(l for l in good.splitlines() if not l.startswith("px_per_cm_full")))
    (d / "shortlist.toml").write_text(good.replace("home_xyz_cm = [90.0, 0.0, 60.0]", "home_xyz_cm = [90.0, 0.0]", 1))
    (d / "farhome.toml").write_text(good.replace("home_xyz_cm = [90.0, 0.0, 60.0]", "home_xyz_cm = [300.0, 0.0, 60.0]", 1))
    (d / "lowhome.toml").write_text(good.replace("home_xyz_cm = [90.0, 0.0, 60.0]", "home_xyz_cm = [90.0, 0.0, 3.0]", 1))
    (d / "nan.toml").write_text(good.replace("fps = 30.0", "fps = nan", 1))
    (d / "baddt.toml").write_text(good.replace("dt_s = 0.0020833333333333333", "dt_s = 0.003", 1))
    (d / "badcal.json").write_text('{"bad json')
    (d / "wrongcal.json").write_text('{"a": 1}')
    (d / "listcal.json").write_text('[1, 2]')
    (d / "halfcal.json").write_text('{"coefficients": {"a": 1, "b": 0, "x0": 0, "c": 0}, "laser_px": [1, 2]}')
    (d / "lasercal.json").write_text('{"coefficients": {"a": 1, "b": 0, "x0": 0, "c": 0, "d": 1, "y0": 0}, '
                                     '"laser_px": [1, "x"]}')
    (d / "afile").write_text("x")
    from p5cli.settings import settings_path

    look = settings_path("intercept").read_text()
    (d / "farchange.toml").write_text(look.replace("change_px = 2 ", "change_px = 12 ", 1))
    (d / "badrange.toml").write_text(look.replace("change_px = [1, 9]", "change_px = [9, 1]", 1))
    sweep = 'experiment = "intercept"\nmotions = ["linear-x"]\ntrials = 2\n'
    (d / "sweep_bad.toml").write_text("horizon = [3\n")
    (d / "sweep_unknown.toml").write_text(sweep + "bogus = 1\n[grid]\nhorizon = [3.0]\n")
    (d / "sweep_neg.toml").write_text(sweep + "[grid]\nhorizon = [-3.0]\n")
    (d / "sweep_fast.toml").write_text(sweep + '[grid]\n"plant.targets.linear_speed_px_s" = [36.0, 5000.0]\n')
    (d / "sweep_badkey.toml").write_text(sweep + '[grid]\n"plant.camera.nokey" = [1.0]\n')
    (d / "sweep_badtype.toml").write_text(sweep + '[grid]\n"plant.camera.fps" = ["fast"]\n')
    return d


EXPERIMENTS = ["static-imaging", "repeatability", "timing", "intercept-linear", "intercept-circular",
               "compare-estimators", "shape-bias", "laser-depth", "servo", "grasp"]

#: The commands that build plants (timing reads the interception runs alone)
SIMULATING = [e for e in EXPERIMENTS if e != "timing"]

#: (command args, expected exit code, a word the message must contain); {d} is the folder of broken inputs
CASES = [
    *[([e, "--seed", "-1"], 2, "--seed") for e in SIMULATING],
    *[([e, "--workers", "0"], 2, "--workers") for e in SIMULATING],
    *[([e, "--plant", "{d}/none.toml"], 1, "not found") for e in SIMULATING],
    *[([e, "--plant", "{d}/corrupt.toml"], 1, "not valid TOML") for e in SIMULATING],
    *[([e, "--faults", "drop=2"], 2, "[0, 1]") for e in SIMULATING],
    *[([e, "--faults", "smoke=0.1"], 2, "kinds") for e in SIMULATING],
    *[([e, "--scheduler", "nonsense"], 2, "tcp://") for e in SIMULATING],
    *[(["timing", opt, "1"], 2, "No such option") for opt in ("--seed", "--workers", "--plant", "--faults",
                                                               "--scheduler")],
    *[([e, "--force", "--resume"], 2, "--resume") for e in EXPERIMENTS],
    *[([e, "--out", "{d}/afile"], 2, "file") for e in EXPERIMENTS],
    *[([e, "--out", "{d}/afile/sub"], 2, "cannot make the folder") for e in EXPERIMENTS],
    (["intercept-linear", "--plant", "{d}/wrongtype.toml"], 1, "fps must be a number"),
    (["intercept-linear", "--plant", "{d}/unknownsec.toml"], 1, "unknown section [camera2]"),
    (["intercept-linear", "--plant", "{d}/unknownkey.toml"], 1, "unknown key 'zoom_extra'"),
    (["intercept-linear", "--plant", "{d}/missingkey.toml"], 1, "missing the key 'px_per_cm_full'"),
    (["intercept-linear", "--plant", "{d}/shortlist.toml"], 1, "list of 3"),
    (["repeatability", "--plant", "{d}/farhome.toml"], 1, "off the table"),
    (["repeatability", "--plant", "{d}/lowhome.toml"], 1, "below the table"),
    (["repeatability", "--plant", "{d}/nan.toml"], 1, "finite"),
    (["grasp", "--plant", "{d}/baddt.toml", "--trials", "1", "--target", "static"], 1, "dt_s"),
    *[([e, "--calibration", "{d}/none.json"], 1, "not found") for e in ("repeatability", "intercept-linear", "servo")],
    *[([e, "--calibration", "{d}/badcal.json"], 1, "corrupt") for e in ("repeatability", "intercept-circular", "laser-depth")],
    (["intercept-linear", "--calibration", "{d}/wrongcal.json"], 1, "\"coefficients\" must be an object"),
    (["intercept-linear", "--calibration", "{d}/badcal.json"], 1, "not valid JSON (line 1"),
    (["intercept-linear", "--calibration", "{d}/listcal.json"], 1, "must hold a JSON object"),
    (["intercept-linear", "--calibration", "{d}/halfcal.json"], 1, "lacks the number(s) d, y0"),
    (["intercept-linear", "--calibration", "{d}/lasercal.json"], 1, "\"laser_px\" must be two numbers"),
    (["intercept-linear", "--settings", "{d}/farchange.toml"], 1, "change_px = 12 is outside its admissible range [1, 9]"),
    (["intercept-linear", "--settings", "{d}/badrange.toml"], 1, "lower <= upper"),
    *[([e, "--trials", t], 2, "--trials") for e in ("static-imaging", "repeatability", "grasp")
      for t in ("0", "-3", "x", "99999999999999999999")],
    *[(["intercept-linear", "--horizon", h], 2, "estimation time") for h in ("0", "-3", "abc", "", "1e9", "nan")],
    (["intercept-circular", "--estimator", "foo"], 2, "thesis"),
    (["intercept-linear", "--images", "1"], 2, "--images"),
    (["intercept-linear", "--images", "5"], 2, "exactly 3 images"),
    (["intercept-linear", "--interval", "0"], 2, "--interval"),
    (["intercept-linear", "--latency", "-1"], 2, "seconds"),
    (["intercept-linear", "--axis", "z"], 2, "'x', 'y', 'both'"),
    (["run", "intercept", "--motion", "spiral"], 2, "'linear', 'circular'"),
    (["run", "nosuch"], 2, "No such command"),
    (["servo", "--target", "foo"], 2, "'static', 'linear', 'linear-y', 'circular'"),
    (["servo", "--duration", "0"], 2, "--duration"),
    (["grasp", "--target", "tumbling"], 2, "'static', 'linear', 'circular'"),
    (["snapshot", "--object", "500,0"], 2, "off the table"),
    (["snapshot", "--object", "nan,0"], 2, "finite"),
    (["snapshot", "--joints", "0,0,0,200,0"], 2, "joint 4"),
    (["calibrate", "--object", "0,500"], 2, "off the table"),
    (["calibrate", "--out", "{d}/afile/sub"], 2, "cannot make the folder"),
    (["sweep", "{d}/none.toml"], 1, "not found"),
    (["sweep", "{d}/sweep_bad.toml"], 1, "not valid TOML"),
    (["sweep", "{d}/sweep_unknown.toml"], 1, "unknown key(s) bogus"),
    (["sweep", "{d}/sweep_neg.toml"], 1, "(0, 60]"),
    (["sweep", "{d}/sweep_fast.toml"], 1, "linear_speed_px_s = 5000.0 is outside its admissible range [31.7, 36.5]"),
    (["sweep", "{d}/sweep_badkey.toml"], 1, "no key 'nokey'"),
    (["sweep", "{d}/sweep_badtype.toml"], 1, "must be a number"),
    (["sweep", "{d}/sweep_neg.toml", "--faults", "kill"], 2, "KIND=PROBABILITY"),
    (["reproduce", "--workers", "0"], 2, "--workers"),
    (["reproduce", "--out", "{d}/afile"], 2, "file"),
    (["reproduce", "--faults", "drop=0.1,drop=0.2"], 2, "twice"),
    (["nosuchcommand"], 2, "No such command"),
]


def _args(case, d: Path, out: Path):
    args = [a.replace("{d}", str(d)) for a in case]
    if "--out" not in args and args[0] not in ("run", "nosuchcommand"):
        args += ["--out", str(out)]
    return args


@pytest.mark.parametrize("case, code, needle", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_input_is_one_line_and_leaves_nothing(files, tmp_path, case, code, needle):
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, _args(case, files, out))
    assert res.exit_code == code, res.output
    assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output
    errors = [line for line in res.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and needle in errors[0], res.output
    left = [p.name for p in out.rglob("*") if p.name in RESULT_FILES] if out.exists() else []
    assert left == [], left


def test_a_dask_scheduler_that_does_not_answer(tmp_path, dead_scheduler):
    res = CliRunner().invoke(cli, ["repeatability", "--trials", "2", "--out", str(tmp_path / "o"),
                                   "--scheduler", dead_scheduler])
    assert res.exit_code == 1 and f"no Dask scheduler answers at {dead_scheduler}" in res.output
    assert not (tmp_path / "o" / "trials.csv").exists()


def test_an_existing_output_folder_is_refused(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "trials.csv").write_text("precious\n")
    res = CliRunner().invoke(cli, ["repeatability", "--trials", "2", "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.output
    assert (out / "trials.csv").read_text() == "precious\n"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_output_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    res = CliRunner().invoke(cli, ["repeatability", "--out", str(ro / "sub")])
    assert res.exit_code == 2 and "cannot make the folder" in res.output


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux's /proc, where nobody makes folders")
def test_a_folder_nobody_can_make_is_refused_before_any_trial(tmp_path):
    """The same refusal where even root cannot write (the test above skips as root)."""
    res = CliRunner().invoke(cli, ["repeatability", "--trials", "1", "--out", "/proc/p5-no/sub"])
    assert res.exit_code == 2 and "cannot make the folder /proc/p5-no/sub" in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_debug_shows_the_traceback(files, tmp_path):
    plain = CliRunner().invoke(cli, ["repeatability", "--plant", str(files / "unknownkey.toml"), "--out",
                                     str(tmp_path / "a")])
    assert plain.exit_code == 1 and isinstance(plain.exception, SystemExit)
    debug = CliRunner().invoke(cli, ["--debug", "repeatability", "--plant", str(files / "unknownkey.toml"),
                                     "--out", str(tmp_path / "b")])
    assert debug.exit_code == 1 and type(debug.exception).__name__ == "SpecError"


# ----------------------------------------------------------------------- faults
def test_parse_faults():
    assert faults.parse_faults("drop=0.05, burst=0.01,stall=0.002") == {"drop": 0.05, "burst": 0.01, "stall": 0.002}
    assert faults.parse_faults(None) == {} and faults.parse_faults("") == {}
    for bad in ("drop", "drop=x", "drop=-0.1", "drop=1.5", "drop=nan", "fire=0.1", "drop=0.1,drop=0.1"):
        with pytest.raises(faults.FaultSpecError):
            faults.parse_faults(bad)


def test_frame_faults_change_the_image_and_no_faults_change_nothing():
    spec = load_spec("documented")
    frames = {}
    for name, rates in [("none", {}), ("off", {"drop": 0.0}), ("drop", {"drop": 1.0}), ("burst", {"burst": 1.0}),
                        ("hide", {"hide": 1.0})]:
        with Plant(seed=4, spec=spec.with_faults(rates)) as plant:
            plant.laser_on = False
            plant.place_object(Static(92.0, 2.0))
            plant.step(0.2)
            f = plant.snap()
            frames[name] = f
    assert np.array_equal(frames["none"].grey, frames["off"].grey) and frames["none"].fault is None
    assert frames["drop"].fault == "drop" and frames["drop"].grey.max() == 0 and not frames["drop"].binary.any()
    flipped = np.mean(frames["burst"].grey != frames["none"].grey)
    assert frames["burst"].fault == "burst" and 0.03 < flipped < 0.07
    assert frames["hide"].fault == "hide" and frames["none"].binary.sum() > 300
    assert frames["hide"].binary.sum() < 60  # the disk is gone: impulse pixels only


def test_a_stalled_joint_does_not_follow_the_drive():
    from p5cli.kinematics import working_joints

    spec = load_spec("documented")
    target = working_joints(100.0, 8.0)
    moved = {}
    for name, rates in [("clean", {}), ("stall", {"stall": 1.0})]:
        with Plant(seed=1, spec=spec.with_faults(rates)) as plant:
            q0 = plant.joints()
            plant.command(target)
            plant.step(0.3)
            moved[name] = np.abs(plant.joints() - q0)
    # stall=1: a stall starts at the first tick and holds one joint for STALL_S (0.5 s) while
    # the others move as they would
    frozen = moved["stall"] < 0.05 * moved["clean"]
    assert frozen.sum() == 1
    assert np.allclose(moved["stall"][~frozen], moved["clean"][~frozen], rtol=0.05)


def test_mark_gives_touched_trials_their_fault():
    rec = {"status": "ok", "rows": [{"status": "ok", "fault": ""}, {"status": "lost", "fault": "drop"}]}
    out = faults.mark(rec, ["drop"])
    assert out["status"] == "fault:drop"
    assert [r["status"] for r in out["rows"]] == ["ok", "fault:drop"]
    out = faults.mark(rec, ["drop", "stall"])
    assert [r["status"] for r in out["rows"]] == ["fault:stall", "fault:drop"]
    assert faults.mark(rec, []) is rec


@dataclass(frozen=True)
class _KillTask:
    spec: object
    seed: int
    value: int


def _kill_task(seed):
    return _KillTask(load_spec("documented").with_faults({"kill": 0.5}), seed, seed)


def _echo(task):
    return {"status": "ok", "value": task.value}


@pytest.mark.slow
def test_a_killed_worker_is_replaced_and_its_trial_run_again(tmp_path):
    tasks = [_kill_task(s) for s in range(12)]
    doomed = [faults.kill_decided(t) for t in tasks]
    assert 0 < sum(doomed) < 12
    before = dict(runner.DEATHS)
    serial = runner.run_tasks(_echo, tasks, workers=1, journal=tmp_path / "a.jsonl")
    assert runner.DEATHS["serial"] - before["serial"] == sum(doomed)  # each doomed first attempt really died
    pooled = runner.run_tasks(_echo, tasks, workers=2, journal=tmp_path / "b.jsonl")
    assert runner.DEATHS["pool_breaks"] > before["pool_breaks"]
    assert serial == pooled
    assert [r["value"] for r in pooled] == list(range(12))  # every trial once, in order
    assert [r["status"] for r in pooled] == ["fault:kill" if k else "ok" for k in doomed]


@pytest.mark.slow
def test_a_faulty_sweep_accounts_for_every_trial_once(tmp_path):
    spec_file = tmp_path / "sweep.toml"
    spec_file.write_text('experiment = "intercept"\nmotions = ["linear-x", "circular"]\ntrials = 6\nseed = 3\n'
                         '[grid]\nhorizon = [3.0]\nestimator = ["thesis", "cv"]\n')
    out = tmp_path / "sw"
    res = CliRunner().invoke(cli, ["sweep", str(spec_file), "--out", str(out), "--workers", "2",
                                   "--faults", "drop=0.05,burst=0.05,hide=0.03,stall=0.0001,kill=0.1"])
    assert res.exit_code == 0, res.output
    statuses = []
    for cell in sorted(out.glob("cell-*")):
        t = pd.read_csv(cell / "trials.csv")
        assert len(t) == 2 * 6 and not t.duplicated(["row", "trial"]).any()  # every trial exactly once
        assert set(t.groupby("row").trial.apply(tuple)) == {tuple(range(6))}
        man = json.loads((cell / "manifest.json").read_text())
        assert sum(man["counts_by_status"].values()) == len(t)
        assert man["counts_by_status"] == t.status.value_counts().to_dict()
        s = pd.read_csv(cell / "summary.csv").set_index("row")
        for row, g in t.groupby("row"):
            ok = g[g.status == "ok"]
            assert s.at[row, "ok"] == len(ok) and s.at[row, "trials"] == len(g)
            if len(ok):  # statistics on ok trials only
                assert s.at[row, "mean_err_x"] == pytest.approx(ok.err_x.abs().mean())
        statuses += list(t.status)
    kinds = {s for s in statuses if s.startswith("fault:")}
    assert len(kinds) >= 3 and set(statuses) <= {"ok", "lost", "unreachable"} | {f"fault:{k}" for k in faults.FAULT_KINDS}


def test_the_servo_coasts_through_dropped_frames(calibration_file):
    """A dropped frame is skipped (the drive keeps its last target), not the end of the run."""
    from dataclasses import replace

    from p5cli.calibration import load_calibration
    from p5cli.protocols.servo import EXPERIMENT, ServoTask, servo_run

    spec = load_spec("documented").with_faults({"drop": 0.2})
    settings = replace(EXPERIMENT.default_settings(), duration_s=2.0)
    task = ServoTask(spec, load_calibration(calibration_file), 5, "static", settings)
    r = runner._Trial(servo_run)(task)
    assert r["status"] == "fault:drop"  # touched, so out of the statistics ...
    assert 30 < len(r["rows"]) < 60  # ... but it ran the whole 2 s, skipping the ~20% dropped frames
    assert r["rows"][-1]["err_px"] < 5.0
