"""The thesis bands (tests/thesis_bands.py) hold the quick reproduction, and they bite: a
plant that is not the reference's, a final snap 3 frames late and look images 3 frames
late each move a statistic out of its band."""

from pathlib import Path

import pandas as pd
import pytest

import thesis_bands as tb
from p5cli.plant import Plant, load_spec

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "results"


def test_the_quick_reproduction_lies_in_every_thesis_band(quick_results):
    got = tb.statistics(tb.read_trials(quick_results))
    assert set(tb.BANDS) <= set(got), set(tb.BANDS) - set(got)
    assert tb.failures(quick_results) == []
    # each band's third number is what the quick run gives on the committed code
    for name, (_, _, value) in tb.BANDS.items():
        assert got[name] == pytest.approx(value, abs=6e-5), name


def test_the_statistics_are_the_experiments_own_numbers():
    """On the committed reference the statistics that are one table cell equal that cell
    of the experiment's summary.csv (the bands check what the tables report)."""
    got = tb.statistics(tb.read_trials(REFERENCE))
    comp = pd.concat([pd.read_csv(REFERENCE / n / "comparison.csv") for n in tb.EXPERIMENTS])
    comp = comp.set_index(["row", "quantity"]).ratio
    assert got["training 4.1 average std_x / thesis"] == pytest.approx(comp[("average", "std_x")])
    assert got["4.1 average std_R / thesis"] == pytest.approx(comp[("average", "std_R")])
    assert got["training repeatability std_y / thesis"] == pytest.approx(comp[("100 trials", "std_y")])
    assert got["repeatability std_r / thesis"] == pytest.approx(comp[("100 trials", "std_r")])
    assert got["training timing robot_move_time / thesis"] == pytest.approx(comp[("1000 runs", "robot_move_time")])
    for row, q in (("linear y T=5", "mean_err_y"), ("linear x T=5", "std_y"), ("circular T=3", "mean_err_x")):
        assert got[f"training 4.2 {row}: {q} / thesis"] == pytest.approx(comp[(row, q)]), (row, q)


def test_the_bands_come_from_the_reference_by_their_rule():
    """Every band holds the reference's quick value and is drawn around a pooled statistic
    whose spread the rule measured (a band that spans everything would check nothing): the
    event-robust held-out bands are at most 0.2 of the thesis wide."""
    for name, (lo, hi, value) in tb.BANDS.items():
        assert lo <= value <= hi, name
    for name in ("4.2 linear active, event-free looks: mean |err| / thesis",
                 "4.2 linear active: median |err| / thesis mean"):
        lo, hi, _ = tb.BANDS[name]
        assert hi - lo <= 0.35, name


def _quick_table_42(root: Path, plant: str, calibration: Path) -> Path:
    """The quick reproduction's two Table 4.2 runs (10 trials a row, seed 0) on ``plant``
    in this process (so a test's change to the program applies to every trial)."""
    from p5cli.calibration import load_calibration
    from p5cli.experiment import Context
    from p5cli.protocols import EXPERIMENTS
    from p5cli.runner import RunOptions, run_experiment

    spec = load_spec(plant)
    cal = load_calibration(calibration, spec)
    for name in ("intercept-linear", "intercept-circular"):
        exp = EXPERIMENTS[name]
        settings = exp.quick_settings(exp.default_settings(spec=spec))
        (root / name).mkdir(parents=True)
        run_experiment(exp, root / name, Context(spec, 0, settings, cal, {}), RunOptions(1), plots=False)
    return root


def _late(monkeypatch, frames: int, look: bool) -> None:
    """Make every snap of the look (``look``) or every snap after it (the final one) ``frames``
    video frames late: the plant runs on before the camera reads out."""
    fps = load_spec().camera.fps
    name = "snap_clean" if look else "snap"  # the look's images are taken by snap_clean, the final one by snap
    snap = getattr(Plant, name)

    def late_snap(self, *args, **kwargs):
        self.step(frames / fps)
        return snap(self, *args, **kwargs)

    monkeypatch.setattr(Plant, name, late_snap)


@pytest.mark.slow
@pytest.mark.parametrize("change", ["none", "documented plant", "final snap 3 frames late",
                                    "look images 3 frames late"])
def test_a_change_to_the_plant_or_the_timing_fails_a_thesis_check(change, tmp_path, monkeypatch, calibration_file):
    plant, calibration = "identified", REFERENCE / "calibration" / "calibration.json"
    if change == "documented plant":
        plant, calibration = "documented", calibration_file
    elif change == "final snap 3 frames late":
        _late(monkeypatch, 3, look=False)
    elif change == "look images 3 frames late":
        _late(monkeypatch, 3, look=True)
    root = _quick_table_42(tmp_path, plant, calibration)
    failed = tb.failures(root)
    if change == "none":
        assert failed == []  # the harness alone moves nothing: the quick reproduction's Table 4.2
        return
    assert failed, f"{change}: every thesis band still holds"
    if change == "final snap 3 frames late":  # and the trial itself sees it: the snap is not at the predicted time
        t = pd.read_csv(root / "intercept-linear" / "trials.csv")
        measured = t[t.status == "ok"]
        assert len(measured) and measured.late.all()
        assert ((measured.t_final_s - measured.t3_s - measured.horizon) > 1.0 / load_spec().camera.fps).all()
