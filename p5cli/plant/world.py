"""The PyBullet world: the P-5 on its pedestal, its clock, drive, wrist camera and laser.

The arm moves only because PyBullet integrates its dynamics under the torques of the
drive model (``p5cli.plant.arm``); the camera sees what PyBullet's CPU renderer draws
from the bracket's pose at the instant of the snap; the laser spot is where a PyBullet
ray from the laser meets the scene.  Sim time belongs to the plant: it advances only
through ``step``, ``move_to`` and ``snap``.

World frame = the thesis's base frame 0, in metres inside PyBullet and in cm at this
class's API.  The table top is the plane z = 0 (the thesis places objects at z = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._quiet import quiet_fds

from ..kinematics import check_joint_limits, home_joints
from ..faults import FaultInjector
from .arm import CamacDrive, MoveResult
from .bearing import apply_bearing_friction
from .camera import Intrinsics, Vidicon, gl_view, rgb_to_grey
from ..lazy import lazy_module
from .spec import PlantSpec, SpecError, load_spec
from .gripper import Gripper
from .scene import TableScene, pose_matrix
from .targets import Static
from .clients import GuiError, give_client, gui_on, gui_window, take_client
from .robot import load_p5, rotor_inertias
from .urdf import ARM_JOINTS, BRACKET_NAME, FINGER_JOINTS, LINK5_NAME, MOUNT_JOINTS, ROTOR_JOINTS

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)

#: ``p5 --gui``'s switch and its error, as the CLI and the runner reach them (p5cli.plant.clients).
__all__ = ["Plant", "Frame", "GuiError", "gui_on", "gui_window", "rotor_inertias"]

M_PER_CM = 0.01
CM_PER_M = 100.0
#: The table top's grey by (table colour, lighting, image size): see ``Plant._table_grey``.
_TABLE_GREY: dict = {}
#: A fragment this close to the table's plane (relative depth) counts as meeting it.
_TIE = 2e-5


@dataclass
class Frame:
    """One camera frame as the system acquires it (zoomed, 256 x 240).

    ``grey``: uint8 grey levels after vidicon noise; ``binary``: the input-LUT output
    (True = object); ``t_s``: sim time of exposure (a vertical sync);
    ``T_base_link5``: the arm's link-5 pose at exposure, cm.
    """

    grey: np.ndarray
    binary: np.ndarray
    t_s: float
    index: int
    T_base_link5: np.ndarray
    laser_on: bool = True
    fault: str | None = None  # the injected fault that touched this frame (p5cli.faults), if any


def _quat_z_to(normal) -> list[float]:
    """Quaternion turning +z onto ``normal``."""
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    axis = np.cross([0.0, 0.0, 1.0], n)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return [0.0, 0.0, 0.0, 1.0] if n[2] > 0 else [1.0, 0.0, 0.0, 0.0]
    ang = math.atan2(s, n[2])
    axis /= s
    return [*(axis * math.sin(ang / 2)), math.cos(ang / 2)]


class Plant:
    """The simulated P-5 system.  ``Plant(seed)``; use as a context manager.

    ``seed`` fixes every random process of the plant (camera noise, disturbances): the
    same seed and the same calls give the same frames, byte for byte.  ``scene``
    describes what stands on the table (``scene.TableScene``, the default, or
    ``scene.GraspScene``, which also puts the two-finger hand on link 5: ``self.gripper``).
    ``recorder``: ``p5 record``'s, whose ``tick(plant)`` looks after each physics step
    (it never steps or draws noise, so a filmed trial is the trial).
    The plant keeps the clock, the drive, the camera and the laser.
    """

    def __init__(self, seed: int = 0, spec: PlantSpec | None = None, scene=None, recorder=None):
        self.spec = spec if spec is not None else load_spec()
        self.seed = int(seed)
        # the camera's, the drive's and the held pose's wander's streams (a SeedSequence's first children
        # do not depend on how many are spawned: a stream added later leaves the others' numbers alone)
        cam_ss, dist_ss, wander_ss = np.random.SeedSequence(self.seed).spawn(3)
        self.intrinsics = Intrinsics.from_spec(self.spec)
        self.vidicon = Vidicon(self.spec, np.random.default_rng(cam_ss))
        self._bc = take_client()
        self._closed = False
        self.recorder = recorder
        self.last_frame = None  # the last frame snapped
        phys = self.spec.physics
        self.dt = float(phys.dt_s)
        self._bc.setTimeStep(self.dt)
        self._bc.setGravity(0.0, 0.0, -float(phys.gravity_m_s2))
        self._steps = 0
        self._synced_step = -1
        self._frames = 0
        self._frame_steps = self._whole_steps(1.0 / self.spec.camera.fps, "the video frame period 1/fps")
        self._sync_steps = self._whole_steps(1.0 / self.spec.camera.sync_hz, "the vertical sync period 1/sync_hz")
        self.scene = scene if scene is not None else TableScene()
        self._pixel_rays = None
        #: frames drawn without the floor and table ("short"), without the floor ("table"), with
        #: everything ("full"); "back": short frames drawn again by the table path
        self.render_counts = {"short": 0, "table": 0, "full": 0, "back": 0}
        with quiet_fds():
            self._build_world()
        self.faults = FaultInjector(self.spec.fault_rates(), self.seed)
        self.drive = CamacDrive(self._bc, self.robot, self._arm_idx, self._mount_idx, self.spec,
                                np.random.default_rng(dist_ss), self.dt,
                                rotor_idx=self._rotor_idx,
                                faults=self.faults if self.faults.p.get("stall") else None,
                                wander_rng=np.random.default_rng(wander_ss))
        # the links' bearings, set after the drive has switched PyBullet's default motors off
        self.bearing_torques_Nm = apply_bearing_friction(self._bc, self.robot, self._arm_idx, self.spec)
        if self.gripper is not None:
            self.gripper.open()
        self.laser_on = True
        self.set_joints(home_joints(self.spec.geometry.home_xyz_cm))
        self.place_object(Static(*self.spec.geometry.home_xyz_cm[:2]))

    def _whole_steps(self, period_s: float, what: str) -> int:
        n = period_s / self.dt
        if abs(n - round(n)) > 1e-6:
            raise SpecError(f"physics.dt_s = {self.dt} must divide {what} ({period_s} s) exactly")
        return int(round(n))

    # ----------------------------------------------------------------- world
    def _build_world(self) -> None:
        """Ground, robot (a URDF generated from the DH table), objects, hand, laser spot:
        always in this order (PyBullet's body order is part of what makes frames repeat)."""
        bc, spec, scene = self._bc, self.spec, self.scene
        scene.build_ground(bc, spec)
        geared = spec.play.model == "gear"
        rotors = rotor_inertias(spec, scene.needs_hand) if geared else None
        self.robot = load_p5(bc, spec, scene.needs_hand, rotors)
        names = {bc.getJointInfo(self.robot, j)[1].decode(): j for j in range(bc.getNumJoints(self.robot))}
        self._arm_idx = [names[n] for n in ARM_JOINTS]
        self._mount_idx = [names[n] for n in MOUNT_JOINTS]
        self._rotor_idx = [names[n] for n in ROTOR_JOINTS] if geared else None
        links = {bc.getJointInfo(self.robot, j)[12].decode(): j for j in range(bc.getNumJoints(self.robot))}
        self._link5_idx = links[LINK5_NAME]
        self._bracket_idx = links[BRACKET_NAME]
        scene.build_objects(bc, spec)
        self.gripper = (Gripper(bc, self.robot, [names[n] for n in FINGER_JOINTS], spec, scene)
                        if scene.needs_hand else None)
        self._add_laser_spot()

    def _add_laser_spot(self) -> None:
        """The laser spot: a visual-only thin disk, placed where the laser ray hits."""
        bc, spec = self._bc, self.spec
        las = spec.laser
        self._spot_h = 0.0004
        self.spot = bc.createMultiBody(
            0, -1, bc.createVisualShape(pb.GEOM_CYLINDER, radius=las.spot_radius_cm * M_PER_CM,
                                        length=self._spot_h, rgbaColor=[*las.rgb, 1]),
            basePosition=[0, 0, -10])
        self._laser_offset_m = np.array([*las.offset_cm, spec.mount.drop_cm]) * M_PER_CM

    # ----------------------------------------------------------------- state
    @property
    def now(self) -> float:
        """Sim time in seconds."""
        return self._steps * self.dt

    def joints(self) -> np.ndarray:
        """The five arm joint angles, rad (PyBullet's state)."""
        return self.drive.arm_positions()

    def link5_pose(self) -> np.ndarray:
        """T_base_link5 read back from PyBullet, cm."""
        st = self._bc.getLinkState(self.robot, self._link5_idx, computeForwardKinematics=True)
        return pose_matrix(st[4], st[5], CM_PER_M)

    def bracket_pose_m(self) -> np.ndarray:
        """T_world_bracket (the camera's mount frame after the compliant tilts), metres."""
        st = self._bc.getLinkState(self.robot, self._bracket_idx, computeForwardKinematics=True)
        return pose_matrix(st[4], st[5])

    def camera_pose(self) -> np.ndarray:
        """T_base_cam of the optical frame (x, y as link 5; z down the optical axis), cm."""
        T = self.bracket_pose_m()
        T[:3, 3] = T[:3, 3] + T[:3, 2] * self.spec.mount.drop_cm * M_PER_CM
        T[:3, 3] *= CM_PER_M
        return T

    @property
    def target(self):
        """The object's motion (``targets.Static``/``Linear``/``Circular``)."""
        return self.scene.target

    def object_xy(self) -> tuple[float, float]:
        """The disk centre in base cm, now."""
        return self.target.xy_cm(self.now)

    # --------------------------------------------------------------- actions
    def set_joints(self, q) -> None:
        """Teleport the arm to ``q`` (rad) at rest and hold it there (tests and setup only)."""
        q = np.asarray(q, dtype=float).reshape(5)
        check_joint_limits(q)
        self.drive.teleport(q)

    def place_object(self, target) -> None:
        """Give the object a motion (``targets.Static``/``Linear``/``Circular``), from now
        (the scene puts its bodies at the path's start)."""
        self.scene.place(target, self.now)

    def _advance(self, n_steps: int) -> None:
        moving = self.scene.moving and not self.scene.kinematic
        for _ in range(n_steps):
            self.drive.physics_step(self._steps)
            self._steps += 1
            if moving:
                self.scene.update(self.now)
            if self.recorder is not None:  # p5 record: it looks between steps, never steps or draws noise
                self.recorder.tick(self)

    def step(self, seconds: float) -> None:
        """Advance sim time by ``seconds`` (rounded to whole physics steps), holding the arm."""
        if seconds < 0:
            raise ValueError("cannot step backwards in time")
        self._advance(int(round(seconds / self.dt)))

    def move_to(self, q, timeout_s: float | None = None, trace: bool = False) -> MoveResult:
        """A real move to ``q`` (rad) through the CAMAC drive; returns its sim duration and
        whether every joint came within the count tolerance before the timeout."""
        q = np.asarray(q, dtype=float).reshape(5)
        check_joint_limits(q)
        timeout = float(self.spec.controller.move_timeout_s if timeout_s is None else timeout_s)
        t0 = self.now
        self.drive.command(q)
        tick = self.drive.tick_steps
        rows = []
        while True:
            # advance to just past the next control tick, where settling is decided
            self._advance(tick - (self._steps % tick) if self._steps % tick else tick)
            if trace:
                rows.append((self.now - t0, *self.drive.arm_positions()))
            if self.drive.settled:
                return MoveResult(self.now - t0, True, np.array(rows) if trace else None)
            if self.now - t0 >= timeout:
                return MoveResult(self.now - t0, False, np.array(rows) if trace else None)

    def command(self, q) -> None:
        """Stream a new joint target to the drive and return at once (a servo loop's
        command; sim time passes only through ``step`` and ``snap``)."""
        q = np.asarray(q, dtype=float).reshape(5)
        check_joint_limits(q)
        self.drive.command(q)

    # ---------------------------------------------------------------- camera
    def _sync_scene(self) -> None:
        """A kinematic scene's object put where its motion has it now (once per sim
        instant), before the camera or the laser looks."""
        if self.scene.kinematic and self.scene.moving and self._synced_step != self._steps:
            self.scene.update(self.now)
            self._synced_step = self._steps

    def _place_laser_spot(self) -> None:
        self._sync_scene()
        if not self.laser_on:
            self._bc.resetBasePositionAndOrientation(self.spot, [0, 0, -10], [0, 0, 0, 1])
            return
        T = self.bracket_pose_m()
        origin = T[:3, :3] @ self._laser_offset_m + T[:3, 3]
        end = origin + T[:3, 2] * 3.0
        hit = self._bc.rayTest(origin.tolist(), end.tolist())[0]
        if hit[0] < 0:
            self._bc.resetBasePositionAndOrientation(self.spot, [0, 0, -10], [0, 0, 0, 1])
            return
        pos, normal = np.array(hit[3]), np.array(hit[4])
        self._bc.resetBasePositionAndOrientation(self.spot, (pos + normal * self._spot_h).tolist(),
                                                 _quat_z_to(normal))

    def render_clean(self, full: bool = False) -> np.ndarray:
        """The noiseless grey image (float 0-255) PyBullet renders right now, zoomed size.

        Where the table covers the whole view (``scene.covers_view``), the floor under it
        cannot be seen and is not drawn (the "table" path).  There, the renderer need not
        draw the table either (most of its fill): the "short" path leaves its pixels
        empty, and they take the grey the renderer gives the table's top, which is one
        value (a flat face of one colour under a light straight down; measured once per
        process from a full frame, and the short path is not used if it is not one value).
        Where the short frame shows a fragment at or beyond the table's plane (a face
        meeting it, whose pixel only the renderer's drawing order decides, or a body hidden
        under it), the table path draws the frame again (counted as "back").  So the frame
        is the same pixel for pixel whichever path draws it; ``full=True`` draws everything
        (the reference the tests hold the other paths to)."""
        self._place_laser_spot()
        w, h = self.intrinsics.zoom_size
        K = self.intrinsics.K_zoom
        T_base_cam = self.camera_pose()
        covered = not full and self.scene.covers_view(T_base_cam, K, (w, h))
        fill = self._table_grey() if covered else None
        if fill is not None:
            self.scene.show_ground(floor=False, table=False)
            img = self._render(T_base_cam, segmentation=True)
            mask = np.asarray(img[4]).reshape(h, w) >= 0
            drawn = np.flatnonzero(mask)
            if not np.any(self._depth_cm(img, drawn) >= self._table_depth_cm(T_base_cam, drawn) * (1.0 - _TIE)):
                grey = np.full((h, w), fill)
                if len(drawn):  # the grey of the drawn pixels' bounding box (at least 2 wide: numpy's
                    # arithmetic for a one-pixel-wide image differs in the last bit from a wider one's)
                    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
                    r0, r1 = rows[0], rows[-1] + 1
                    c0, c1 = min(cols[0], w - 2), max(cols[-1] + 1, min(cols[0], w - 2) + 2)
                    box = rgb_to_grey(self._rgba(img)[r0:r1, c0:c1])
                    sub = mask[r0:r1, c0:c1]
                    grey[r0:r1, c0:c1][sub] = box[sub]
                self.render_counts["short"] += 1
                return grey
            self.render_counts["back"] += 1
        path = "table" if covered else "full"
        self.render_counts[path] += 1
        self.scene.show_ground(floor=not covered, table=True)
        return rgb_to_grey(self._rgba(self._render(T_base_cam, segmentation=False)))

    def _rgba(self, img) -> np.ndarray:
        """The renderer's colour buffer as an (H, W, 4) uint8 image."""
        w, h = self.intrinsics.zoom_size
        return np.asarray(img[2], dtype=np.uint8).reshape(h, w, 4)

    def _depth_cm(self, img, pixels: np.ndarray) -> np.ndarray:
        """Depth along the optical axis of the drawn fragment at each of ``pixels`` (flat
        indices), cm, from the renderer's z-buffer b: z = f n / (f - (f - n) b)."""
        n, f = self.intrinsics.near_cm, self.intrinsics.far_cm
        b = np.asarray(img[3], dtype=float).reshape(-1)[pixels]
        return f * n / (f - (f - n) * b)

    def _table_depth_cm(self, T_base_cam: np.ndarray, pixels: np.ndarray) -> np.ndarray:
        """Depth along the optical axis at which each of ``pixels``' rays meets z = 0, cm."""
        if self._pixel_rays is None:
            w, h = self.intrinsics.zoom_size
            K = self.intrinsics.K_zoom
            u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
            self._pixel_rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)]).reshape(3, -1)
        down = T_base_cam[2, :3] @ self._pixel_rays[:, pixels]  # each ray's base-z per unit depth
        with np.errstate(divide="ignore"):
            return np.where(down < 0, -T_base_cam[2, 3] / down, np.inf)

    def _render(self, T_base_cam: np.ndarray, segmentation: bool):
        cam = self.spec.camera
        w, h = self.intrinsics.zoom_size
        T_world_cam_m = T_base_cam.copy()
        T_world_cam_m[:3, 3] *= M_PER_CM
        return self._bc.getCameraImage(
            w, h, viewMatrix=gl_view(T_world_cam_m), projectionMatrix=self.intrinsics.gl_projection(),
            renderer=pb.ER_TINY_RENDERER, shadow=0, lightDirection=[0.0, 0.0, 1.0],
            lightAmbientCoeff=cam.light_ambient, lightDiffuseCoeff=cam.light_diffuse,
            lightSpecularCoeff=0.0, flags=0 if segmentation else pb.ER_NO_SEGMENTATION_MASK)

    def _table_grey(self) -> float | None:
        """The grey the renderer gives the table's top here (None: not one value), from one
        full frame of the present view; cached for the process by colour and lighting."""
        cam = self.spec.camera
        key = (tuple(self.spec.table.rgb), cam.light_ambient, cam.light_diffuse, self.intrinsics.zoom_size)
        if key not in _TABLE_GREY:
            self.scene.show_ground()
            img = self._render(self.camera_pose(), segmentation=True)
            w, h = self.intrinsics.zoom_size
            table = rgb_to_grey(self._rgba(img))[np.asarray(img[4]).reshape(h, w) == self.scene.table]
            values = np.unique(table)
            _TABLE_GREY[key] = float(values[0]) if len(values) == 1 else None
        return _TABLE_GREY[key]

    def snap(self) -> Frame:
        """Acquire a zoomed frame: wait for the next vertical sync (RS-170: 60 fields/s),
        expose there, then spend the readout frame(s) digitising it (1/30 s per frame)."""
        return self._snap(None)[0]

    def snap_clean(self, given: np.ndarray | None = None) -> tuple[Frame, np.ndarray]:
        """``snap``, and the renderer's clean image it exposed (before the vidicon's noise).
        ``given``: that clean image from a run of the same seed and the same calls, used
        instead of rendering.  Such a run renders the same images (rendering changes no
        physics, and the camera's noise is still drawn for each), so an experiment that
        branches after a common look renders the look once."""
        return self._snap(given)

    def _snap(self, given: np.ndarray | None) -> tuple[Frame, np.ndarray]:
        fs = self._frame_steps
        self._advance((-self._steps) % self._sync_steps)
        t_exp = self.now
        T05 = self.link5_pose()
        drop, burst, hide = self.faults.frame_faults() if self.faults.active else (False, False, False)
        self._sync_scene()
        if given is not None:  # the same image as a run of the same seed rendered before (snap_clean)
            clean = given
        elif hide:  # something passes over the target: it is not in this image (no physics step in between)
            obj = self.scene.object
            pos, orn = self._bc.getBasePositionAndOrientation(obj)
            vel = self._bc.getBaseVelocity(obj)
            self._bc.resetBasePositionAndOrientation(obj, [pos[0], pos[1], -5.0], orn)
            clean = self.render_clean(full=True)  # under the table, which must be drawn to hide it
            self._bc.resetBasePositionAndOrientation(obj, pos, orn)
            self._bc.resetBaseVelocity(obj, *vel)
        else:
            clean = self.render_clean()
        grey = self.vidicon.expose(clean)
        if burst:
            grey = self.faults.burst(grey)
        if drop:  # the digitiser missed the frame
            grey = np.zeros_like(grey)
        fault = "drop" if drop else ("burst" if burst else ("hide" if hide else None))
        frame = Frame(grey, self.vidicon.binarise(grey), t_exp, self._frames, T05, self.laser_on, fault)
        self.last_frame = frame
        self._frames += 1
        self._advance(fs * int(self.spec.camera.readout_frames))
        return frame, clean

    # -------------------------------------------------------------- lifetime
    def close(self) -> None:
        """End the plant; its PyBullet client is emptied (``resetSimulation``) and kept for
        the next plant in this process (a fresh connection costs more than the reset)."""
        if not self._closed:
            self._closed = True
            give_client(self._bc)

    def __enter__(self) -> "Plant":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
