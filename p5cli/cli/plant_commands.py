"""``p5 snapshot`` and ``p5 calibrate``: what the wrist camera sees, and Appendix A's
calibration."""

from __future__ import annotations

from pathlib import Path

import click
import sys

from ..plant.spec import load_spec
from ..runner import output_folder
from .group import _check_on_table, _joints_option, _PLANT_HELP, _xy_option, cli


@cli.command()
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Folder for grey.png, binary.png, snapshot.json.")
@click.option("--joints", callback=_joints_option, metavar="TH1,...,TH5", help="Arm joint angles in degrees (default: the home pose over (90, 0) cm).")
@click.option("--object", "object_xy", callback=_xy_option, metavar="X,Y", help="Disk centre on the table, base cm (default: under the home pose).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Plant seed (noise and disturbances).")
@click.option("--settle", "settle_s", default=0.5, show_default=True, type=click.FloatRange(min=0.0, max=600.0), help="Sim seconds to hold the pose before the snap.")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False), help=_PLANT_HELP)
@click.option("--force", is_flag=True, help="Overwrite an output folder that already holds files.")
def snapshot(out, joints, object_xy, seed, settle_s, plant_file, force):
    """Write what the wrist camera sees: the zoomed grey and binary frames as PNG."""
    from ..reproduce import run_snapshot

    spec = load_spec(plant_file)
    _check_on_table(spec, object_xy)
    out_dir = output_folder(out, force)
    info = run_snapshot(out_dir, spec, seed, joints, object_xy, settle_s)
    click.echo(f"wrote {out_dir}/grey.png, binary.png, snapshot.json "
               f"({info['object_pixels']} object pixels at t = {info['t_s']:.3f} s)")


@cli.command()
@click.option("--object", "object_xy", callback=_xy_option, metavar="X,Y", help="Where the operator puts the disk, base cm (default: under home, 90,0).")
@click.option("--out", default=str(Path("results") / "calibration"), show_default=True, type=click.Path(file_okay=False), help="Folder for calibration.json and manifest.json (where the other commands look).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Experiment seed; each point's plant seed derives from it.")
@click.option("--points", default=12, show_default=True, type=click.IntRange(3, 12), help="Use the first N of the 12 ring offsets (a reduced run).")
@click.option("--settle", "settle_s", default=1.0, show_default=True, type=click.FloatRange(0.0, 60.0), help="Sim seconds to wait after each move before the snap.")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False), help=_PLANT_HELP)
@click.option("--force", is_flag=True, help="Start over even if the folder holds a calibration or partial data.")
def calibrate(object_xy, out, seed, points, settle_s, plant_file, force):
    """Calibrate camera pixels to link-5 cm with the thesis's 12-point procedure (App. A).

    Partial data is saved after every point; running the same command again after an
    interruption resumes from it.
    """
    from ..calibration import CALIBRATION_FILE, PARTIAL_FILE, clear_calibration, run_calibration

    spec = load_spec(plant_file)
    _check_on_table(spec, object_xy)
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise click.BadParameter(f"{out_dir} exists and is not a folder", param_hint="--out")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise click.BadParameter(f"cannot make the folder {out_dir}: {exc.strerror or exc}", param_hint="--out") from None
    if force:
        clear_calibration(out_dir)
    elif (out_dir / CALIBRATION_FILE).exists():
        raise click.BadParameter(f"{out_dir / CALIBRATION_FILE} exists; pass --force to calibrate again",
                                 param_hint="--out")
    resuming = (out_dir / PARTIAL_FILE).exists()
    with click.progressbar(length=points, label="calibration points", file=sys.stderr) as bar:
        fit = run_calibration(out_dir, spec, seed=seed, object_xy=object_xy, settle_s=settle_s,
                              points=points, progress=bar.update)
    a, b, x0, c, d, y0 = fit.map.coefficients
    click.echo(("resumed; " if resuming else "") + f"wrote {out_dir / CALIBRATION_FILE}")
    click.echo(f"  x5 = {_linear(a, 'X', b, 'Y', x0)}   y5 = {_linear(c, 'X', d, 'Y', y0)}  (cm, px)")
    click.echo(f"  mean-square error: x {fit.mse_cm2[0]:.5f} cm^2, y {fit.mse_cm2[1]:.5f} cm^2")


def _linear(a: float, x: str, b: float, y: str, c: float) -> str:
    """``a X + b Y + c`` with each term's own sign: "0.062 X - 0.000101 Y - 0.1101"."""
    def term(v: float, name: str, digits: int) -> str:
        return f"{'-' if v < 0 else '+'} {abs(v):.{digits}f}{' ' + name if name else ''}"

    return f"{a:.6f} {x} {term(b, y, 6)} {term(c, '', 4)}"
