"""The package as a user installs it: a wheel built from the checkout, installed into a
fresh virtual environment outside it, runs a short calibration and a short Table 4.2
run from a folder that is not the checkout (the default plant and settings come from
the package's own data), and the checkout's experiments/ holds the same files."""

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
    assert (ROOT / "experiments" / "plant.toml").read_bytes() == (data / "plant.toml").read_bytes()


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
    assert "p5cli/data/plant.toml" in names and "p5cli/data/thesis_tables.csv" in names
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
    _run([p5, "calibrate", "--points", "4", "--out", "cal"], cwd=work, env=env)
    res = _run([p5, "intercept-circular", "--horizon", "3", "--trials", "2", "--calibration",
                "cal/calibration.json", "--out", "run"], cwd=work, env=env)
    assert "circular T=3" in res.stdout
    assert (work / "run" / "trials.csv").read_text().count("\n") == 3  # a header and two trials
