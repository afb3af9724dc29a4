import os

import pytest
from hypothesis import HealthCheck, settings

from p5cli.plant import Plant, load_spec

# Hypothesis profiles.  "ci" (the default: `make test`, CI, a contributor's clone) draws
# the same examples every run and times nothing, so the suite cannot turn red by chance
# or by a loaded machine; HYPOTHESIS_PROFILE=random (`make fuzz`) explores new examples.
settings.register_profile("ci", derandomize=True, deadline=None, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("random", deadline=None, max_examples=1000, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_collection_modifyitems(config, items):
    """Every test of the quick reproduction is slow and joins one xdist group, so under
    `pytest -n 2 --dist loadgroup` (`make test`) the reproduction runs once, on one worker."""
    for item in items:
        if "quick_results" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)
            item.add_marker(pytest.mark.xdist_group("quick-reproduction"))


@pytest.fixture
def dead_scheduler():
    """tcp://127.0.0.1:PORT with nothing listening: a port the OS just handed out and took
    back (a fixed port such as 9 may have a listener on some machine)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp://127.0.0.1:{port}"


@pytest.fixture(scope="session")
def spec():
    return load_spec("documented")


@pytest.fixture
def plant(spec):
    with Plant(seed=0, spec=spec) as p:
        yield p


@pytest.fixture(scope="session")
def calibration_file(tmp_path_factory, spec):
    """A full 12-point calibration of the documented plant (seed 0), made once per session: the
    unit tests check mechanisms on the documented plant (its nominal values), so a CLI call
    with this calibration passes --plant documented (the default, identified, refuses it)."""
    from p5cli.calibration import CALIBRATION_FILE, run_calibration

    out = tmp_path_factory.mktemp("calibration")
    run_calibration(out, spec, seed=0)
    return out / CALIBRATION_FILE


def reference_plant_file():
    """The plant the committed reference run (results/) ran on, by name: "identified" (the
    default) or "documented", whichever its Table 4.2 manifest holds (an assertion error if
    neither: the reference must come from a packaged plant)."""
    import json
    from pathlib import Path

    from p5cli.plant.spec import PLANTS

    root = Path(__file__).resolve().parents[1]
    run = json.loads((root / "results" / "intercept-linear" / "manifest.json").read_text())["spec"]
    names = [name for name in PLANTS if load_spec(name).as_dict() == run]
    assert names, "results/ ran on neither packaged plant"
    return names[0]


@pytest.fixture(scope="session")
def reference_calibration(tmp_path_factory):
    """(the reference run's plant by name, a 12-point calibration of that plant)."""
    from p5cli.calibration import CALIBRATION_FILE, run_calibration

    plant = reference_plant_file()
    out = tmp_path_factory.mktemp("reference-calibration")
    run_calibration(out, load_spec(plant), seed=0)
    return plant, out / CALIBRATION_FILE


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    """`p5 reproduce --quick` once per session (2 workers) on the reference run's plant, for
    the table checks."""
    from click.testing import CliRunner

    from p5cli.cli import cli

    root = tmp_path_factory.mktemp("quick") / "results"
    plant = reference_plant_file()
    res = CliRunner().invoke(cli, ["reproduce", "--quick", "--out", str(root), "--workers", "2", "--plant", plant])
    assert res.exit_code == 0, res.output
    (root.parent / "stdout.txt").write_text(res.stdout)  # for the progress checks
    (root.parent / "stderr.txt").write_text(res.stderr)
    return root
