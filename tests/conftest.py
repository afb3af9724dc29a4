import pytest

from p5cli.plant import Plant, load_spec


@pytest.fixture(scope="session")
def spec():
    return load_spec()


@pytest.fixture
def plant(spec):
    with Plant(seed=0, spec=spec) as p:
        yield p


@pytest.fixture(scope="session")
def calibration_file(tmp_path_factory, spec):
    """A full 12-point calibration of the default plant (seed 0), made once per session."""
    from p5cli.calibration import CALIBRATION_FILE, run_calibration

    out = tmp_path_factory.mktemp("calibration")
    run_calibration(out, spec, seed=0)
    return out / CALIBRATION_FILE


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    """`p5 reproduce --quick` once per session (2 workers), for the table checks."""
    from click.testing import CliRunner

    from p5cli.cli import cli

    root = tmp_path_factory.mktemp("quick") / "results"
    res = CliRunner().invoke(cli, ["reproduce", "--quick", "--out", str(root), "--workers", "2"])
    assert res.exit_code == 0, res.output
    return root
