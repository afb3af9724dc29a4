"""`p5 record`: one trial filmed at sim time, the same trial as the run's."""

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli

ROOT = Path(__file__).resolve().parents[1]


def test_record_films_the_committed_trial(tmp_path):
    """A Table 4.2 trial of the reference run (its plant and calibration): the GIF has a
    frame every 1/fps of the trial's sim time, both panes side by side, and the rerun
    trial's row is the committed trials.csv row (only wall-clock columns may differ)."""
    from PIL import Image

    from conftest import reference_plant_file

    plant = reference_plant_file()
    out = tmp_path / "t3.gif"
    res = CliRunner().invoke(cli, ["record", "intercept-linear", "--row", "linear y T=3", "--trial", "1",
                                   "--out", str(out), "--fps", "10",
                                   "--calibration", str(ROOT / "results" / "calibration" / "calibration.json"),
                                   "--plant", plant])
    assert res.exit_code == 0, res.output
    row = pd.read_csv(tmp_path / "t3.trial.csv")
    ref = pd.read_csv(ROOT / "results" / "intercept-linear" / "trials.csv")
    ref = ref[(ref.row == "linear y T=3") & (ref.trial == 1)]
    assert len(row) == 1 and list(row.columns) == list(ref.columns)
    for c in row.columns:
        if c in ("calc_wall_s",):
            continue
        a, b = row[c].iloc[0], ref[c].iloc[0]
        assert (a == b) or (isinstance(a, float) and math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9)), c
    with Image.open(out) as im:
        frames, size = im.n_frames, im.size
    # the plant's first physics step to its last: sim_s less one step, a frame each 0.1 s from the first
    expected = math.floor(float(row.sim_s.iloc[0]) * 10) + 1
    assert abs(frames - expected) <= 1 and size == (256 + 320, 240)


@pytest.mark.parametrize("args, needle", [
    (["servo", "--out", "{d}/film.avi"], ".gif or an .mp4"),
    (["servo", "--out", "{d}/missing/film.gif"], "no folder"),
    (["servo", "--row", "tumbling", "--out", "{d}/film.gif", "--calibration", "{cal}", "--plant", "documented"],
     "its rows: static paper"),
    (["grasp", "--row", "bar", "--trial", "500", "--out", "{d}/film.gif"], "trials 0 to 74"),
    (["grasp", "--out", "{d}/film.mp4"], "imageio"),
])
def test_record_refuses_what_it_cannot_film(tmp_path, calibration_file, args, needle, monkeypatch):
    import p5cli.record as rec

    if needle == "imageio":  # what an MP4 needs, said in one line before anything is filmed
        monkeypatch.setitem(sys.modules, "imageio", None)
        monkeypatch.setitem(sys.modules, "imageio.v2", None)
        monkeypatch.setattr(rec, "film_trial", lambda *a: pytest.fail("filmed before the backend check"))
    args = [a.format(d=tmp_path, cal=calibration_file) for a in args]
    res = CliRunner().invoke(cli, ["record", *args])
    assert res.exit_code != 0 and needle in res.output and "Traceback" not in res.output, res.output


def test_a_table_4_2_film_names_its_looks_prediction_and_error():
    from p5cli.record import PANE, outside_pixel, trial_notes

    rec = {"t3_s": 2.0, "t_images_s": [1.5, 1.75, 2.0], "t_final_s": 7.0, "target_x_cm": 92.0, "target_y_cm": -15.0,
           "err_x": -2.1, "err_y": -17.0, "pred_x": 30.0, "pred_y": 206.0}
    notes = trial_notes(rec)
    assert notes(1.52) == (["look image 1"], [], [])
    lines, points, seen = notes(3.0)
    assert points == [(92.0, -15.0)] and "predicted (92.0, -15.0) cm" in lines
    assert seen == [(128.0 + 15.0, 120.0 + 103.0)]  # full-frame centred (30, 206) -> zoomed
    final = notes(6.9, True)
    assert any("final error (-2.1, -17.0) px" in line for line in final[0]) and final[2] == []
    assert trial_notes({"status": "ok"}) is None
    c, r = outside_pixel(90.0, 0.0)  # home, on the table: inside the outside pane
    assert 0 < c < PANE[0] and 0 < r < PANE[1]


def test_a_gif_keeps_sim_time_and_holds_its_last_frame():
    from p5cli.record import HOLD_LAST_MS, gif_durations_ms

    d = gif_durations_ms(30, 15.0)
    assert all(x % 10 == 0 for x in d)                       # a GIF counts hundredths of a second
    assert sum(d[:-1]) == 1930 and d[-1] == HOLD_LAST_MS     # 29 frames at 15/s: 1.933 s to the hundredth
    assert sum(gif_durations_ms(151, 15.0)[:-1]) == 10000    # 150 frames: exactly 10 s, not 9 s at 60 ms each


