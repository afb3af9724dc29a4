"""Laser depth (thesis ch. V, Fig 5.2): holding a fixed height over a non-flat surface.

Depth calibration: with the working pose's camera looking straight down, the spot's
image column is u = cx + k / Z (k = f b), Z the range from the camera to the surface.
Two snaps over the flat table at two known arm heights fix k and cx.  Then along the
traverse each snap gives the surface height at the spot, h = (z_link5 - drop) - k / (u - cx),
placed at the spot's base x (the camera calibration's link-5 coordinates of the laser
pixel); the next move commands z = standoff + h interpolated at the camera's next x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..calibration import Calibration
from ..experiment import Context, Experiment, Outcome
from ..kinematics import fk, working_joints
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec, Static, Surface, TableScene
from ..seeding import derive_seed
from ..vision import METHODS, UnusableFrame, centres, zoomed_to_centred
from .static_imaging import rows_of

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class DepthSettings:
    """experiments/laser-depth.toml."""

    standoff_cm: float
    x_start_cm: float
    x_end_cm: float
    step_cm: float
    settle_s: float
    calibration_z_cm: tuple[float, float]
    spot_method: str
    surfaces: tuple[Surface, ...]

    def __post_init__(self):
        from ..settings import SettingsError

        if self.spot_method not in METHODS:
            raise SettingsError(f"spot_method must be one of {', '.join(METHODS)}, not {self.spot_method!r}")
        if not (self.step_cm > 0 and self.x_end_cm >= self.x_start_cm):
            raise SettingsError("the traverse needs step_cm > 0 and x_end_cm >= x_start_cm")


@dataclass(frozen=True)
class DepthTask:
    spec: PlantSpec
    calibration: Calibration
    surface: Surface
    seed: int
    settings: DepthSettings


def _spot_u(plant: Plant, method: str) -> float:
    try:
        found = centres(plant.snap().binary, method=method)
    except UnusableFrame:  # more objects than a frame can hold: no spot read
        return math.nan
    if len(found) != 1:
        return math.nan
    return float(zoomed_to_centred(np.array(found[0]))[0])


def depth_run(task: DepthTask) -> dict:
    spec, cal, s = task.spec, task.calibration, task.settings
    drop = float(spec.mount.drop_cm)
    rows = []
    with Plant(seed=task.seed, spec=spec, scene=TableScene(surface=task.surface)) as plant:
        plant.place_object(Static(-500.0, 0.0))  # nothing on the table but the relief
        # depth calibration over the flat start of the table
        us, inv_z = [], []
        for z in s.calibration_z_cm:
            plant.move_to(working_joints(s.x_start_cm, 0.0, z))
            plant.step(s.settle_s)
            us.append(_spot_u(plant, s.spot_method))
            inv_z.append(1.0 / (z - drop))
        k, cx = np.polyfit(inv_z, us, 1)  # u = cx + k / Z
        # the spot's base x offset from link 5, from the camera calibration of the laser pixel
        T_start = fk(working_joints(s.x_start_cm, 0.0))
        spot_dx = float(cal.table_point(cal.laser_px, T_start)[0] - T_start[0, 3])
        map_x, map_h = [], []
        x = s.x_start_cm
        while x <= s.x_end_cm + 1e-9:
            # the mapped height under the camera, and never below a reading within one step of it: a spot
            # that straddles an edge reads between the two levels, so the arm climbs on the higher one early
            h_cmd = float(np.interp(x, map_x, map_h)) if map_x else 0.0
            near = [h for mx, h in zip(map_x, map_h) if abs(mx - x) <= s.step_cm]
            h_cmd = max([h_cmd, *near])
            z_cmd = s.standoff_cm + h_cmd
            res = plant.move_to(working_joints(x, 0.0, z_cmd))
            plant.step(s.settle_s)
            z_actual = float(plant.link5_pose()[2, 3])
            u = _spot_u(plant, s.spot_method)
            ok = math.isfinite(u) and u > cx
            h_est = (z_cmd - drop) - k / (u - cx) if ok else math.nan
            if ok:
                map_x.append(x + spot_dx)
                map_h.append(h_est)
            h_cam = plant.scene.surface_height_cm(x)
            h_spot = plant.scene.surface_height_cm(x + spot_dx)
            rows.append({"surface": task.surface.name, "seed": task.seed, "x_cm": x,
                         "status": "ok" if ok else "lost", "z_cmd_cm": z_cmd, "z_link5_cm": z_actual,
                         "surface_under_camera_cm": h_cam, "standoff_cm": z_actual - h_cam,
                         "standoff_error_cm": z_actual - h_cam - s.standoff_cm, "spot_x_cm": x + spot_dx,
                         "surface_at_spot_cm": h_spot, "height_measured_cm": h_est,
                         "height_error_cm": h_est - h_spot if ok else math.nan, "spot_u_px": u,
                         "move_s": res.duration_s})
            x = round(x + s.step_cm, 6)
        return {"rows": rows, "sim_s": plant.now, "k": float(k), "cx": float(cx), "spot_dx_cm": spot_dx}


def summarise_surfaces(trials: pd.DataFrame) -> pd.DataFrame:
    lines = []
    for surf, g in trials.groupby("surface", sort=False):
        ok = g[g.status == "ok"]
        e = g.standoff_error_cm
        lines.append({"row": surf, "steps": len(g), "ok": len(ok),
                      "standoff_error_mean_cm": float(e.mean()), "standoff_error_rms_cm": float(np.sqrt(np.mean(e ** 2))),
                      "standoff_error_max_cm": float(e.abs().max()),
                      "height_error_rms_cm": float(np.sqrt(np.mean(ok.height_error_cm ** 2))),
                      "height_error_max_cm": float(ok.height_error_cm.abs().max())})
    return pd.DataFrame(lines)


class LaserDepth(Experiment):
    name = "laser-depth"
    title = "Beyond the thesis: holding a height with the laser (cm)"
    help = ("Hold a fixed height over a step and a ramp from the laser spot's image shift (thesis ch. V, Fig 5.2); "
            "height and standoff errors in cm.")
    settings_class = DepthSettings
    settings_name = "laser-depth"
    calibration = True
    plots = ("laser-depth.png",)
    units = "cm; standoff_error = link-5 height above the surface under it minus the standoff"
    why_label = "Why it matters"

    def tasks(self, ctx: Context):
        return [DepthTask(ctx.spec, ctx.calibration, sf, derive_seed(ctx.seed, self.name, sf.name), ctx.settings)
                for sf in ctx.settings.surfaces]

    trial = staticmethod(depth_run)

    def summarise(self, ctx, records):
        trials = rows_of(records)
        return Outcome(trials, summarise_surfaces(trials), sum(r["sim_s"] for r in records),
                       manifest={"depth_calibration": [{k: r[k] for k in ("k", "cx", "spot_dx_cm")} for r in records]})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        trials = outcome.trials
        surfaces = list(dict.fromkeys(trials.surface))
        fig, axes = pyplot().subplots(1, len(surfaces), figsize=(5.5 * len(surfaces), 4), squeeze=False)
        for ax, surf in zip(axes[0], surfaces):
            g = trials[trials.surface == surf]
            ax.plot(g.x_cm, g.surface_under_camera_cm, "k-", label="surface under the camera")
            ax.plot(g.spot_x_cm, g.height_measured_cm, "o", ms=3, label="height from the laser spot")
            ax.plot(g.x_cm, g.z_link5_cm - ctx.settings.standoff_cm, "-", label="link 5 minus the standoff")
            ax.set(title=surf, xlabel="base x (cm)", ylabel="height (cm)")
            ax.legend(fontsize=8)
        save(fig, out / "laser-depth.png")


EXPERIMENT = LaserDepth()
