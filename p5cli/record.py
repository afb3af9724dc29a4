"""Films of one trial (``p5 record``): the trial rerun with its own seed, filmed at sim time.

Two panes side by side, a frame every 1/fps sim seconds:

- the wrist camera: the newest zoomed frame the system took (binary, as the centre finders
  see it, or grey as the vidicon gave it), with the object's centre as its blob gives it
  (a red cross), the calibrated laser pixel the error is measured to (an orange ring), the
  sim time and a key to the marks;
- an outside view: a PyBullet camera that follows the wrist (it looks at the table under
  the wrist camera from about 0.9 m), drawn by the same renderer, the laser's spot ringed
  while the laser is on.

A Table 4.2 trial's film also names its look images as they are taken, crosses the
predicted point on the table in the outside view and on the wrist pane once it is
predicted, and gives the final error on the final snap's image: an image taken after the
film's last grid frame (the final snap, read out in the trial's last steps) ends the film,
which holds it ``HOLD_LAST_MS``.  A grasp attempt's film names its phase frame by frame and
its outcome at the end.  A GIF keeps sim time to the hundredth of a second.

The recorder only looks: it renders between physics steps and never steps the world or
draws on a random stream, so the filmed trial's record is the one its trials.csv row
holds (``p5 record`` writes it beside the film to compare).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .experiment import record_rows
from .lazy import lazy_module
from .plant._quiet import quiet_fds
from .protocols import EXPERIMENTS

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)

#: The experiments ``p5 record`` films (each ``filmable`` one of the registry).
FILMABLE = tuple(name for name, exp in EXPERIMENTS.items() if exp.filmable)
#: The outside camera follows the wrist: it looks at the table under the camera (the wrist's
#: x, y at ``OUTSIDE_LOOK_Z_CM``) from ``OUTSIDE_OFFSET_CM`` away (base frame, cm), close enough
#: that the 2.5 cm disk is several pixels wide and the fingers show; vertical field of view (deg).
OUTSIDE_OFFSET_CM = (50.0, -60.0, 50.0)
OUTSIDE_LOOK_Z_CM = 8.0
OUTSIDE_FOV_DEG = 45.0
#: Where the outside camera looks when no wrist is given (the home pose's x, y).
OUTSIDE_TARGET_CM = (90.0, 0.0, OUTSIDE_LOOK_Z_CM)
PANE = (320, 240)
#: The outside view's light: its own, given in every call (PyBullet's renderer keeps the last
#: call's coefficients, so a view that gave none drew in the wrist camera's, lamp and all).
OUTSIDE_LIGHT = {"lightDirection": [0.4, -0.6, 1.0], "lightAmbientCoeff": 0.6, "lightDiffuseCoeff": 0.35,
                 "lightSpecularCoeff": 0.05, "shadow": 0}


class RecordError(ValueError):
    """A film that cannot be made as asked (one line: what was wrong, what is allowed)."""


@dataclass
class Recorder:
    """Collects one plant's panes every ``1 / fps`` sim seconds, and notes every frame the
    camera takes (its exposure time, ``frame_times``); ``films(notes)`` composes them, with
    what the trial's record says drawn on (``notes``: see ``trial_notes``).

    A frame taken after the last pane on the film's grid (a trial's final snap, whose
    readout is the trial's last physics steps) is kept as it was first seen and ends the
    film, so the film shows the image the final error is measured on."""

    fps: float
    binary: bool = True
    laser_zoomed: tuple | None = None  # the calibrated laser pixel (zoomed col, row), ringed on the wrist pane
    raw: list = field(default_factory=list)
    frame_times: list = field(default_factory=list)
    _next: float | None = None
    _t0: float | None = None
    _seen: object = None
    _pending: tuple | None = None

    def tick(self, plant) -> None:
        now = plant.now
        if self._t0 is None:
            self._t0 = self._next = now
        fresh = plant.last_frame is not None and plant.last_frame is not self._seen
        if fresh:
            self._seen = plant.last_frame
            self.frame_times.append(float(plant.last_frame.t_s))
        if now + 1e-9 < self._next:
            if fresh:  # a new image between two panes: kept in case no pane follows it
                self._pending = (now, wrist_pane(plant, self.binary), outside_pane(plant), laser_point(plant))
            return
        self._next += 1.0 / self.fps
        self._pending = None  # this pane shows the newest image
        self.raw.append((now, wrist_pane(plant, self.binary), outside_pane(plant), laser_point(plant)))

    def panes(self) -> list:
        """The panes on the film's grid, then the newest image's when no pane followed it."""
        return self.raw + ([self._pending] if self._pending is not None else [])

    def films(self, notes=None) -> list:
        notes = notes or (lambda t, last: ([], [], []))
        panes = self.panes()
        n = len(panes)
        return [compose(w, o, t - self._t0, *notes(t, k == n - 1), laser=spot, aim=self.laser_zoomed)
                for k, (t, w, o, spot) in enumerate(panes)]


def trial_notes(record, frame_times=()):
    """What a filmed frame at plant time t (``last``: the film's last) shows of the trial's
    record: a Table 4.2 trial's look images (as they are taken: the record's times, or the
    last ``images`` of the camera's ``frame_times`` up to the third), the predicted point
    on the table (a cross in the outside view, once predicted) and in the third look image
    (a cross on the wrist pane, which shows it until the final snap), and the final error
    (at the last snap); a grasp attempt's phase (``grasp_notes``); (lines, points, wrist
    points)."""
    from .vision import centred_to_zoomed

    if isinstance(record, dict) and "phase_reached" in record:
        return grasp_notes(record)
    if not (isinstance(record, dict) and "t3_s" in record):  # a Table 4.2 trial's record
        return None
    looks = list(record.get("t_images_s") or [])
    if not looks and frame_times:
        upto = [t for t in frame_times if t <= float(record["t3_s"]) + 1e-9]
        looks = upto[-int(record.get("images", 3) or 3):]
    t3, t_final = record.get("t3_s", math.inf), record.get("t_final_s", math.inf)
    target = (record.get("target_x_cm"), record.get("target_y_cm"))
    pred = (record.get("pred_x"), record.get("pred_y"))  # full-frame centred px of the look's own image

    def notes(t, last=False):
        lines = [f"look image {k + 1}" for k, tk in enumerate(looks) if abs(t - tk) < 0.1]
        points = [target] if t >= t3 and all(v is not None and v == v for v in target) else []
        if t >= t3:
            lines.append(f"predicted ({target[0]:.1f}, {target[1]:.1f}) cm")
        if t >= t_final or last:  # the last frame is the final snap's (it may end between two film frames)
            lines.append(f"final error ({record.get('err_x', math.nan):.1f}, {record.get('err_y', math.nan):.1f}) px")
        # on the third look image, shown until the final snap, where the estimate puts the object
        seen = [pred] if t3 <= t < t_final and not last and all(v is not None and v == v for v in pred) else []
        return lines, points, [tuple(float(v) for v in centred_to_zoomed(np.asarray(p, dtype=float))) for p in seen]
    return notes


def grasp_notes(record):
    """A grasp attempt's film notes: the phase at each frame (from its trace, the frame
    loop's row per camera frame), and at the last frame how it ended."""
    trace = [(float(r["t_s"]), str(r["phase"])) for r in record.get("trace") or []]
    status = str(record.get("status", ""))
    t_grasp = record.get("time_s")

    def notes(t, last=False):
        phase = next((p for ts, p in reversed(trace) if ts <= t + 1e-9), trace[0][1] if trace else "")
        lines = [f"phase: {phase}"] if phase else []
        if last:
            lines.append(f"outcome: {status}" + (f", grasped at {t_grasp:.2f} s" if status == "ok" and t_grasp == t_grasp
                                                  else ""))
        return lines, [], []
    return notes


