"""The PyBullet world: the P-5 on its pedestal, the black table, the white disk, the laser.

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
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from ._quiet import quiet_fds

with quiet_fds():
    import pybullet as pb
    from pybullet_utils.bullet_client import BulletClient

from ..kinematics import check_joint_limits, home_joints
from ..faults import FaultInjector
from .arm import CamacDrive, MoveResult
from .camera import Intrinsics, Vidicon, gl_view, rgb_to_grey
from .spec import PlantSpec, SpecError, load_spec
from .targets import Static
from .urdf import ARM_JOINTS, BRACKET_NAME, FINGER_JOINTS, LINK5_NAME, MOUNT_JOINTS, write_p5_urdf

M_PER_CM = 0.01
CM_PER_M = 100.0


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


def _pose_matrix(pos, quat, scale: float = 1.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
    T[:3, 3] = np.asarray(pos) * scale
    return T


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
    same seed and the same calls give the same frames, byte for byte.
    """

    def __init__(self, seed: int = 0, spec: PlantSpec | None = None, d5_cm: float = 0.0, shape: dict | None = None,
                 surface: dict | None = None, gripper: bool = False):
        self.spec = spec if spec is not None else load_spec()
        self.seed = int(seed)
        cam_ss, dist_ss = np.random.SeedSequence(self.seed).spawn(2)
        self.intrinsics = Intrinsics.from_spec(self.spec)
        self.vidicon = Vidicon(self.spec, np.random.default_rng(cam_ss))
        with quiet_fds():
            self._bc = BulletClient(connection_mode=pb.DIRECT)
        self._closed = False
        phys = self.spec.physics
        self.dt = float(phys.dt_s)
        self._bc.setTimeStep(self.dt)
        self._bc.setGravity(0.0, 0.0, -float(phys.gravity_m_s2))
        self._steps = 0
        self._frames = 0
        self._frame_steps = self._whole_steps(1.0 / self.spec.camera.fps, "the video frame period 1/fps")
        self._sync_steps = self._whole_steps(1.0 / self.spec.camera.sync_hz, "the vertical sync period 1/sync_hz")
        self._shape = dict(shape) if shape else {"kind": "disk"}
        self._surface = dict(surface) if surface else None
        self.gripper = bool(gripper)
        with quiet_fds():
            self._build_world(d5_cm)
        self.faults = FaultInjector(self.spec.fault_rates(), self.seed)
        self.drive = CamacDrive(self._bc, self.robot, self._arm_idx, self._mount_idx, self.spec,
                                np.random.default_rng(dist_ss), self.dt, n_extra_dofs=len(self._finger_idx),
                                faults=self.faults if self.faults.p.get("stall") else None)
        if self.gripper:
            self.open_gripper()
        self.target = Static(*self.spec.geometry.home_xyz_cm[:2])
        self.laser_on = True
        self.set_joints(home_joints())
        self.place_object(self.target)

    def _whole_steps(self, period_s: float, what: str) -> int:
        n = period_s / self.dt
        if abs(n - round(n)) > 1e-6:
            raise SpecError(f"physics.dt_s = {self.dt} must divide {what} ({period_s} s) exactly")
        return int(round(n))

    # ----------------------------------------------------------------- world
    def _build_world(self, d5_cm: float) -> None:
        bc, spec = self._bc, self.spec
        geo = spec.geometry
        floor_z = geo.floor_z_cm * M_PER_CM
        plane = bc.createCollisionShape(pb.GEOM_PLANE)
        plane_vis = -1
        bc.createMultiBody(0, plane, plane_vis, basePosition=[0, 0, floor_z])
        # the table: a black box whose top is the plane z = 0
        sx, sy = (v * M_PER_CM / 2 for v in geo.table_size_cm)
        half = [sx, sy, -floor_z / 2]
        tcx, tcy = (v * M_PER_CM for v in geo.table_centre_xy_cm)
        self.table = bc.createMultiBody(
            0, bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half),
            bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[*spec.table.rgb, 1]),
            basePosition=[tcx, tcy, floor_z / 2])
        if self._surface is not None:
            self._add_surface(self._surface)
        # the robot, from a URDF generated from the DH table
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="p5_")
        os.close(fd)
        try:
            write_p5_urdf(spec, path, d5_cm, self.gripper)
            self.robot = bc.loadURDF(path, [0, 0, 0], useFixedBase=True,
                                     flags=pb.URDF_USE_INERTIA_FROM_FILE)
        finally:
            os.unlink(path)
        names = {bc.getJointInfo(self.robot, j)[1].decode(): j for j in range(bc.getNumJoints(self.robot))}
        self._arm_idx = [names[n] for n in ARM_JOINTS]
        self._mount_idx = [names[n] for n in MOUNT_JOINTS]
        links = {bc.getJointInfo(self.robot, j)[12].decode(): j for j in range(bc.getNumJoints(self.robot))}
        self._link5_idx = links[LINK5_NAME]
        self._bracket_idx = links[BRACKET_NAME]
        self._finger_idx = [names[n] for n in FINGER_JOINTS] if self.gripper else []
        if self.gripper:
            self._build_grasp_object()
            return
        # the white object (kinematic: moved by the target motion, massless to the solver): the
        # thesis's disk, or for the ch. V shape experiments a square (side_cm) or rectangle
        # (sides_cm) turned by yaw_deg
        obj = spec.object
        th = obj.thickness_cm * M_PER_CM
        self._obj_half_h = th / 2
        self._obj_quat = [0.0, 0.0, 0.0, 1.0]
        kind = self._shape.get("kind", "disk")
        if kind == "disk":
            r = obj.radius_cm * M_PER_CM
            col = bc.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=th)
            vis = bc.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=th, rgbaColor=[*obj.rgb, 1])
        elif kind in ("square", "rectangle"):
            w, h = (self._shape["side_cm"],) * 2 if kind == "square" else self._shape["sides_cm"]
            half = [w * M_PER_CM / 2, h * M_PER_CM / 2, th / 2]
            col = bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
            vis = bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[*obj.rgb, 1])
            self._obj_quat = list(pb.getQuaternionFromEuler([0.0, 0.0, math.radians(self._shape.get("yaw_deg", 0.0))]))
        else:
            raise ValueError(f"unknown object shape {kind!r}; choose disk, square or rectangle")
        self.object = bc.createMultiBody(0, col, vis, basePosition=[0, 0, th / 2], baseOrientation=self._obj_quat)
        self._add_laser_spot()

    def _build_grasp_object(self) -> None:
        """The grasp world's object (issue 7): the white disk as a dynamic puck of
        ``gripper.object_height_cm`` with dark dots on its top (texture for the SSD
        tracker), resting on a black carrier plate that a stiff drive (a fixed constraint of
        ``carrier_max_force_N``) moves along the target path: the carriage of the linear
        motion, or a patch of the turntable of the circular one.  Lifted, the puck leaves it."""
        bc, spec = self._bc, self.spec
        g, obj = spec.gripper, spec.object
        r = obj.radius_cm * M_PER_CM
        h = g.object_height_cm * M_PER_CM
        ct = g.carrier_thickness_cm * M_PER_CM
        half_c = [g.carrier_side_cm * M_PER_CM / 2] * 2 + [ct / 2]
        self._carrier_top = ct
        self.carrier = bc.createMultiBody(
            float(g.carrier_mass_kg), bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half_c),
            bc.createVisualShape(pb.GEOM_BOX, halfExtents=half_c, rgbaColor=[*spec.table.rgb, 1]),
            basePosition=[0, 0, ct / 2 + 0.0005])
        bc.changeDynamics(self.carrier, -1, lateralFriction=float(g.object_friction))
        self._carrier_cid = bc.createConstraint(self.carrier, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                                [0, 0, ct / 2 + 0.0005])
        self._carrier_z = ct / 2 + 0.0005
        # the dots: thin cylinders standing on the top face (the tiny renderer draws no boxes in a shape array)
        d = g.texture_dot_diameter_cm * M_PER_CM / 2
        dots = [tuple(v * M_PER_CM for v in xy) for xy in g.texture_dots_cm]
        vis = bc.createVisualShapeArray(
            shapeTypes=[pb.GEOM_CYLINDER] * (1 + len(dots)), radii=[r] + [d] * len(dots),
            lengths=[h] + [0.0006] * len(dots),
            rgbaColors=[[*obj.rgb, 1]] + [[*g.texture_rgb, 1]] * len(dots),
            visualFramePositions=[[0, 0, 0]] + [[x, y, h / 2 + 0.0002] for x, y in dots])
        col = bc.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=h)
        self._obj_half_h = h / 2
        self._obj_quat = [0.0, 0.0, 0.0, 1.0]
        self.object = bc.createMultiBody(float(g.object_mass_kg), col, vis, basePosition=[0, 0, ct + h / 2])
        bc.changeDynamics(self.object, -1, lateralFriction=float(g.object_friction))
        for j in self._finger_idx:
            bc.changeDynamics(self.robot, j, lateralFriction=float(g.finger_friction))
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

    # --------------------------------------------------------------- gripper
    def _require_gripper(self) -> None:
        if not self.gripper:
            raise RuntimeError("this plant has no gripper: build it with Plant(..., gripper=True)")

    def open_gripper(self) -> None:
        """Drive both fingers out to their open stops."""
        self._require_gripper()
        g = self.spec.gripper
        self._bc.setJointMotorControlArray(self.robot, self._finger_idx, pb.VELOCITY_CONTROL,
                                           targetVelocities=[-g.close_speed_cm_s * M_PER_CM] * 2,
                                           forces=[float(g.grip_force_N)] * 2)

    def close_gripper(self) -> None:
        """Drive both fingers in at ``close_speed_cm_s`` with the motor's force limit: they
        stop where they touch and squeeze with ``grip_force_N`` (closing on contact)."""
        self._require_gripper()
        g = self.spec.gripper
        self._bc.setJointMotorControlArray(self.robot, self._finger_idx, pb.VELOCITY_CONTROL,
                                           targetVelocities=[g.close_speed_cm_s * M_PER_CM] * 2,
                                           forces=[float(g.grip_force_N)] * 2)

    def finger_travel_cm(self) -> tuple[float, float]:
        """How far each finger has closed from its open stop, cm (``open_half_gap_cm`` = shut)."""
        self._require_gripper()
        return tuple(s[0] * CM_PER_M for s in self._bc.getJointStates(self.robot, self._finger_idx))

    def finger_contacts(self) -> tuple[set, set]:
        """Per finger, what it touches: a set of "object", "carrier", "table" or "other"."""
        self._require_gripper()
        names = {self.object: "object", self.carrier: "carrier", self.table: "table"}
        out = []
        for j in self._finger_idx:
            hits = self._bc.getContactPoints(bodyA=self.robot, linkIndexA=j)
            out.append({names.get(c[2], "other") for c in hits if c[2] != self.robot})
        return out[0], out[1]

    def object_pose_cm(self) -> np.ndarray:
        """T_base_object of the puck as PyBullet has it now, cm (the grasp world)."""
        pos, quat = self._bc.getBasePositionAndOrientation(self.object)
        return _pose_matrix(pos, quat, CM_PER_M)

    @property
    def carrier_top_cm(self) -> float:
        """Height of the carrier plate's top (where the puck rests), cm."""
        self._require_gripper()
        return self._carrier_top * CM_PER_M

    def _add_surface(self, surf: dict) -> None:
        """Black relief on the table for the laser-depth experiment (ch. V, Fig 5.2): a
        ``step`` of ``height_cm`` from ``x_cm`` on, or a ``ramp`` rising from ``x0_cm`` to
        ``height_cm`` at ``x1_cm`` and flat beyond; across the table's whole width."""
        bc, geo = self._bc, self.spec.geometry
        rgba = [*self.spec.table.rgb, 1]
        x_end = geo.table_centre_xy_cm[0] + geo.table_size_cm[0] / 2
        half_w = geo.table_size_cm[1] / 2 * M_PER_CM
        h = float(surf["height_cm"])

        def box(x0, x1, z_top, pitch=0.0, thick=None):
            t = (z_top if thick is None else thick) * M_PER_CM
            half = [(x1 - x0) / 2 * M_PER_CM, half_w, t / 2]
            centre = [(x0 + x1) / 2 * M_PER_CM, geo.table_centre_xy_cm[1] * M_PER_CM, z_top * M_PER_CM - t / 2]
            quat = pb.getQuaternionFromEuler([0.0, pitch, 0.0])
            bc.createMultiBody(0, bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half),
                               bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba),
                               basePosition=centre, baseOrientation=quat)

        if surf["kind"] == "step":
            box(float(surf["x_cm"]), x_end, h)
        elif surf["kind"] == "ramp":
            x0, x1 = float(surf["x0_cm"]), float(surf["x1_cm"])
            ang = math.atan2(h, x1 - x0)
            length = math.hypot(x1 - x0, h)
            thick = 0.5
            # a thin slab whose top face runs from (x0, 0) to (x1, h)
            mid_x, mid_z = (x0 + x1) / 2, h / 2
            half = [length / 2 * M_PER_CM, half_w, thick / 2 * M_PER_CM]
            centre = [(mid_x + math.sin(ang) * thick / 2) * M_PER_CM, geo.table_centre_xy_cm[1] * M_PER_CM,
                      (mid_z - math.cos(ang) * thick / 2) * M_PER_CM]
            bc.createMultiBody(0, bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half),
                               bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba),
                               basePosition=centre, baseOrientation=pb.getQuaternionFromEuler([0.0, -ang, 0.0]))
            box(x1, x_end, h)
        else:
            raise ValueError(f"unknown surface {surf['kind']!r}; choose step or ramp")

    def surface_height_cm(self, x_cm: float) -> float:
        """Height of the relief's top at base x (0 where there is none), cm."""
        s = self._surface
        if s is None:
            return 0.0
        h = float(s["height_cm"])
        if s["kind"] == "step":
            return h if x_cm >= float(s["x_cm"]) else 0.0
        x0, x1 = float(s["x0_cm"]), float(s["x1_cm"])
        return 0.0 if x_cm <= x0 else (h if x_cm >= x1 else h * (x_cm - x0) / (x1 - x0))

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
        return _pose_matrix(st[4], st[5], CM_PER_M)

    def bracket_pose_m(self) -> np.ndarray:
        """T_world_bracket (the camera's mount frame after the compliant tilts), metres."""
        st = self._bc.getLinkState(self.robot, self._bracket_idx, computeForwardKinematics=True)
        return _pose_matrix(st[4], st[5])

    def camera_pose(self) -> np.ndarray:
        """T_base_cam of the optical frame (x, y as link 5; z down the optical axis), cm."""
        T = self.bracket_pose_m()
        T[:3, 3] = T[:3, 3] + T[:3, 2] * self.spec.mount.drop_cm * M_PER_CM
        T[:3, 3] *= CM_PER_M
        return T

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
        """Give the disk a motion (``targets.Static``/``Linear``/``Circular``), from now.
        In the grasp world the carrier and the puck on it are put at the path's start."""
        self.target = target
        if self.gripper:
            x, y = target.xy_cm(self.now)
            quat = pb.getQuaternionFromEuler([0.0, 0.0, target.yaw_rad(self.now)])
            self._bc.resetBasePositionAndOrientation(self.carrier, [x * M_PER_CM, y * M_PER_CM, self._carrier_z],
                                                     quat)
            self._bc.resetBasePositionAndOrientation(self.object, [x * M_PER_CM, y * M_PER_CM,
                                                                   self._carrier_top + self._obj_half_h], quat)
            for body in (self.carrier, self.object):
                self._bc.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])
        self._update_object()

    def _update_object(self) -> None:
        x, y = self.target.xy_cm(self.now)
        if self.gripper:  # the carrier's drive follows the path; the puck rides on it
            quat = pb.getQuaternionFromEuler([0.0, 0.0, self.target.yaw_rad(self.now)])
            self._bc.changeConstraint(self._carrier_cid, [x * M_PER_CM, y * M_PER_CM, self._carrier_z], quat,
                                      maxForce=float(self.spec.gripper.carrier_max_force_N))
            return
        self._bc.resetBasePositionAndOrientation(self.object, [x * M_PER_CM, y * M_PER_CM, self._obj_half_h],
                                                 self._obj_quat)

    def _advance(self, n_steps: int) -> None:
        moving = getattr(self.target, "moving", False) or self.gripper
        for _ in range(n_steps):
            self.drive.physics_step(self._steps)
            self._steps += 1
            if moving:
                self._update_object()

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
    def _place_laser_spot(self) -> None:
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

    def render_clean(self) -> np.ndarray:
        """The noiseless grey image (float 0-255) PyBullet renders right now, zoomed size."""
        self._place_laser_spot()
        cam = self.spec.camera
        w, h = self.intrinsics.zoom_size
        T_world_cam_m = self.camera_pose()
        T_world_cam_m[:3, 3] *= M_PER_CM
        img = self._bc.getCameraImage(
            w, h, viewMatrix=gl_view(T_world_cam_m), projectionMatrix=self.intrinsics.gl_projection(),
            renderer=pb.ER_TINY_RENDERER, shadow=0, lightDirection=[0.0, 0.0, 1.0],
            lightAmbientCoeff=cam.light_ambient, lightDiffuseCoeff=cam.light_diffuse,
            lightSpecularCoeff=0.0, flags=pb.ER_NO_SEGMENTATION_MASK)
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(h, w, 4)
        return rgb_to_grey(rgba)

    def snap(self) -> Frame:
        """Acquire a zoomed frame: wait for the next vertical sync (RS-170: 60 fields/s),
        expose there, then spend the readout frame(s) digitising it (1/30 s per frame)."""
        fs = self._frame_steps
        self._advance((-self._steps) % self._sync_steps)
        t_exp = self.now
        T05 = self.link5_pose()
        drop, burst, hide = self.faults.frame_faults() if self.faults.active else (False, False, False)
        if hide:  # something passes over the target: it is not in this image (no physics step in between)
            pos, orn = self._bc.getBasePositionAndOrientation(self.object)
            vel = self._bc.getBaseVelocity(self.object)
            self._bc.resetBasePositionAndOrientation(self.object, [pos[0], pos[1], -5.0], orn)
            clean = self.render_clean()
            self._bc.resetBasePositionAndOrientation(self.object, pos, orn)
            self._bc.resetBaseVelocity(self.object, *vel)
        else:
            clean = self.render_clean()
        grey = self.vidicon.expose(clean)
        if burst:
            grey = self.faults.burst(grey)
        if drop:  # the digitiser missed the frame
            grey = np.zeros_like(grey)
        fault = "drop" if drop else ("burst" if burst else ("hide" if hide else None))
        frame = Frame(grey, self.vidicon.binarise(grey), t_exp, self._frames, T05, self.laser_on, fault)
        self._frames += 1
        self._advance(fs * int(self.spec.camera.readout_frames))
        return frame

    # -------------------------------------------------------------- lifetime
    def close(self) -> None:
        if not self._closed:
            self._bc.disconnect()
            self._closed = True

    def __enter__(self) -> "Plant":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
