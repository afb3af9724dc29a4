"""p5 identify: the file's checks, the loss's weights, a plant file's [settings], the
identified plant's text, and a small fit whose resume replays the uninterrupted fit."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli
from p5cli.identify import (FLOOR, identified_plant_text, load_identify, log_variance, loss_terms,
                            parameters_table, run_identify, thesis_statistics, training_runs)
from p5cli.plant.spec import DOCUMENTED_PLANT_TOML, SpecError, load_spec, reference_plant
from p5cli.protocols.intercept import LINEAR
from p5cli.runner import RunOptions

TINY = """
seed = 3
candidates = 3
batch = 2
startup = 2
best = 2
training = ["static-imaging | average | std_x", "intercept-circular | circular T=3 | mean_err_x"]
[counts]
static_measurements = 3
static_runs = ["A"]
repeatability_trials = 2
intercept_trials = 2
[heldout_counts]
static_measurements = 2
static_runs = ["A", "B"]
repeatability_trials = 2
intercept_trials = 2
[parameters]
"plant.camera.read_noise_grey" = [2.0, 20.0]
"settings.intercept.change_px" = [1, 7]
"""


def test_the_default_fit_is_the_fixed_training_set_over_admissible_ranges():
    cfg = load_identify()
    assert set(cfg.training) == {
        "static-imaging | average | std_x", "static-imaging | average | std_y",
        "repeatability | 100 trials | std_x", "repeatability | 100 trials | std_y",
        "timing | 1000 runs | robot_move_time",
        *(f"intercept-linear | linear {m} T=5 | {q}" for m in "xy"
          for q in ("mean_err_x", "mean_err_y", "std_x", "std_y")),
        "intercept-circular | circular T=3 | mean_err_x", "intercept-circular | circular T=3 | mean_err_y",
        "static-imaging | average | events_x", "static-imaging | average | events_y"}
    # the events are bounded, one-sided, by what the thesis's inactive axis implies; Table 4.1 runs at its own length
    assert {name for name, _, _ in cfg.limits} == {"static-imaging | average | events_x",
                                                    "static-imaging | average | events_y"}
    assert cfg.counts["static_measurements"] == 1000 and cfg.counts["static_runs"] == ["A", "B"]
    assert cfg.counts["static_bursts"] > 0 and cfg.replicates >= 3
    ranges = reference_plant()["ranges"]
    names = {f.name for f in cfg.parameters}
    # the drive's law and the conditions as the thesis measured them are fitted with the rest
    assert {"plant.controller.v_max_rad_s", "plant.controller.tolerance_counts", "plant.targets.linear_speed_px_s",
            "plant.targets.circle_radius_cm", "plant.targets.circle_rpm", "plant.arm.bearing_friction_frac"} <= names
    assert "plant.targets.circle_centre_xy_cm" not in names  # where the shaft stood is a condition, not an unknown
    for f in cfg.parameters:
        key = f.name.split(".")[2].split("[")[0]
        if f.name.startswith("plant."):
            assert ranges[key] == [f.lower, f.upper], f
    # the training runs: only the training rows' horizons
    runs = training_runs(cfg.training)
    assert runs["intercept-linear"]["horizons_s"] == (5.0,) and runs["intercept-circular"]["horizons_s"] == (3.0,)
    assert "timing" not in runs


@pytest.mark.parametrize("change, needle", [
    ('"plant.camera.impulse_prob" = [0.0, 0.5]', "outside its admissible range"),
    ('"plant.targets.circle_centre_xy_cm[0:1]" = [85.0, 95.0]', "experiment condition"),
    ('"plant.camera.fps" = [20.0, 40.0]', "has no admissible range"),
])
def test_a_bad_parameter_is_refused(tmp_path, change, needle):
    p = tmp_path / "i.toml"
    p.write_text(TINY + change + "\n")
    with pytest.raises(SpecError, match=needle):
        load_identify(p)


@pytest.mark.parametrize("old, new, needle", [
    ("best = 2", "best = 9", "at most candidates"),
    ('"static-imaging | average | std_x"', '"static-imaging | average | mean_q"', "not one the thesis reports"),
    ("seed = 3", "seed = 3\nbudget = 4", "unknown key"),
    ("intercept_trials = 2\n[heldout", "intercept_trials = 1\n[heldout", "whole number >= 2"),
])
def test_a_bad_file_is_refused_in_one_line(tmp_path, old, new, needle):
    p = tmp_path / "i.toml"
    assert old in TINY
    p.write_text(TINY.replace(old, new, 1))
    with pytest.raises(SpecError, match=needle):
        load_identify(p)
    res = CliRunner().invoke(cli, ["identify", "--settings", str(p), "--out", str(tmp_path / "o")])
    assert res.exit_code == 1 and needle in res.output and "Traceback" not in res.output  # a bad file, as elsewhere
    assert not (tmp_path / "o").exists()


def test_the_loss_weights_each_term_by_its_sampling_variance():
    th = thesis_statistics()
    counts = {"static_runs": ["A"], "repeatability_trials": 40, "intercept_trials": 24}
    assert log_variance("repeatability | 100 trials | std_y", counts) == pytest.approx(1 / 78 + 1 / 198)
    cv = th["intercept-linear | linear y T=5 | std_x"] / th["intercept-linear | linear y T=5 | mean_err_x"]
    assert log_variance("intercept-linear | linear y T=5 | mean_err_x", counts) == pytest.approx(cv ** 2 * (1 / 24 + 1 / 100))
    # more trials, less variance; Table 4.1's from the spread of the thesis's own runs
    assert log_variance("repeatability | 100 trials | std_y", {**counts, "repeatability_trials": 400}) < 1 / 78
    assert 0 < log_variance("static-imaging | average | std_x", counts) < 0.05
    stats = pd.Series({"repeatability | 100 trials | std_y": th["repeatability | 100 trials | std_y"],
                       "intercept-linear | linear y T=5 | mean_err_x": 0.0})
    terms = loss_terms(stats, list(stats.index) + ["static-imaging | average | std_x"], counts)
    assert terms.term[0] == 0.0  # the thesis's own value costs nothing
    assert terms.term[1] == pytest.approx(math.log(FLOOR) ** 2 / terms.log_variance[1])  # a zero is a tenth
    assert terms.term[2] == 1.0e4  # a statistic the candidate did not give


def test_a_plant_file_fixes_settings_only_where_no_settings_file_is_given(tmp_path):
    text = DOCUMENTED_PLANT_TOML.read_text() + "\n[settings.intercept]\nchange_px = 5\n"
    p = tmp_path / "plant.toml"
    p.write_text(text)
    spec = load_spec(p)
    assert spec.settings_for("intercept") == {"change_px": 5} and spec.settings_for("repeatability") == {}
    assert LINEAR.default_settings(spec=spec).change_px == 5
    assert LINEAR.default_settings(spec=load_spec("documented")).change_px == 2
    own = tmp_path / "intercept.toml"
    own.write_text((DOCUMENTED_PLANT_TOML.parent / "experiments" / "intercept.toml").read_text())
    assert LINEAR.default_settings(own, spec=spec).change_px == 2  # an explicit file wins
    for bad, needle in (("[settings.nofile]\nx = 1\n", "no settings file nofile.toml"),
                        ("[settings.intercept]\nwhatever = 1\n", "unknown key 'whatever'"),
                        ("[settings.intercept]\nchange_px = 12\n", "outside its admissible range"),
                        ("[settings.intercept]\nchange_px = \"two\"\n", "must be a number")):
        p.write_text(DOCUMENTED_PLANT_TOML.read_text() + "\n" + bad)
        with pytest.raises(SpecError, match=needle):
            load_spec(p)


def test_the_identified_plant_file_is_plant_toml_with_the_fitted_values(tmp_path):
    cfg = load_identify()
    base = load_spec("documented")
    cands = pd.DataFrame([{"candidate": 0, "loss": 1.0, **{f.name: f.value((f.lower + f.upper) / 2)
                                                           for f in cfg.parameters}}])
    params = parameters_table(cfg, cands, [0.0] * len(cfg.parameters))
    p = tmp_path / "plant-identified.toml"
    p.write_text(identified_plant_text(cfg, params, base))
    spec = load_spec(p)
    assert spec.mount.natural_hz == pytest.approx(22.5) and spec.play.gear_hz == pytest.approx([35.0] * 3 + [40.0] * 2)
    assert spec.play.backlash_rad == pytest.approx([0.002] * 5)
    change = next(f for f in cfg.parameters if f.name == "settings.intercept.change_px")
    assert spec.settings_for("intercept") == {"change_px": int(round((change.lower + change.upper) / 2))}
    assert spec.settings_for("static-imaging")["interval_s"] == pytest.approx((0.067 + 1.0) / 2)
    assert spec.arm.link_mass_kg == base.arm.link_mass_kg and spec.camera.fps == base.camera.fps
    text = p.read_text()
    assert text.count("# identified (from the training set)") == len(cfg.parameters) - 1  # backlash: one line, two slices
    # the package's identify file by its repository name, not the checkout's absolute path
    assert text.startswith("# The plant identified by `p5 identify` (experiments/identify.toml)")
    assert "natural_hz = 22.5   # identified (from the training set): was 12.0;" in text


def test_a_value_at_a_bound_says_so_with_the_range_s_reason():
    cfg = load_identify()
    values = {f.name: f.value((f.lower + f.upper) / 2) for f in cfg.parameters}
    values["settings.intercept.change_px"] = 9  # the range's top, above this plant's line (34.1 px/s: 8 at most)
    values["plant.mount.natural_hz"] = 5.2
    params = parameters_table(cfg, pd.DataFrame([{"candidate": 0, "loss": 1.0, **values}]), [0.0] * len(cfg.parameters))
    at = params.set_index("name")
    assert at.at["settings.intercept.change_px", "bound"] == "upper" and at.at["plant.mount.natural_hz", "bound"] == "lower"
    assert not at.at["plant.mount.damping_ratio", "at_bound"] and at.at["plant.mount.damping_ratio", "comment"] == ""
    assert "a floppy plate to a stiff casting" in at.at["plant.mount.natural_hz", "comment"]
    text = identified_plant_text(cfg, params, load_spec("documented"))
    assert "change_px = 8   # identified" in text  # clipped to one below the candidate's own line
    assert "each plant refuses one at or above its own line" in text
    assert "natural_hz = 5.2   # identified (from the training set): was 12.0; at its lower bound" in text


def _fit(tmp_path, name, candidates, resume=False, heldout=False):
    p = tmp_path / f"{name}.toml"
    p.write_text(TINY.replace("candidates = 3", f"candidates = {candidates}"))
    out = tmp_path / name
    run_identify(load_identify(p), out, RunOptions(1, None, resume), heldout=heldout)
    return pd.read_csv(out / "candidates.csv").drop(columns="wall_s")


@pytest.mark.slow
def test_a_resumed_fit_replays_the_uninterrupted_one(tmp_path):
    whole = _fit(tmp_path, "whole", 3)
    part = _fit(tmp_path, "part", 2)
    first = json.loads((tmp_path / "part" / "candidates" / "001" / "candidate.json").read_text())
    (tmp_path / "part.toml").write_text(TINY)  # the same file, the budget the killed fit had
    run_identify(load_identify(tmp_path / "part.toml"), tmp_path / "part", RunOptions(1, None, True), heldout=False)
    resumed = pd.read_csv(tmp_path / "part" / "candidates.csv").drop(columns="wall_s")
    pd.testing.assert_frame_equal(resumed, whole)
    pd.testing.assert_frame_equal(part, whole.iloc[:2])
    # the kept candidate was not rerun: its record is the one written before
    assert json.loads((tmp_path / "part" / "candidates" / "001" / "candidate.json").read_text()) == first
    assert whole.loss.iloc[0] == pytest.approx(resumed.loss.iloc[0])
    assert whole["settings.intercept.change_px"].iloc[0] == 2  # candidate 0 is the documented plant


def test_a_candidate_the_experiments_refuse_gets_the_worst_loss(tmp_path, monkeypatch):
    import p5cli.identify as identify

    def refuse(*args, **kwargs):
        raise SpecError("targets.linear_speed_px_s = 36 takes the disk out of the field")

    monkeypatch.setattr(identify, "run_candidate", refuse)
    p = tmp_path / "i.toml"
    p.write_text(TINY.replace("candidates = 3", "candidates = 2"))
    run_identify(load_identify(p), tmp_path / "o", RunOptions(1, None, False), heldout=False)
    cands = pd.read_csv(tmp_path / "o" / "candidates.csv")
    assert len(cands) == 2 and (cands.loss == 2 * 1.0e4).all()
    record = json.loads((tmp_path / "o" / "candidates" / "000" / "candidate.json").read_text())
    assert record["failed"].startswith("SpecError: targets.linear_speed_px_s")


@pytest.mark.slow
def test_p5_identify_writes_the_fit_and_the_predictions(tmp_path):
    p = tmp_path / "i.toml"
    text = TINY.replace("candidates = 3", "candidates = 2").replace(
        'training = ["static-imaging | average | std_x",',
        'training = ["static-imaging | average | std_x", "static-imaging | average | events_y",')
    text = text.replace("[counts]\n", "[counts]\nstatic_bursts = 2\n").replace("[heldout_counts]\n",
                                                                          "[heldout_counts]\nstatic_bursts = 2\n")
    p.write_text(text + '[limits]\n"static-imaging | average | events_y" = [0.01, "a look in a hundred"]\n')
    out, plant = tmp_path / "o", tmp_path / "plant-identified.toml"
    res = CliRunner().invoke(cli, ["identify", "--settings", str(p), "--out", str(out), "--workers", "1",
                                   "--write-plant", str(plant)])
    assert res.exit_code == 0, res.output
    for f in ("candidates.csv", "parameters.csv", "train.csv", "heldout.csv", "claims.csv", "convergence.png",
              "plant-identified.toml", "manifest.json"):
        assert (out / f).exists(), f
    assert plant.read_text() == (out / "plant-identified.toml").read_text()
    train, held = pd.read_csv(out / "train.csv"), pd.read_csv(out / "heldout.csv")
    names = lambda df: set(df.experiment + " | " + df.row + " | " + df.quantity)  # noqa: E731
    assert names(train) == set(load_identify(p).training) and not names(train) & names(held)
    assert "intercept-linear | linear y T=9 | mean_err_x" in names(held)
    assert "timing | 1000 runs | robot_move_time" in names(held)
    assert "static-imaging | 1B | std_x" in names(held)  # the per-run sigmas are held out
    assert np.allclose(train.ratio, train.simulated / train.thesis, equal_nan=True)
    limit = train[train.quantity == "events_y"].iloc[0]  # a bounded statistic: its bound as the "thesis", at most
    assert limit.thesis == 0.01 and limit.bound == "at most" and 0 <= limit.simulated <= 1
    man = json.loads((out / "manifest.json").read_text())
    assert man["identified_spec"] == load_spec(plant).as_dict()
    claims = pd.read_csv(out / "claims.csv")
    assert claims.thesis_holds.all() and len(claims) == 4
    # the identified plant's held-out run is what its file gives
    heldout_manifest = json.loads((out / "heldout" / "identified" / "intercept-linear" / "manifest.json").read_text())
    assert heldout_manifest["spec"] == load_spec(plant).as_dict()
    assert heldout_manifest["settings"]["change_px"] == load_spec(plant).settings_for("intercept")["change_px"]
    res = CliRunner().invoke(cli, ["identify", "--settings", str(p), "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.output  # results are not overwritten silently


def test_a_resumed_reproduction_keeps_only_what_the_same_plant_made(tmp_path):
    from p5cli.output import write_json_atomic
    from p5cli.runner import made_by as _made_by

    documented = load_spec("documented")
    other = documented.with_overrides({"camera": {"read_noise_grey": 9.0}})
    write_json_atomic(tmp_path / "manifest.json", {"spec": documented.as_dict()})
    assert _made_by(tmp_path, documented) and not _made_by(tmp_path, other)


def test_a_one_sided_limit_costs_nothing_below_it_and_its_binomial_excess_above():
    from p5cli.identify.loss import limit_term, looks_behind

    stat = "static-imaging | average | events_x"
    limits = ((stat, 0.01, "the thesis's inactive axis"),)
    counts = {"static_measurements": 10, "static_runs": ["A", "B"], "repeatability_trials": 2,
              "intercept_trials": 2, "static_positions": 1, "static_bursts": 20, "replicates": 3}
    assert looks_behind(stat, counts) == 1 * 2 * 20 * 3
    for sim, term in ((0.0, 0.0), (0.01, 0.0), (0.05, 0.04 ** 2 / (0.01 * 0.99 / 120))):
        t = loss_terms(pd.Series({stat: sim}), [stat], counts, limits)
        assert t.term.iloc[0] == pytest.approx(term) and t.thesis.iloc[0] == 0.01
        assert limit_term(sim, 0.01, 120) == pytest.approx(term)


@pytest.mark.slow
def test_replicates_samplers_and_fresh_seeds(tmp_path):
    """Each candidate on two seeds (common to all), its loss the mean of theirs; two samplers
    on the same budget, the documented plant evaluated once for both; the best and the
    runner-up again on two fresh seeds; a limit on the still disk's burst events trained on."""
    p = tmp_path / "i.toml"
    text = TINY.replace("candidates = 3", "candidates = 2\nreplicates = 2\nsamplers = [\"tpe\", \"random\"]\n"
                        "fresh_seeds = 2")
    text = text.replace('training = ["static-imaging | average | std_x",',
                        'training = ["static-imaging | average | std_x", "static-imaging | average | events_x",')
    text = text.replace("[counts]\n", "[counts]\nstatic_bursts = 2\nstatic_positions = 1\n")
    text += '[limits]\n"static-imaging | average | events_x" = [0.01, "about a look in a hundred"]\n'
    p.write_text(text)
    cfg = load_identify(p)
    assert cfg.replicates == 2 and cfg.samplers == ("tpe", "random") and cfg.fresh == 2
    out = tmp_path / "o"
    run_identify(cfg, out, RunOptions(1, None, False), heldout=False)
    cands = pd.read_csv(out / "candidates.csv")
    assert list(cands.sampler) == ["tpe", "tpe", "random", "random"]
    record = json.loads((out / "candidates" / "tpe" / "000" / "candidate.json").read_text())
    assert set(record["seed_losses"]) == {"loss | seed 3", "loss | seed 4"}
    assert record["loss"] == pytest.approx(np.mean(list(record["seed_losses"].values())))
    assert (out / "candidates" / "tpe" / "000" / "seed-3" / "static-imaging" / "summary.csv").exists()
    assert not (out / "candidates" / "random" / "000").exists()  # the documented plant: run once
    assert cands.loss.iloc[2] == cands.loss.iloc[0] and math.isfinite(cands.loss_sd.iloc[0])
    fresh = pd.read_csv(out / "fresh.csv")
    assert list(fresh.role) == ["best", "runner-up"] and {"fresh_seed_1003", "fresh_seed_1004"} <= set(fresh)
    assert fresh.fresh_mean.iloc[0] == pytest.approx(fresh[["fresh_seed_1003", "fresh_seed_1004"]].iloc[0].mean())
    best = cands.loc[cands.loss.idxmin()]
    assert fresh.fit_loss.iloc[0] == pytest.approx(best.loss)


