"""The PyBullet plant: URDF frames, the CAMAC drive, camera geometry, seeding."""

import math

import numpy as np
import pytest

from p5cli.kinematics import JOINT_LIMITS_RAD, fk, home_joints, working_joints
from p5cli.plant import GraspScene, Plant, Shape, Static, Surface, TableScene
from p5cli.plant.camera import rgb_to_grey


def _bright_centroid(grey, mask=None):
    sel = grey > 128 if mask is None else (grey > 128) & mask
    ys, xs = np.nonzero(sel)
    return np.array([xs.mean(), ys.mean()]), len(xs)


def test_link5_pose_matches_fk(plant):
    rng = np.random.default_rng(7)
    lo, hi = JOINT_LIMITS_RAD[:, 0], JOINT_LIMITS_RAD[:, 1]
    for _ in range(25):
        q = lo + (hi - lo) * rng.random(5)
        plant.set_joints(q)
        assert np.allclose(plant.drive.encoder_positions(), q, atol=1e-12)  # the encoders read q
        assert np.allclose(plant.link5_pose(), fk(plant.joints()), atol=1e-4)  # the links where the gears hold them
        assert np.abs(plant.joints() - q).max() < 0.01


def test_move_settles_within_tolerance(plant):
    q1 = working_joints(110.0, -15.0)
    res = plant.move_to(q1)
    assert res.settled and 0.2 < res.duration_s < plant.spec.controller.move_timeout_s
    # settled is decided at a CAMAC tick; the end-of-move overshoot still runs a few steps later
    err = plant.drive.target_counts - plant.drive.counts_of(plant.drive.encoder_positions())
    assert np.max(np.abs(err)) <= 2 * plant.spec.controller.tolerance_counts
    plant.step(1.0)  # the hold then keeps every encoder near its target: the coast, then corrections into the tolerance
    err = plant.drive.target_counts - plant.drive.counts_of(plant.drive.encoder_positions())
    assert np.max(np.abs(err)) <= 3 * plant.spec.controller.tolerance_counts
    # the arm really moved: link 5 is over the target within the gears' sag under gravity (~2 mm here)
    assert np.allclose(plant.link5_pose()[:2, 3], [110.0, -15.0], atol=0.3)


def _arrivals(trace, q0, q1, share=0.9):
    d = q1 - q0
    big = np.abs(d) >= 0.2 * np.max(np.abs(d))
    t = []
    for i in np.nonzero(big)[0]:
        frac = (trace[:, 1 + i] - q0[i]) / d[i]
        t.append(trace[np.argmax(frac >= share), 0])
    return np.array(t)


@pytest.mark.parametrize("goal", [(60.0, 30.0), (120.0, -40.0), (130.0, 10.0)])
def test_joints_arrive_together(plant, goal):
    q0, q1 = plant.joints(), working_joints(*goal)
    res = plant.move_to(q1, trace=True)
    assert res.settled
    arr = _arrivals(res.trace, q0, q1)
    assert len(arr) >= 2
    assert (arr.max() - arr.min()) <= 0.10 * arr.max(), arr


def test_longer_move_takes_longer(plant):
    home = home_joints(plant.spec.geometry.home_xyz_cm)
    durations = []
    for dx in (3.0, 15.0, 45.0):
        plant.set_joints(home)
        durations.append(plant.move_to(working_joints(90.0 - dx, dx / 2)).duration_s)
    assert durations[0] < durations[1] < durations[2], durations


def _mount_rate_peak(plant, seconds):
    peak = 0.0
    for _ in range(int(seconds / plant.dt)):
        plant.step(plant.dt)
        peak = max(peak, *(abs(s[1]) for s in plant._bc.getJointStates(plant.robot, plant._mount_idx)))
    return peak


QUIET = {"disturbance": {"tach_bias_std_rad_s": 0.0, "mount_drift_std_rad": 0.0,
                         "vibration_accel_std_rad_s2": 0.0, "hold_wander_std_rad": 0.0}}


