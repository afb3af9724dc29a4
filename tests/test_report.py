"""REPORT.md's words and blocks: numbers in text, the plant as TOML, the studies' table."""

import math
import re
import shutil
import tomllib
from pathlib import Path

import pandas as pd

from p5cli.report.format import num, toml_text

ROOT = Path(__file__).resolve().parents[1]


def test_numbers_in_running_text_never_read_one_times():
    assert [num(v) for v in (1.0, 0.93, 2.4, 13.0, 123456.0, 0.0004, 0.0, math.nan)] == \
        ["1.0", "0.93", "2.4", "13", "120000", "0.0004", "0", "n/a"]


def test_the_plant_block_is_toml_that_reads_back_to_the_plant():
    from p5cli.plant import load_spec

    for plant in ("documented", "identified"):
        data = load_spec(plant).as_dict()
        assert tomllib.loads(toml_text(data)) == data


def test_the_held_pose_sentence_names_the_largest_only_once():
    from p5cli.report.pages.static_imaging import held_sentence

    rising = pd.Series([0.5, 0.7, 0.84], index=[0.033, 1.0, 256.0])
    assert held_sentence(rising) == "0.5 zoomed px at 0.033 s, 0.84 at 256 s (its largest). "
    hump = pd.Series([0.5, 0.9, 0.6], index=[0.033, 1.0, 256.0])
    assert "0.9 at its largest (1 s)" in held_sentence(hump)


def test_a_runaway_depth_estimate_reads_diverged():
    from p5cli.protocols.servo import depth_pct

    assert depth_pct(78.6) == "78.6%" and depth_pct(1.04e5) == "diverged (> 1000%)" and depth_pct(math.nan) == ""


def test_the_report_of_the_committed_run_has_its_studies_table_and_valid_plant(tmp_path):
    """REPORT.md written from the committed run: the plant block parses as TOML and every
    study folder there has a line saying which commit made it and whether it is current."""
    from p5cli.report import write_report

    root = tmp_path / "results"
    shutil.copytree(ROOT / "results", root)
    text = write_report(root).read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    assert tomllib.loads(block)["camera"]["fps"] > 0
    table = text.split("Where the studies come from", 1)[1].split("\n\n## ", 1)[0]
    for study in ("sensitivity", "identify"):
        line = next(x for x in table.splitlines() if x.startswith(f"| {study} |"))
        assert "current" in line or "**stale**" in line
    prose = [x for x in text.splitlines() if not x.startswith("|")]  # tables keep 4 significant digits
    assert not any(re.search(r"(?<![\d.])1 times", x) or "e+0" in x for x in prose)
