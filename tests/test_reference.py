"""The thesis's numbers are carried as data, unchanged."""

import csv
from pathlib import Path

import pytest

from p5cli.reference import thesis_tables, thesis_value

SHARED = Path(__file__).resolve().parents[2] / "shared" / "reference" / "thesis_tables.csv"


def test_tables_present_with_contract_names():
    df = thesis_tables()
    assert set(df.table) >= {"4.1", "4.2", "repeatability", "timing"}
    rows42 = set(df[df.table == "4.2"].row)
    assert {"linear y T=3", "linear x T=9", "circular T=5"} <= rows42
    assert len(df[df.table == "4.2"]) == 12 * 4
    assert thesis_value("timing", "1000 runs", "robot_move_time") > 0


def test_copy_matches_shared_reference_when_available():
    if not SHARED.exists():
        pytest.skip("the shared reference is outside this clone; only the project's copy is here")
    with open(SHARED) as fh:
        shared = list(csv.reader(fh))
    packaged = Path(__file__).resolve().parents[1] / "p5cli" / "data" / "thesis_tables.csv"
    with open(packaged) as fh:
        assert list(csv.reader(fh)) == shared