def test_move_rings_the_mount(spec):
    # without the hold disturbances, whatever the mount does comes from the move itself
    plant = Plant(seed=0, spec=spec.with_overrides(QUIET))
    at_rest = _mount_rate_peak(plant, 0.3)
    plant.move_to(working_joints(70.0, 20.0))
    ringing = _mount_rate_peak(plant, 0.3)
    plant.step(3.0)
    later = _mount_rate_peak(plant, 0.3)
    # a vibration at the end of a move, decaying back to the level of a held pose
    assert ringing > 5 * later and ringing > 5 * at_rest, (at_rest, ringing, later)
    plant.close()


def test_held_pose_hunts_slowly(spec):
    # hold = "tolerance": with a tachometer offset (its range's top), a held joint creeps across the tolerance
    # band and is driven back at the ratio law's speed, overshooting by its coast: the encoder
    # error wanders, but never further outside the band than one correction's overshoot
    errs = []
    sp = spec.with_overrides({"disturbance": {"tach_bias_std_rad_s": 0.0005}})
    with Plant(seed=0, spec=sp) as plant:
        for _ in range(240):
            plant.step(0.025)
            errs.append(plant.drive.target_counts - plant.drive.counts_of(plant.drive.encoder_positions()))
    errs = np.array(errs)
    c = plant.spec.controller
    coast = c.v_max_rad_s / (2 * np.pi * c.velocity_loop_hz) * c.counts_per_rad  # counts run on after the stop
    assert np.ptp(errs, axis=0).max() >= c.tolerance_counts  # it crept out and was brought back
    assert np.abs(errs).max() <= c.tolerance_counts + 2 * coast


def test_disk_appears_where_pinhole_predicts(plant):
    plant.laser_on = False
    T_base_cam = plant.camera_pose()
    h = plant.spec.object.thickness_cm
    for xy in [(90.0, 0.0), (97.3, -6.1), (80.2, 9.7), (102.0, 11.0), (78.5, -12.0)]:
        plant.place_object(Static(*xy))
        c, n = _bright_centroid(plant.render_clean())
        p_cam = np.linalg.inv(T_base_cam) @ np.array([*xy, h, 1.0])
        assert np.linalg.norm(c - plant.intrinsics.project(p_cam[:3])) < 1.0, xy
        r_px = plant.spec.object.radius_cm * plant.intrinsics.K_zoom[0, 0] / p_cam[2]
        assert 0.8 * math.pi * r_px**2 < n < 1.3 * math.pi * r_px**2


def test_laser_spot_fixed_in_image_as_arm_translates(plant):
    plant.place_object(Static(300.0, 0.0))  # off the table, out of view
    spots = []
    for xy in [(90.0, 0.0), (70.0, 25.0), (120.0, -30.0), (100.0, 40.0)]:
        plant.set_joints(working_joints(*xy))
        c, n = _bright_centroid(plant.render_clean())
        assert n > 5
        spots.append(c)
    spots = np.array(spots)
    assert np.max(np.linalg.norm(spots - spots[0], axis=1)) < 0.5, spots
    # where the geometry says: laser offset along link-5 x at the camera's height
    las = plant.spec.laser.offset_cm
    K = plant.intrinsics.K_zoom
    z = plant.spec.geometry.home_xyz_cm[2] - plant.spec.mount.drop_cm
    assert np.allclose(spots[0], [K[0, 2] + K[0, 0] * las[0] / z, K[1, 2] + K[1, 1] * las[1] / z], atol=0.6)


def test_snap_waits_for_vertical_sync_then_reads_out(plant):
    plant.step(0.01)
    f = plant.snap()
    period = 1.0 / plant.spec.camera.sync_hz
    assert math.isclose(f.t_s / period, round(f.t_s / period), abs_tol=1e-9)
    assert 0.01 <= f.t_s < 0.01 + period
    # the frame is digitised during the following frame period
    assert math.isclose(plant.now - f.t_s, plant.spec.camera.readout_frames / plant.spec.camera.fps, abs_tol=1e-9)
    assert f.grey.shape == (240, 256) and f.binary.dtype == bool


def _frames(seed, n=3):
    with Plant(seed=seed) as p:
        p.place_object(Static(92.0, 3.0))
        out = []
        for _ in range(n):
            p.step(0.2)
            out.append(p.snap().grey.tobytes())
        return out, p.joints()