def test_the_film_ends_on_the_final_snap_and_names_the_looks():
    """A frame taken after the last pane on the film's grid (the final snap) still ends the
    film; the look images are named from the camera's own frame times when the record has
    none; a grasp's film names its phase and outcome."""
    from types import SimpleNamespace

    import p5cli.record as rec

    panes = []
    r = rec.Recorder(10.0)
    rec_wrist, rec_out, rec_laser = rec.wrist_pane, rec.outside_pane, rec.laser_point
    try:
        rec.wrist_pane = lambda plant, binary=True: ("wrist", plant.last_frame)
        rec.outside_pane = lambda plant: "outside"
        rec.laser_point = lambda plant: None
        for k in range(11):  # 0 .. 1.0 s on the grid, then a frame exposed at 1.02 s, read out by 1.05 s
            plant = SimpleNamespace(now=0.1 * k, last_frame=None)
            r.tick(plant)
        final = SimpleNamespace(t_s=1.02)
        for t in (1.03, 1.05):
            r.tick(SimpleNamespace(now=t, last_frame=final))
        panes = r.panes()
    finally:
        rec.wrist_pane, rec.outside_pane, rec.laser_point = rec_wrist, rec_out, rec_laser
    assert len(panes) == 12 and panes[-1][1] == ("wrist", final) and panes[-1][0] == 1.03
    assert r.frame_times == [1.02]
    notes = rec.trial_notes({"t3_s": 2.0, "images": 3, "t_final_s": 7.0, "target_x_cm": 1.0, "target_y_cm": 2.0,
                             "pred_x": 0.0, "pred_y": 0.0, "err_x": 0.0, "err_y": 0.0},
                            frame_times=[0.5, 1.5, 1.75, 2.0, 7.0])
    assert notes(1.5)[0] == ["look image 1"] and notes(2.0)[0][0] == "look image 3"
    grasp = rec.trial_notes({"phase_reached": "withdraw", "status": "ok", "time_s": 3.5,
                             "trace": [{"t_s": 0.0, "phase": "align"}, {"t_s": 1.0, "phase": "grasp"}]})
    assert grasp(0.5)[0] == ["phase: align"]
    assert grasp(2.0, True)[0] == ["phase: grasp", "outcome: ok, grasped at 3.50 s"]


def test_record_refuses_a_folder_it_cannot_write_before_filming(tmp_path, monkeypatch):
    import os

    import p5cli.cli.studies as studies
    import p5cli.record as rec

    monkeypatch.setattr(studies.os, "access", lambda path, mode: mode != os.W_OK)
    monkeypatch.setattr(rec, "film_trial", lambda *a, **k: pytest.fail("filmed before the folder check"))
    res = CliRunner().invoke(cli, ["record", "grasp", "--out", str(tmp_path / "film.gif")])
    assert res.exit_code == 2 and "not writable" in res.output and "Traceback" not in res.output


def test_calibrate_prints_each_term_with_its_own_sign():
    from p5cli.cli.plant_commands import _linear

    assert _linear(0.0625, "X", -0.000101, "Y", -0.1101) == "0.062500 X - 0.000101 Y - 0.1101"
    assert _linear(0.0625, "X", 0.0002, "Y", 3.0) == "0.062500 X + 0.000200 Y + 3.0000"


def test_the_outside_view_keeps_its_light_whatever_the_wrist_camera_s_lamp():
    """PyBullet's renderer keeps the last call's light: the outside view gives its own, so
    a dim lamp on the wrist camera (a grasp condition) does not dim the outside view."""
    from p5cli.plant import Plant, Static
    from p5cli.plant.spec import load_spec
    from p5cli.record import outside_pane

    spec = load_spec("documented")
    views = []
    for sp in (spec, spec.with_overrides({"camera": {"light_ambient": 0.3, "light_diffuse": 0.2}})):
        with Plant(spec=sp, seed=0) as plant:
            plant.place_object(Static(92.0, 3.0))
            plant.render_clean()
            views.append(outside_pane(plant)[0])
    assert np.array_equal(views[0], views[1])


def test_a_predicted_centre_beyond_the_wrist_image_stays_on_the_wrist_pane():
    """A prediction off the wrist image (a fast disk, a long T) is a dot on the wrist pane's
    edge and says so in the key; it is never drawn into the outside view beside it."""
    from p5cli.record import compose

    wrist = np.zeros((240, 256, 3), np.uint8)
    outside = np.full((240, 320, 3), 90, np.uint8)
    plain = compose(wrist, outside, 1.0, wrist_points=[(100.0, 100.0)])
    beyond = compose(wrist, outside, 1.0, wrist_points=[(297.0, 92.0)])
    assert np.array_equal(beyond[:, 256:], plain[:, 256:])  # the outside pane is untouched
    edge = beyond[85:100, 245:256]
    assert (edge[..., 1] > 200).any() and (edge[..., 0] < 50).any()  # the green dot on the right edge
    assert not np.array_equal(beyond[:, :256], plain[:, :256])