def test_a_fit_is_carried_onto_a_changed_plant_without_refitting(tmp_path):
    """--rewrite-plant: the committed fit's values written into the documented plant as it
    is now; a parameter the file added since the fit keeps its documented value; the header
    says the values were carried; a parameters.csv with a parameter the file lacks is refused."""
    from p5cli.identify import carry_fit

    cfg = load_identify()
    fit = [f for f in cfg.parameters if f.name != "plant.arm.bearing_friction_frac"]  # a fit that predates it
    values = {f.name: f.value(f.lower + 0.25 * (f.upper - f.lower)) for f in fit}
    params = parameters_table(cfg.__class__(**{**cfg.__dict__, "parameters": tuple(fit)}),
                              pd.DataFrame([{"candidate": 0, "loss": 1.0, **values}]), [0.0] * len(fit))
    out = tmp_path / "identify"
    out.mkdir()
    params.to_csv(out / "parameters.csv", index=False)
    (out / "manifest.json").write_text(json.dumps({"training": list(cfg.training[:3])}))
    base = load_spec("documented")
    text = carry_fit(cfg, out, base, tmp_path / "plant.toml")
    spec = load_spec(tmp_path / "plant.toml")
    assert "# Carried: the committed fit's values" in text and "(3 in all" in text
    assert spec.mount.natural_hz == pytest.approx(values["plant.mount.natural_hz"])
    assert spec.arm.bearing_friction_frac == base.arm.bearing_friction_frac  # not in the fit: documented
    params.loc[0, "name"] = "plant.camera.fps"
    params.to_csv(out / "parameters.csv", index=False)
    with pytest.raises(ValueError, match="plant.camera.fps"):
        carry_fit(cfg, out, base)