def test_same_seed_same_bytes_different_seed_different_noise():
    a, qa = _frames(3)
    b, qb = _frames(3)
    c, _ = _frames(4)
    assert a == b and np.array_equal(qa, qb)
    assert all(x != y for x, y in zip(a, c))


def test_noise_is_sparse_and_thresholded(plant):
    f = plant.snap()
    clean = plant.render_clean() > plant.spec.camera.threshold_grey
    flips = np.count_nonzero(f.binary != clean)
    expected = plant.spec.camera.impulse_prob * f.binary.size / 2  # half the impulses are black
    assert 0.3 * expected < flips < 3 * expected


def test_rgb_to_grey_weights():
    px = np.array([[[255, 255, 255, 255], [0, 0, 0, 255]]], dtype=np.uint8)
    assert np.allclose(rgb_to_grey(px), [[255.0, 0.0]])


_SCENES = {"disk": lambda: None,
           "rectangle": lambda: TableScene(shape=Shape("r", "rectangle", sides_cm=(4.0, 1.5), yaw_deg=30.0)),
           "step": lambda: TableScene(surface=Surface("s", "step", 5.0, x_cm=95.0)),
           "grasp": lambda: GraspScene()}


@pytest.mark.parametrize("name", list(_SCENES))
def test_the_render_short_cut_gives_the_full_frame(spec, name):
    """Over poses that see only the table and poses that see past its edge, laser on and
    off: the frame drawn without the floor and table (or without the floor) equals the
    full frame, pixel for pixel; and each path is taken where it can be."""
    with Plant(seed=0, spec=spec, scene=_SCENES[name]()) as plant:
        plant.place_object(Static(92.0, 2.0))
        plant.step(0.3)
        for x, y in [(90, 0), (92, 2), (76, 15), (94, 15), (103, 0), (46, 0), (40, 20), (120, -50), (135, 0)]:
            for z in (60.0,) if name != "grasp" else (60.0, 30.0):
                plant.set_joints(working_joints(x, y, z))
                for laser in (True, False):
                    plant.laser_on = laser
                    full, short = plant.render_clean(full=True), plant.render_clean()
                    diff = np.argwhere(full != short)
                    assert len(diff) == 0, f"{name} at ({x}, {y}, {z}) laser {laser}: pixels (row, col) {diff[:5].tolist()}"
        counts = plant.render_counts
    if name == "step":
        assert counts["short"] == counts["table"] == 0  # a relief sends every frame through the full path
    else:
        assert counts["short"] >= 4 and counts["short"] + counts["table"] >= 8 and counts["full"] >= 4
    if name == "disk":
        assert counts["table"] == counts["back"]  # where the disk's rim meets the table and the short frame cannot
        # decide those pixels, the table path draws them again: the disk scene takes it for no other reason


def test_the_carriers_walls_look_like_the_whole_box(spec, monkeypatch):
    """The grasp carrier is drawn as its four side faces: seen from anywhere above, with
    the puck away, its frames equal those of the whole box (the top face has the table's
    grey), pixel for pixel."""
    import pybullet as pb

    from p5cli.plant import scene

    def frames(walls: bool):
        if not walls:
            monkeypatch.setattr(scene, "_walls", lambda bc, half, rgba: bc.createVisualShape(
                pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba))
        out = []
        with Plant(seed=0, spec=spec, scene=GraspScene()) as plant:
            plant.place_object(Static(92.0, 2.0))
            plant.step(0.2)
            bc, puck = plant._bc, plant.scene.object
            for x, y, z in [(92, 2, 60), (92, 2, 25), (100, 10, 20), (80, -8, 15), (86, 12, 12), (110, 0, 40)]:
                plant.set_joints(working_joints(x, y, z))
                bc.resetBasePositionAndOrientation(puck, [0, 0, -5], [0, 0, 0, 1])
                out.append(((x, y, z), plant.render_clean(full=True)))
        monkeypatch.undo()
        return out

    for (pose, box), (_, walls) in zip(frames(False), frames(True)):
        diff = np.argwhere(box != walls)
        assert len(diff) == 0, f"carrier at {pose}: pixels (row, col) {diff[:5].tolist()}"