def laser_point(plant):
    """Where the laser's spot is (base cm), when the laser is on; None when it is off."""
    if not plant.laser_on:
        return None
    plant._place_laser_spot()  # a visual-only body put where the beam meets the world (as before a snap)
    pos = plant._bc.getBasePositionAndOrientation(plant.spot)[0]
    return None if pos[2] < -1.0 else tuple(100.0 * v for v in pos)


def wrist_pane(plant, binary: bool = True) -> np.ndarray:
    """The last zoomed frame (binary as the centre finders see it, or grey as the vidicon
    gave it; as RGB) with its blob's centre crossed; black before the first."""
    from .vision import find_blob

    w, h = plant.intrinsics.zoom_size
    frame = plant.last_frame
    if frame is None:
        return np.zeros((h, w, 3), np.uint8)
    pixels = np.where(frame.binary, 255, 0) if binary else np.clip(frame.grey, 0, 255)
    img = np.repeat(pixels.astype(np.uint8)[..., None], 3, axis=2)
    blob = find_blob(frame.binary, 20)
    if blob is not None:
        c, r = (int(round(v)) for v in blob.centroid)
        img[max(r - 6, 0):r + 7, min(max(c, 0), w - 1)] = (255, 40, 40)
        img[min(max(r, 0), h - 1), max(c - 6, 0):c + 7] = (255, 40, 40)
    return img


