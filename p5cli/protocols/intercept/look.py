"""How a look fits the plant: its duration, the field it must stay in, the images' spacing
and the displacements the listing's change test compares (thesis ch. IV p. 72-75)."""

from __future__ import annotations

import math
from dataclasses import replace

from ...names import Table42Row
from ...plant import PlantSpec
from ...plant.spec import SpecError
from .settings import LookSettings


def row_name(motion: str, horizon: float) -> str:
    """Table 4.2's row name of a trial's motion (``linear-y``) at ``horizon`` s: ``linear y
    T=5``, ``circular T=9`` (``p5cli.names.Table42Row``'s text)."""
    return str(Table42Row.of(motion, horizon))


def look_duration_s(spec: PlantSpec, look: LookSettings) -> float:
    """How long a look takes: the images' spacing, plus a frame of sync wait and readout
    before each."""
    return (look.images - 1) * look.interval_s + look.images * 2.0 / spec.camera.fps


def field_room_cm(spec: PlantSpec) -> float:
    """How far the disk's centre may go from home and keep the whole disk in view, cm."""
    cam = spec.camera
    return min(n / 2 / cam.px_per_cm_full for n in cam.full_size_px) - spec.object.radius_cm


def in_view_start_box_cm(spec: PlantSpec, look: LookSettings) -> float:
    """The largest start box (cm off home on each axis) from which a linear motion stays in
    view for the whole of ``look``, rounded down to a mm: a longer look must start nearer home."""
    v = spec.targets.linear_speed_px_s / spec.camera.px_per_cm_full
    return max(math.floor(10 * (field_room_cm(spec) - v * look_duration_s(spec, look))) / 10, 0.0)


def look_of(look: LookSettings, spec: PlantSpec, images: int, interval_s: float, **changes) -> LookSettings:
    """``look`` with ``images`` snaps ``interval_s`` apart (and ``changes``), its start box cut
    to what keeps a linear motion in view for the whole look: a longer look starts nearer
    home (the thesis's three images keep the Table 4.2 box, so their trials are the
    interception's)."""
    look = replace(look, images=int(images), interval_s=float(interval_s), **changes)
    return replace(look, start_box_cm=min(look.start_box_cm, in_view_start_box_cm(spec, look)))


def check_in_view(spec: PlantSpec, look: LookSettings, motions) -> None:
    """SpecError unless the disk stays inside the camera's field for the whole look (the
    images a trial takes from home), wherever the settings may start it: a linear motion
    from start_box_cm off home moving away for the look; the circle about its centre."""
    cam, geo, tg = spec.camera, spec.geometry, spec.targets
    half = [n / 2 / cam.px_per_cm_full for n in cam.full_size_px]  # the field's half-width, half-height at the table
    room = field_room_cm(spec)
    look_s = look_duration_s(spec, look)
    if any(m.startswith("linear") for m in motions):
        v = tg.linear_speed_px_s / cam.px_per_cm_full
        reach = float(look.start_box_cm) + v * look_s
        if reach > room:
            v_max = max(room - float(look.start_box_cm), 0.0) / look_s * cam.px_per_cm_full
            raise SpecError(f"targets.linear_speed_px_s = {tg.linear_speed_px_s:g} takes the disk out of the "
                            f"{2 * half[0]:g} x {2 * half[1]:g} cm field during the {look_s:.2f} s look (it may start "
                            f"{look.start_box_cm:g} cm off home): at most {v_max:.0f} px/s is allowed here")
    if "circular" in motions:
        off = math.hypot(tg.circle_centre_xy_cm[0] - geo.home_xyz_cm[0], tg.circle_centre_xy_cm[1] - geo.home_xyz_cm[1])
        if off + tg.circle_radius_cm > room:
            raise SpecError(f"targets.circle_radius_cm = {tg.circle_radius_cm:g} with the shaft {off:.1f} cm off home "
                            f"leaves the field: radius + offset must be at most {room:.1f} cm")


def snap_spacing_s(spec: PlantSpec, interval_s: float) -> float:
    """The time from one snap of a look to the next: the frame's readout, the program's
    wait, then the next field sync (17/60 s for the thesis's 0.25 s)."""
    cam = spec.camera
    fields = (interval_s + max(1, int(cam.readout_frames)) / cam.fps) * cam.sync_hz
    return math.ceil(fields - 1e-9) / cam.sync_hz


def linear_displacement_px(spec: PlantSpec, look: LookSettings) -> float:
    """How far a linear motion moves from the look's first image to its last, zoomed px
    (the unit of the listing's change test)."""
    return spec.targets.linear_speed_px_s * (look.images - 1) * snap_spacing_s(spec, look.interval_s) / spec.camera.zoom


def circular_displacement_px(spec: PlantSpec, look: LookSettings) -> float:
    """The smallest larger component, max(|dx|, |dy|), of the circle's move from the look's
    first image to its last, zoomed px: its chord 2 r sin(w t / 2) where it runs at 45
    degrees to both axes (chord / sqrt 2); the listing's change test compares both."""
    tg, cam = spec.targets, spec.camera
    r_px = tg.circle_radius_cm * cam.px_per_cm_full / cam.zoom
    t = (look.images - 1) * snap_spacing_s(spec, look.interval_s)
    return 2 * r_px * math.sin(2 * math.pi * tg.circle_rpm / 60 * t / 2) / math.sqrt(2)


def largest_change_px(spec: PlantSpec, look: LookSettings) -> int:
    """The largest change threshold the listing's test may have on ``spec``: one below the
    line's whole-pixel displacement from image 1 to image 3 (a line must never be called
    still: Table 4.2's linear rows are plainly the estimate's)."""
    return math.floor(linear_displacement_px(spec, look)) - 1


def check_change_threshold(spec: PlantSpec, look: LookSettings, motions) -> None:
    """SpecError when the listing's change test would call a moving line still: "still" is
    |DX| and |DY| both below the threshold, on INTEGER centres, so the threshold must be
    below the line's whole-pixel displacement from image 1 to image 3 (``largest_change_px``).
    The circle is not checked: its larger component moves 3-9 zoomed px over a look at the
    admissible conditions, and whether the listing called it still (its catch-up branch,
    which the thesis's circular means match) is what the threshold decides, for the fit and
    the held-out rows to judge (each row's ``catch_up`` share in summary.csv).  The program
    is one for both motions, so a circular run is held to the line's bound too (``motions``
    is kept for the callers)."""
    if look.estimator != "thesis":
        return
    d = linear_displacement_px(spec, look)
    if look.change_px > largest_change_px(spec, look):
        raise SpecError(f"change_px = {look.change_px} is not below the linear motion's {d:.2f} zoomed px from image 1 "
                        f"to image 3 (targets.linear_speed_px_s = {spec.targets.linear_speed_px_s:g}), "
                        f"{math.floor(d)} in whole pixels: the listing's change test would call the moving object "
                        f"still; use at most {largest_change_px(spec, look)}")