def test_a_continuous_hold_corrects_every_count_a_deadband_only_past_the_tolerance(spec):
    """controller.hold: "deadband" leaves the CAMAC's command at zero until a joint has
    crept out of the tolerance, then sends a correction; "continuous" (with a slow-down
    zone) acts on every count of error, so its commands are small and never wait for the
    band's edge."""
    def held(hold):
        sp = spec.with_overrides({"controller": {"hold": hold, "ramp_rad": 0.15, "v_max_rad_s": 1.0},
                                  "disturbance": {"tach_bias_std_rad_s": 0.0005}})
        with Plant(seed=4, spec=sp) as plant:
            plant.step(1.0)
            v, err = [], []
            for _ in range(4 * 120):  # 4 s of CAMAC ticks
                plant.step(plant.drive.tick_s)
                v.append(np.abs(plant.drive.v_cmd).max())
                err.append(np.abs(plant.drive.target_counts - plant.drive.counts_of(plant.drive.encoder_positions())).max())
        return np.array(v), np.array(err)

    v_dead, e_dead = held("deadband")
    v_cont, e_cont = held("continuous")
    assert (v_dead == 0).mean() > 0.5 and v_dead.max() > 0  # mostly idle, then a correction
    assert (v_cont[e_cont > 0] > 0).all()                    # every count of error is acted on
    assert v_cont.max() < v_dead.max() and e_cont.max() <= e_dead.max()


def test_an_unknown_hold_mode_is_refused(spec, tmp_path):
    from p5cli.plant.spec import DOCUMENTED_PLANT_TOML, SpecError, load_spec

    bad = tmp_path / "p.toml"
    bad.write_text(DOCUMENTED_PLANT_TOML.read_text().replace('hold = "tolerance"', 'hold = "smooth"', 1))
    with pytest.raises(SpecError, match="hold must be one of tolerance, deadband, continuous"):
        load_spec(bad)
    with pytest.raises(SpecError, match="needs ramp_rad > 0"):  # the proportional hold needs a slow-down zone
        spec.with_overrides({"controller": {"hold": "continuous", "ramp_rad": 0.0}})


def test_the_held_pose_wanders_only_when_asked_and_within_its_range(spec):
    """disturbance.hold_wander_std_rad moves a held pose while its counts stand still
    (its own random stream: at 0 nothing else changes); a value outside plant.toml's
    [ranges] is refused."""
    from p5cli.plant.spec import SpecError

    def link5_after(sp, seconds):
        with Plant(seed=2, spec=sp) as plant:
            plant.step(seconds)
            return plant.link5_pose()[:3, 3]

    smooth = {"hold": "continuous", "ramp_rad": 0.15}  # a hold that does not hunt, so only the wander moves the pose
    on = spec.with_overrides({"disturbance": {"hold_wander_std_rad": 0.002, "hold_wander_tau_s": 30.0},
                              "controller": smooth})
    off = spec.with_overrides({"controller": smooth})
    moved = np.linalg.norm(link5_after(on, 20.0) - link5_after(on, 2.0))
    still = np.linalg.norm(link5_after(off, 20.0) - link5_after(off, 2.0))
    assert moved > 0.05 and moved > 5 * still  # cm: ~2 mrad at ~1 m wanders millimetres
    with pytest.raises(SpecError, match=r"outside its admissible range \[0.0, 0.002\]"):
        spec.with_overrides({"disturbance": {"hold_wander_std_rad": 0.01}})


# ------------------------------------------------------------------ the gears' play
def _play(plant) -> np.ndarray:
    """Each link's angle minus its rotor's (the gear's play and wind-up), rad."""
    return plant.joints() - plant.drive.motor_positions()