def outside_target(plant) -> tuple[float, float, float]:
    """Where the outside camera looks now: the table under the wrist camera (base cm)."""
    x, y = (float(v) for v in plant.camera_pose()[:2, 3])
    return x, y, OUTSIDE_LOOK_Z_CM


def outside_pane(plant) -> tuple[np.ndarray, tuple]:
    """The outside camera's RGB view of the world as it is now, following the wrist, and
    the point it looked at (for ``outside_pixel``)."""
    plant._sync_scene()  # a kinematic object put where its motion has it now
    w, h = PANE
    target = outside_target(plant)
    view, proj = _outside_matrices(target)
    scene = plant.scene
    was = scene._ground_shown  # the wrist renders leave out the floor and table when the table fills the view
    scene.show_ground(True, True)
    img = plant._bc.getCameraImage(w, h, viewMatrix=view, projectionMatrix=proj, renderer=pb.ER_TINY_RENDERER,
                                   **OUTSIDE_LIGHT)[2]
    scene.show_ground(*was)
    return np.asarray(img, dtype=np.uint8).reshape(h, w, 4)[..., :3], target


def _outside_matrices(target=OUTSIDE_TARGET_CM):
    w, h = PANE
    eye = [(t + o) / 100.0 for t, o in zip(target, OUTSIDE_OFFSET_CM)]
    view = pb.computeViewMatrix(eye, [v / 100.0 for v in target], [0.0, 0.0, 1.0])
    return view, pb.computeProjectionMatrixFOV(OUTSIDE_FOV_DEG, w / h, 0.05, 6.0)


def outside_pixel(x_cm: float, y_cm: float, z_cm: float = 0.0, target=OUTSIDE_TARGET_CM) -> tuple[float, float]:
    """Where a base-frame point falls in the outside view looking at ``target`` (col, row)."""
    view, proj = (np.asarray(m, dtype=float).reshape(4, 4).T for m in _outside_matrices(target))
    clip = proj @ view @ np.array([x_cm / 100.0, y_cm / 100.0, z_cm / 100.0, 1.0])
    ndc = clip[:3] / clip[3]
    w, h = PANE
    return (ndc[0] + 1.0) / 2.0 * w, (1.0 - ndc[1]) / 2.0 * h


def _cross(draw, c: float, r: float, half: int, width: int) -> None:
    """A green cross of ``half`` px arms at (col ``c``, row ``r``)."""
    draw.line([(c - half, r), (c + half, r)], fill=(0, 220, 0), width=width)
    draw.line([(c, r - half), (c, r + half)], fill=(0, 220, 0), width=width)


def _key(draw, height: int, aim: bool, predicted: bool, off: bool = False) -> None:
    """The wrist pane's key, bottom left: what its marks are (``off``: the predicted centre
    lies beyond the image, marked by a dot on its edge)."""
    items = [("+ blob centre", (255, 40, 40))]
    if aim:
        items.append(("o laser pixel (error = centre - it)", (255, 140, 0)))
    if predicted:
        items.append(("* predicted centre: beyond the image" if off else "+ predicted centre", (0, 220, 0)))
    for k, (text, colour) in enumerate(reversed(items)):
        draw.text((6, height - 16 - 12 * k), text, fill=colour)


