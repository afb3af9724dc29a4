"""The package as a user installs it: a wheel built from the checkout, installed into a
fresh virtual environment outside it, runs the README's first run from an empty folder
(the default plant, the identified one, and the settings come from the package's own
data) and gives the README's numbers; the checkout's experiments/ holds the same files."""

import os
import subprocess
import sys
from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parents[1]


def test_experiments_folder_is_the_packaged_defaults():
    data = ROOT / "p5cli" / "data"
    tomls = sorted(p.name for p in (data / "experiments").glob("*.toml"))
    assert tomls, "no packaged settings"
    for name in tomls:
        assert (ROOT / "experiments" / name).read_bytes() == (data / "experiments" / name).read_bytes(), name
    for plant in ("plant.toml", "plant-identified.toml"):
        assert (ROOT / "experiments" / plant).read_bytes() == (data / plant).read_bytes(), plant


def _run(cmd, cwd, env=None, timeout=600):
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))}\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"
    return res


@pytest.mark.slow
def test_wheel_installs_into_a_fresh_venv_and_runs_outside_the_checkout(tmp_path):
    """No network: the wheel is built without build isolation (setuptools and wheel are
    test extras), installed with --no-deps --no-index, and the fresh venv reaches its
    dependencies through a .pth naming this environment's site-packages (whose editable
    p5 is not importable from there: its finder is not a path).  The wheel's declared
    dependencies are checked against pyproject.toml, so a plain `pip install` of it
    fetches what the package needs."""
    import sysconfig
    import tomllib
    import zipfile

    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q",
          "-w", str(dist), str(ROOT)], cwd=tmp_path)
    (wheel,) = dist.glob("p5-*.whl")
    with zipfile.ZipFile(wheel) as z:
        meta = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        requires = {line.split(":", 1)[1].split(";")[0].strip() for line in z.read(meta).decode().splitlines()
                    if line.startswith("Requires-Dist:") and "extra ==" not in line}
        names = z.namelist()
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert {r.replace(" ", "") for r in requires} == {d.replace(" ", "") for d in declared}
    assert {"p5cli/data/plant.toml", "p5cli/data/plant-identified.toml", "p5cli/data/thesis_tables.csv"} <= set(names)
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp_path)
    py = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", "-q", str(wheel)],
         cwd=tmp_path)
    site = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path).stdout.strip()
    Path(site, "test-env-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    where = _run([py, "-c", "import p5cli, sys; print(p5cli.__file__)"], cwd=work, env=env).stdout.strip()
    assert where.startswith(str(venv)), where  # the installed copy, not the checkout
    p5 = str(venv / "bin" / "p5")
    # the README's first run, as it says: a calibration, then one Table 4.2 row at a reduced count
    import pandas as pd

    from p5cli.report import FIRST_RUN, first_run, first_run_numbers

    readme = (ROOT / "README.md").read_text()
    assert first_run(ROOT / "results") in readme
    _run([p5, "calibrate"], cwd=work, env=env)
    n = FIRST_RUN["trials"]
    res = _run([p5, "run", "intercept", "--motion", FIRST_RUN["motion"], "--horizon", str(FIRST_RUN["horizon"]),
                "--trials", str(n)], cwd=work, env=env)
    assert FIRST_RUN["row"] in res.stdout
    t = pd.read_csv(work / "results" / FIRST_RUN["experiment"] / "trials.csv")
    assert len(t) == n and (t.status == "ok").all()
    want = first_run_numbers(ROOT / "results")
    for a in ("x", "y"):  # the README's numbers within three standard errors of a mean of n trials
        got = t[f"err_{a}"].abs().mean()
        assert abs(got - want[f"mean_err_{a}"]) <= 3 * want[f"se_{a}"], (a, got, want)
        assert f"{got:.3g}" in res.stdout  # and the command printed it