def test_gears_hold_each_link_where_its_load_puts_it(spec):
    """With gears the encoders are on the rotors: at rest a loaded link sits past the dead
    band on its loaded side plus the teeth's wind-up tau / k, and the physics keeps it there
    (the teleport's static solution is PyBullet's equilibrium); the waist, which gravity
    does not load, sits inside its dead band."""
    with Plant(seed=3, spec=spec.with_overrides({"disturbance": {"hold_wander_std_rad": 0.0}})) as plant:
        d = plant.drive
        assert d.geared and len(d.rotor_idx) == 5
        start = _play(plant)
        h = np.array(d._gear_h)
        assert d.gear_torque(0.9 * h[0], 5.0, 0) == 0.0                       # free inside the dead band
        assert d.gear_torque(h[0] + 1e-3, 0.0, 0) == pytest.approx(-d._gear_k[0] * 1e-3)  # the mesh pulls back
        assert abs(start[0]) <= h[0]                         # the waist: no load, inside the band
        assert (np.abs(start[1:3]) > h[1:3] + 1e-4).all()    # shoulder and elbow: past it, wound up by their load
        plant.step(1.0)
        after = _play(plant)
        assert np.allclose(after[1:3], start[1:3], rtol=0.05)  # PyBullet agrees with the static solution
        assert np.abs(plant.link5_pose()[:3, 3] - plant.spec.geometry.home_xyz_cm).max() > 0.1  # the arm sags


def test_backlash_leaves_the_waist_where_the_gears_let_it(spec):
    """A waist move ends with its encoder on target but its link somewhere in the dead band.
    With free bearings the link coasts on into the band, to a different place for another
    backlash; the bearing's friction (p5cli.plant.bearing) stops it near the tooth that drove
    it, the same place for either backlash.  A rigid arm has no play."""
    quiet = {"disturbance": {"hold_wander_std_rad": 0.0}}
    ends = {}
    for frac in (0.0, spec.arm.bearing_friction_frac):
        for b in (0.0005, 0.003):
            sp = spec.with_overrides({**quiet, "play": {"backlash_rad": [b, 0.001, 0.001, 0.001, 0.001]},
                                      "arm": {"bearing_friction_frac": frac}})
            with Plant(seed=3, spec=sp) as plant:
                q = plant.drive.encoder_positions()
                q[0] += 0.05
                assert plant.move_to(q).settled
                plant.step(0.5)
                ends[frac, b] = _play(plant)[0]
                assert abs(ends[frac, b]) <= b / 2 + 2e-4  # within the band, give or take the wind-up
    free, held = 0.0, spec.arm.bearing_friction_frac
    assert abs(ends[free, 0.003] - ends[free, 0.0005]) > 2e-4
    assert abs(ends[held, 0.003] - ends[held, 0.0005]) < 5e-5
    with Plant(seed=3, spec=spec.with_overrides({**quiet, "play": {"model": "rigid"}})) as plant:
        assert not plant.drive.geared
        assert np.array_equal(plant.drive.motor_positions(), plant.joints())


def test_the_gears_numbers_are_checked(spec, tmp_path):
    from p5cli.plant.spec import SpecError

    with pytest.raises(SpecError, match=r"backlash_rad\[2\] = 0.01 is outside its admissible range"):
        spec.with_overrides({"play": {"backlash_rad": [0.001, 0.001, 0.01, 0.001, 0.001]}})
    with pytest.raises(SpecError, match="play. model must be one of gear, rigid"):
        spec.with_overrides({"play": {"model": "elastic"}})


def test_the_client_pool_never_hands_out_a_dead_client():
    """A pooled PyBullet client whose server went away is dropped, not given to the next
    plant (it once failed a later test with "Not connected to physics server")."""
    import pybullet as pb

    from p5cli.plant import Plant, clients, load_spec

    spec = load_spec("documented")
    with Plant(seed=0, spec=spec):
        pass
    dead = clients._FREE_CLIENTS[-1]
    pb.disconnect(physicsClientId=dead._client)
    with Plant(seed=0, spec=spec) as plant:
        assert plant._bc is not dead
        plant.step(0.01)


def test_a_plant_file_s_home_is_the_plant_s_home():
    """Home is defined once, in the plant file: a plant whose [geometry] home_xyz_cm moves
    starts there (the arm's joints, link 5's pose) and puts the disk under it."""
    import numpy as np

    from p5cli.plant import Plant, load_spec

    spec = load_spec("documented").with_overrides({"geometry": {"home_xyz_cm": [95.0, 3.0, 60.0]}})
    with Plant(seed=0, spec=spec) as plant:
        assert np.allclose(plant.link5_pose()[:3, 3], [95.0, 3.0, 60.0], atol=0.5)  # the geared arm sags mm
        assert np.allclose(plant.object_xy(), (95.0, 3.0), atol=1e-6)