def compose(wrist: np.ndarray, outside, t_s: float, lines=(), points=(), wrist_points=(),
            laser=None, aim=None) -> np.ndarray:
    """The two panes side by side, the sim time and ``lines`` on the wrist pane, ``points``
    (base cm on the table) crossed in the outside view, the laser's spot (base cm) ringed
    there when it is on, and ``aim`` (the calibrated laser pixel, zoomed col, row: where the
    error is measured to) ringed on the wrist pane, ``wrist_points`` (zoomed col, row)
    crossed in green there, and the key to the marks.  ``outside``: the outside pane and the
    point it looked at (``outside_pane``), or a bare image looking at ``OUTSIDE_TARGET_CM``."""
    from PIL import Image, ImageDraw

    outside, target = outside if isinstance(outside, tuple) else (outside, OUTSIDE_TARGET_CM)
    h = max(wrist.shape[0], outside.shape[0])
    canvas = np.zeros((h, wrist.shape[1] + outside.shape[1], 3), np.uint8)
    canvas[:wrist.shape[0], :wrist.shape[1]] = wrist
    canvas[:outside.shape[0], wrist.shape[1]:] = outside
    im = Image.fromarray(canvas)
    draw = ImageDraw.Draw(im)
    draw.text((6, 4), f"t = {t_s:5.2f} s (sim)", fill=(255, 255, 0))
    w_w, w_h = wrist.shape[1], wrist.shape[0]
    off = False
    for c, r in wrist_points:
        if 0 <= c < w_w and 0 <= r < w_h:
            _cross(draw, c, r, 5, 1)
        else:  # beyond the wrist image: a mark on its edge where it lies, never drawn into the outside pane
            off = True
            ce, re_ = min(max(c, 3), w_w - 4), min(max(r, 3), w_h - 4)
            draw.ellipse([(ce - 3, re_ - 3), (ce + 3, re_ + 3)], fill=(0, 220, 0))
    if aim is not None:
        c, r = aim
        draw.ellipse([(c - 4, r - 4), (c + 4, r + 4)], outline=(255, 140, 0), width=1)
    for k, line in enumerate(lines):
        draw.text((6, 18 + 12 * k), line, fill=(255, 255, 0))
    _key(draw, wrist.shape[0], aim is not None, bool(wrist_points), off)
    for x, y in points:
        c, r = outside_pixel(x, y, target=target)
        _cross(draw, c + wrist.shape[1], r, 6, 2)
    if laser is not None:
        c, r = outside_pixel(*laser, target=target)
        c += wrist.shape[1]
        draw.ellipse([(c - 5, r - 5), (c + 5, r + 5)], outline=(255, 40, 40), width=2)
        draw.text((c + 7, r - 6), "laser", fill=(255, 40, 40))
    return np.asarray(im)


def check_backend(path: Path) -> None:
    """RecordError (one line, naming the extra to install) when ``path``'s format cannot be
    written here: an MP4 needs imageio with an ffmpeg backend, a GIF only Pillow."""
    if Path(path).suffix.lower() != ".mp4":
        return
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise RecordError(f"{Path(path).name}: an MP4 needs imageio with an ffmpeg backend (pip install "
                          f"'imageio[ffmpeg]'); a .gif needs nothing more") from None


#: How long a GIF holds its last frame (the final snap, with the outcome written on it), ms.
HOLD_LAST_MS = 2000


def gif_durations_ms(n: int, fps: float) -> list[int]:
    """Each GIF frame's display time, ms: a GIF counts in hundredths of a second, so frame
    k lasts round(100 (k + 1) / fps) - round(100 k / fps) of them (the film keeps sim time
    to the hundredth: 15 frames a second play as 7, 7, 6, ... cs, not 6 each, 11% fast);
    the last is held ``HOLD_LAST_MS``."""
    cs = [round(100 * (k + 1) / fps) - round(100 * k / fps) for k in range(n)]
    if cs:
        cs[-1] = max(cs[-1], HOLD_LAST_MS // 10)
    return [10 * c for c in cs]


def write_film(frames: list, path: Path, fps: float) -> Path:
    """``frames`` as a GIF (Pillow; its timing in ``gif_durations_ms``) or, with imageio's
    ffmpeg backend installed, an MP4."""
    if not frames:
        raise RecordError("the trial gave no frames to film")
    path = Path(path)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for f in frames]
        tmp = path.with_name(path.name + ".partial")
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=gif_durations_ms(len(frames), fps), loop=0)
        tmp.replace(path)
        return path
    check_backend(path)
    import imageio.v2 as imageio

    writer = imageio.get_writer(str(path.with_name(path.name + ".partial")), format="FFMPEG", fps=fps)
    with writer:
        for f in frames:
            writer.append_data(f)
    path.with_name(path.name + ".partial").replace(path)
    return path


def task_key(name: str, task) -> tuple[str, int]:
    """(row, trial) of experiment ``name``'s task (``Experiment.film_key``)."""
    return EXPERIMENTS[name].film_key(task)


def choose_task(name: str, tasks: list, row: str | None, trial: int):
    """The task ``row`` (default the first task's), trial ``trial``; RecordError naming what exists.
    A Table 4.2 row's chain (``RowTask``) offers its loops: loop k is the chain's first
    k + 1 loops, run in order so the film's loop is the run's (``film_trial`` keeps only
    the last loop's frames)."""
    from .protocols.intercept import RowTask

    tasks = [RowTask(task.loops[:k + 1]) if isinstance(task, RowTask) else task
             for task in tasks for k in (range(len(task.loops)) if isinstance(task, RowTask) else (0,))]
    keys = [task_key(name, t.loops[-1] if isinstance(t, RowTask) else t) for t in tasks]
    rows = list(dict.fromkeys(k[0] for k in keys))
    row = rows[0] if row is None else row
    if row not in rows:
        raise RecordError(f"{name} has no row {row!r}; its rows: {', '.join(rows)}")
    trials = [k[1] for k in keys if k[0] == row]
    if trial not in trials:
        raise RecordError(f"{name} row {row!r} has trials 0 to {max(trials)}, not {trial}")
    return tasks[keys.index((row, trial))]


