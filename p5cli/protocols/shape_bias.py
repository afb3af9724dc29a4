"""Centre bias on non-symmetric objects (thesis ch. V, Fig 5.1: noise filtering and the
turtle's true centroid).

The cross-hairs take the midpoints of chords, which is the centre only for shapes
symmetric about the chords; a turned rectangle pulls them off.  The boundary (turtle)
and area (moments) centroids of a centrally symmetric shape are its centre.  A trial: a
plant seeded from (seed, shape), arm holding home, the shape still at ``object_xy_cm``,
``measurements`` frames through every method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..experiment import Context, Experiment, Outcome
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec, Shape, Static, TableScene
from ..seeding import derive_seed
from ..settings import SettingsError
from ..vision import METHODS
from .static_imaging import measure_still, rows_of

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class ShapeSettings:
    """experiments/shape-bias.toml."""

    measurements: int
    interval_s: float
    settle_s: float
    object_xy_cm: tuple[float, float]
    methods: tuple[str, ...]
    shapes: tuple[Shape, ...]

    def __post_init__(self):
        if self.measurements < 1:
            raise SettingsError(f"measurements must be at least 1, not {self.measurements}")
        if any(m not in METHODS for m in self.methods) or "moments" not in self.methods:
            raise SettingsError(f"methods must include moments (the reference) and be some of {', '.join(METHODS)}")


@dataclass(frozen=True)
class ShapeTask:
    spec: PlantSpec
    shape: Shape
    seed: int
    settings: ShapeSettings


def shape_run(task: ShapeTask) -> dict:
    s, spec = task.settings, task.spec
    rows = []
    with Plant(seed=task.seed, spec=spec, scene=TableScene(shape=task.shape)) as plant:
        plant.laser_on = False
        plant.step(s.settle_s)
        x, y = s.object_xy_cm
        plant.place_object(Static(x, y))
        # the true centre's pixel: the shape's centre (top face) through the pinhole model
        p_cam = np.linalg.solve(plant.camera_pose(), [x, y, spec.object.thickness_cm, 1.0])[:3]
        tx, ty = plant.intrinsics.project(p_cam)
        for m in measure_still(plant, s.measurements, s.interval_s, s.methods):
            m.pop("t_s")
            rows.append({"shape": task.shape.name, "seed": task.seed, **m, "true_x": float(tx), "true_y": float(ty)})
        return {"rows": rows, "sim_s": plant.now}


def summarise_shapes(trials: pd.DataFrame) -> pd.DataFrame:
    """Per shape and method: bias (mean centre minus the true pixel), its distance from the
    moments centroid, scatter; zoomed px."""
    lines = []
    for (shape, method), g in trials.groupby(["shape", "method"], sort=False):
        ok = g[g.status == "ok"]
        bx, by = float((ok.x - ok.true_x).mean()), float((ok.y - ok.true_y).mean())
        lines.append({"row": f"{shape}: {method}", "shape": shape, "method": method, "bias_x": bx, "bias_y": by,
                      "bias": math.hypot(bx, by), "std_x": float(ok.x.std(ddof=1)), "std_y": float(ok.y.std(ddof=1)),
                      "ok": len(ok), "lost": int((g.status != "ok").sum())})
    df = pd.DataFrame(lines)
    ref = df[df.method == "moments"].set_index("shape")[["bias_x", "bias_y"]]
    df["off_moments"] = [math.hypot(r.bias_x - ref.at[r.shape, "bias_x"], r.bias_y - ref.at[r.shape, "bias_y"])
                         if r.shape in ref.index else math.nan for r in df.itertuples()]
    return df


class ShapeBias(Experiment):
    name = "shape-bias"
    title = "Beyond the thesis: centre bias on non-symmetric objects (zoomed px)"
    help = ("Centre bias of every method on the disk, a turned square and a turned rectangle (thesis ch. V: the "
            "turtle's true centroid where the cross-hairs are biased).")
    settings_class = ShapeSettings
    settings_name = "shape-bias"
    count = "measurements"
    count_help = "Frames per shape (default 100)."
    quick = {"measurements": 10}
    plots = ("shapes.png",)
    units = ("zoomed px from the top-left; bias = mean centre minus the pinhole projection of the true centre; "
             "off_moments = distance from the moments centroid's mean")
    why_label = "Why it matters"

    def tasks(self, ctx: Context):
        return [ShapeTask(ctx.spec, sh, derive_seed(ctx.seed, self.name, sh.name), ctx.settings)
                for sh in ctx.settings.shapes]

    trial = staticmethod(shape_run)

    def summarise(self, ctx, records):
        trials = rows_of(records)
        return Outcome(trials, summarise_shapes(trials), sum(r["sim_s"] for r in records))

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        summary, methods = outcome.summary, ctx.settings.methods
        shapes = list(dict.fromkeys(summary["shape"]))
        fig, ax = pyplot().subplots(figsize=(7, 4))
        width = 0.8 / len(methods)
        for k, m in enumerate(methods):
            g = summary[summary.method == m].set_index("shape").reindex(shapes)
            ax.bar(np.arange(len(shapes)) + k * width, g.bias, width, label=m)
        ax.set_xticks(np.arange(len(shapes)) + 0.4 - width / 2, shapes, fontsize=8)
        ax.set(ylabel="|mean centre - true centre| (zoomed px)", title="centre bias by shape and method")
        ax.legend(fontsize=8)
        save(fig, out / "shapes.png")


EXPERIMENT = ShapeBias()
