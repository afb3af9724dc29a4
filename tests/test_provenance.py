"""Where a result came from: the code digest and whether a study folder is current."""

import json

from p5cli import provenance
from p5cli.plant import load_spec
from p5cli.provenance import code_digest, study_state


def test_the_digest_covers_the_code_numbers_depend_on_and_nothing_above():
    files = {p.relative_to(provenance._PACKAGE).as_posix() for p in provenance._digested_files()}
    for needed in ("plant/arm.py", "vision/__init__.py", "protocols/intercept/trial.py", "runner.py",
                   "sensitivity.py", "data/experiments/intercept.toml"):
        assert needed in files
    for words in ("plots.py", "report/__init__.py", "record.py", "reproduce.py", "cli/group.py", "data/plant.toml",
                  "data/plant-identified.toml"):
        assert words not in files
    assert len(code_digest()) == 16 and code_digest() == code_digest()


def test_the_digest_changes_with_a_digested_file(tmp_path, monkeypatch):
    a = tmp_path / "a.py"
    a.write_text("x = 1\n")
    monkeypatch.setattr(provenance, "_PACKAGE", tmp_path)
    monkeypatch.setattr(provenance, "_digested_files", lambda: [a])
    provenance.code_digest.cache_clear()
    try:
        before = code_digest()
        a.write_text("x = 2\n")
        provenance.code_digest.cache_clear()
        assert code_digest() != before
    finally:
        provenance.code_digest.cache_clear()


def _study(folder, **changes):
    folder.mkdir(parents=True, exist_ok=True)
    m = {"experiment": "s", **provenance.provenance(), "seed": 0, "wall_seconds": 12.0,
         "spec": load_spec("documented").as_dict()}
    m.update(changes)
    (folder / "manifest.json").write_text(json.dumps(m))
    return folder


def test_a_study_is_current_only_for_this_code_plant_and_seed(tmp_path):
    plant = load_spec("documented").as_dict()
    st = study_state(_study(tmp_path / "ok"), plant, seed=0)
    assert st.current and st.wall_s == 12.0 and st.made_utc
    assert study_state(_study(tmp_path / "faulty", spec={**plant, "faults": {"drop": 0.1}}), plant).current
    cases = {"old": ({"code_digest": None}, "before manifests named their code"),
             "other": ({"code_digest": "0" * 16}, "other code"),
             "plant": ({"spec": load_spec("identified").as_dict()}, "another plant"),
             "seed": ({"seed": 3}, "seed 3")}
    for name, (changes, why) in cases.items():
        st = study_state(_study(tmp_path / name, **changes), plant, seed=0)
        assert not st.current and why in st.why, name
    journal = _study(tmp_path / "unfinished")
    (journal / "trials.partial.jsonl").write_text("")
    assert "unfinished" in study_state(journal, plant).why
    assert study_state(tmp_path / "none", plant).why == "not run"


def test_every_manifest_names_its_code():
    from p5cli.output import manifest

    m = manifest("x", 0, {}, {}, 0.0, 0.0)
    assert m["code_digest"] == code_digest() and m["made_utc"].endswith("Z")
    assert list(m)[:2] == ["experiment", "version"]


def test_reproduce_keeps_a_current_study_and_reruns_a_stale_one(tmp_path):
    from p5cli.reproduce import kept_study

    spec = load_spec("identified")
    _study(tmp_path / "speed-curve", spec=spec.as_dict())
    kept = kept_study(tmp_path / "speed-curve", spec, 0)
    assert kept is not None and kept.wall_s == 12.0
    assert kept_study(tmp_path / "speed-curve", spec, 1) is None            # another seed
    assert kept_study(tmp_path / "speed-curve", load_spec("documented"), 0) is None
    _study(tmp_path / "sensitivity", spec=spec.as_dict(), code_digest="f" * 16)
    assert kept_study(tmp_path / "sensitivity", spec, None) is None         # other code


def test_make_reproduce_asks_for_every_study_and_can_rerun_them():
    from pathlib import Path

    from click.testing import CliRunner

    from p5cli.cli import cli

    assert "--rerun-studies" in CliRunner().invoke(cli, ["reproduce", "--help"]).output
    make = (Path(__file__).parents[1] / "Makefile").read_text()
    line = next(x for x in make.splitlines() if "p5 reproduce" in x)
    for flag in ("--with-sensitivity", "--with-speed-curve", "--with-grasp-sweep"):
        assert flag in line