def film_trial(exp, task, fps: float, binary: bool = True):
    """Run ``exp``'s trial ``task`` with its plant filmed (the task's ``recorder``); (record,
    frames)."""
    from dataclasses import replace

    from .vision import centred_to_zoomed

    loops = getattr(task, "loops", None)  # a Table 4.2 row's chain: its loops carry the calibration
    cal = getattr(loops[-1] if loops else task, "calibration", None)
    aim = tuple(float(v) for v in centred_to_zoomed(np.asarray(cal.laser_px))) if cal is not None else None
    rec = Recorder(float(fps), binary, aim)
    record = record_rows(exp.trial(replace(task, recorder=rec)))
    if isinstance(record, list) and record and "t_start_s" in record[-1]:  # a chain: its last loop is the film
        record = record[-1]
        start = float(record["t_start_s"])
        rec.raw = [f for f in rec.raw if f[0] >= start - 1e-9]
        rec.frame_times = [t for t in rec.frame_times if t >= start - 1e-9]
        rec._t0 = rec.raw[0][0] if rec.raw else start
    return record, rec.films(trial_notes(record, rec.frame_times))


#: What ``p5 reproduce`` films into OUT/films: (experiment, row) of every experiment's ``films``
#: (one trial of each Table 4.2 motion, one grasp per target).
REFERENCE_FILMS = tuple((name, row) for name, exp in EXPERIMENTS.items() for row in exp.films)
#: What ``p5 reproduce --quick`` films: every experiment's ``quick_films`` (one Table 4.2 trial and
#: one grasp: what a film shows is the same).
QUICK_FILMS = tuple((name, row) for name, exp in EXPERIMENTS.items() for row in exp.quick_films)


def film_name(name: str, row: str) -> str:
    """A film's file name: the experiment and row, e.g. intercept-linear_linear-x-T5.gif."""
    slug = "".join(ch if ch.isalnum() else "-" for ch in row.replace("=", "")).strip("-")
    return f"{name}_{slug}.gif"


def _film_one(job: dict) -> dict:
    """One reference film (a runner task: runs in whichever worker takes it): the trial
    filmed, its GIF written, its films.csv row returned."""
    record, frames = film_trial(EXPERIMENTS[job["name"]], job["task"], job["fps"])
    f = write_film(frames, Path(job["path"]), job["fps"])
    status = record.get("status", "") if isinstance(record, dict) else record[0].get("status", "")
    return {"film": f.name, "experiment": job["name"], "row": job["row"], "trial": 0, "status": status,
            "frames": len(frames), "fps": job["fps"]}


def film_reference(folder: Path, settings_of, ctx_of, fps: float = 10.0, workers: int = 1,
                   films=REFERENCE_FILMS) -> "pd.DataFrame":
    """``films``' (experiment, row) trial 0 each into ``folder`` (binary wrist frames, GIF) and
    films.csv (film, experiment, row, trial, status, frames, sim s) and manifest.json (the
    code that made them, the wall seconds); ``settings_of(name)``
    and ``ctx_of(name, settings)`` give each experiment's settings and context as the run
    used them, so a film's trial is the run's.  The films are made on ``workers``
    processes (each film is its trial rerun: the same bytes on any worker)."""
    import time

    import pandas as pd

    from .output import write_json_atomic
    from .provenance import provenance
    from .runner import run_tasks

    t_wall = time.perf_counter()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    jobs = []
    for name, row in films:
        exp = EXPERIMENTS[name]
        task = choose_task(name, exp.tasks(ctx_of(name, settings_of(name))), row, 0)
        jobs.append({"name": name, "row": row, "task": task, "fps": fps, "path": str(folder / film_name(name, row))})
    table = pd.DataFrame(run_tasks(_film_one, jobs, workers=workers))
    table.to_csv(folder / "films.csv", index=False)
    write_json_atomic(folder / "manifest.json", {"experiment": "films", **provenance(), "films": len(table),
                                                 "fps": fps, "wall_seconds": round(time.perf_counter() - t_wall, 3),
                                                 "workers": workers})
    return table
