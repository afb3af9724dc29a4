"""What stands on the table: the scene's bodies, and how they move.

A scene is described first (``TableScene``, ``GraspScene``: plain, picklable settings)
and built by ``Plant`` in two stages around the robot, so every world adds its PyBullet
bodies in one fixed order (floor, table, relief, robot, object, laser spot), which keeps
its frames identical run to run:

- ``build_ground``: the floor plane, the black table (top face = base plane z = 0, as
  the thesis places its objects), and for the laser-depth experiment (thesis ch. V,
  Fig 5.2) a black relief on it.
- ``build_objects`` (after the robot): the white object.  ``TableScene`` has the thesis's
  disk, or for the ch. V shape experiments a turned square or rectangle: kinematic
  bodies put on their target path at every physics step.  ``GraspScene`` has a dynamic
  puck with dark dots resting on a carrier plate that a stiff drive moves along the path,
  so a lifted puck leaves its motion.

Positions at this API are base-frame cm; PyBullet's are metres (converted here).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._quiet import quiet_fds
from ..lazy import lazy_module

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)

M_PER_CM = 0.01
CM_PER_M = 100.0


@dataclass(frozen=True)
class Shape:
    """A white object of the ch. V shape experiments: ``kind`` disk, square (``side_cm``)
    or rectangle (``sides_cm`` = (x, y) before the turn), turned ``yaw_deg`` about z."""

    name: str
    kind: str = "disk"
    side_cm: float | None = None
    sides_cm: tuple[float, float] | None = None
    yaw_deg: float = 0.0

    def __post_init__(self):
        if self.kind not in ("disk", "square", "rectangle"):
            raise ValueError(f"unknown object shape {self.kind!r}; choose disk, square or rectangle")


@dataclass(frozen=True)
class Surface:
    """Black relief across the table (thesis ch. V, Fig 5.2): a ``step`` of ``height_cm``
    from ``x_cm`` on, or a ``ramp`` rising from ``x0_cm`` to ``height_cm`` at ``x1_cm``
    and flat beyond."""

    name: str
    kind: str
    height_cm: float
    x_cm: float | None = None
    x0_cm: float | None = None
    x1_cm: float | None = None

    def __post_init__(self):
        if self.kind not in ("step", "ramp"):
            raise ValueError(f"unknown surface {self.kind!r}; choose step or ramp")

    def height_at_cm(self, x_cm: float) -> float:
        """Height of the relief's top at base x, cm."""
        h = float(self.height_cm)
        if self.kind == "step":
            return h if x_cm >= float(self.x_cm) else 0.0
        x0, x1 = float(self.x0_cm), float(self.x1_cm)
        return 0.0 if x_cm <= x0 else (h if x_cm >= x1 else h * (x_cm - x0) / (x1 - x0))


def pose_matrix(pos, quat, scale: float = 1.0) -> np.ndarray:
    """A 4 x 4 pose from PyBullet's position and quaternion, the position times ``scale``."""
    T = np.eye(4)
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
    T[:3, 3] = np.asarray(pos) * scale
    return T


def _walls(bc, half, rgba) -> int:
    """The visual shape of a box's four side faces, without its top and bottom: a box of
    the table's colour standing on the table looks the same with or without its top face
    (a flat face of that colour under a light straight down has the table top's grey
    wherever it is), and the renderer's fill is mostly that face.  Each face has its own
    vertices with the face's normal, as the renderer's own box has: the pixels are the
    box's, the tests compare them."""
    hx, hy, hz = half
    lo = [[-hx, -hy, -hz], [hx, -hy, -hz], [hx, hy, -hz], [-hx, hy, -hz]]
    hi = [[x, y, hz] for x, y, _ in lo]
    vertices, normals, indices = [], [], []
    for k, n in enumerate(([0, -1, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0])):
        a, b, i = k, (k + 1) % 4, len(vertices)
        vertices += [lo[a], lo[b], hi[b], hi[a]]
        normals += [n] * 4
        indices += [i, i + 1, i + 2, i, i + 2, i + 3]
    return bc.createVisualShape(pb.GEOM_MESH, vertices=vertices, normals=normals, indices=indices, rgbaColor=rgba)


#: The disk's rim as a polygon of this many sides: 0.3 um off the 1.25 cm circle at its corners,
#: a thousandth of a zoomed pixel.
DISK_SEGMENTS = 256


def _disk(bc, r_m: float, thickness_m: float, rgba) -> int:
    """The visual shape of a flat disk centred on its body's origin: its top face (a fan of
    ``DISK_SEGMENTS`` triangles, normal up) and its rim's wall (normals out).  PyBullet's own
    cylinder draws about 6.5% larger than its radius in the tiny renderer (the disk 11.35
    zoomed px across its radius against the pinhole's 10.65, measured over 20 places at
    home); this one draws at its nominal size (10.66 over the same places), a true circle
    to a thousandth of a pixel."""
    n, hz = DISK_SEGMENTS, thickness_m / 2
    rim = [(r_m * math.cos(2 * math.pi * k / n), r_m * math.sin(2 * math.pi * k / n)) for k in range(n)]
    vertices = [[0.0, 0.0, hz]] + [[x, y, hz] for x, y in rim]
    normals = [[0.0, 0.0, 1.0]] * (n + 1)
    indices = []
    for k in range(n):
        indices += [0, 1 + k, 1 + (k + 1) % n]
    for k in range(n):  # the wall: a quad per side, its own vertices with the side's outward normal
        (x0, y0), (x1, y1) = rim[k], rim[(k + 1) % n]
        mid = 2 * math.pi * (k + 0.5) / n
        i = len(vertices)
        vertices += [[x0, y0, -hz], [x1, y1, -hz], [x1, y1, hz], [x0, y0, hz]]
        normals += [[math.cos(mid), math.sin(mid), 0.0]] * 4
        indices += [i, i + 1, i + 2, i, i + 2, i + 3]
    return bc.createVisualShape(pb.GEOM_MESH, vertices=vertices, normals=normals, indices=indices, rgbaColor=rgba)


def _box(bc, half, rgba, pos, quat=(0.0, 0.0, 0.0, 1.0), mass: float = 0.0) -> int:
    return bc.createMultiBody(mass, bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half),
                              bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba),
                              basePosition=pos, baseOrientation=quat)


class TableScene:
    """The thesis's world: the table and one kinematic white object (disk or shape), with
    an optional relief.  ``TableScene(shape=None, surface=None)``."""

    #: a hand on link 5 (the URDF's fingers) is needed by this scene
    needs_hand = False
    #: The object's pose is a function of sim time alone and nothing in the physics touches
    #: it (massless, above the table's plane, below the arm): the plant puts it in place
    #: only when something is about to look at it (a frame, the laser's ray), not on every
    #: physics step.
    kinematic = True

    def __init__(self, shape: Shape | None = None, surface: Surface | None = None):
        self.shape = shape if shape is not None else Shape("disk")
        self.surface = surface
        self.bc = None
        self.target = None

    # ----------------------------------------------------------------- build
    def build_ground(self, bc, spec) -> None:
        """Floor plane, table and relief (before the robot)."""
        self.bc, self.spec = bc, spec
        self._reset_pose = functools.partial(pb.resetBasePositionAndOrientation, physicsClientId=bc._client)
        geo = spec.geometry
        floor_z = geo.floor_z_cm * M_PER_CM
        self.floor = bc.createMultiBody(0, bc.createCollisionShape(pb.GEOM_PLANE), -1, basePosition=[0, 0, floor_z])
        # the table: a black box whose top is the plane z = 0
        sx, sy = (v * M_PER_CM / 2 for v in geo.table_size_cm)
        tcx, tcy = (v * M_PER_CM for v in geo.table_centre_xy_cm)
        self.table = _box(bc, [sx, sy, -floor_z / 2], [*spec.table.rgb, 1], [tcx, tcy, floor_z / 2])
        self._ground_rgba = {self.floor: [1.0, 1.0, 1.0, 1.0], self.table: [*spec.table.rgb, 1.0]}
        self._ground_shown = (True, True)
        if self.surface is not None:
            self._build_relief(self.surface)

    def _build_relief(self, surf: Surface) -> None:
        bc, geo = self.bc, self.spec.geometry
        rgba = [*self.spec.table.rgb, 1]
        x_end = geo.table_centre_xy_cm[0] + geo.table_size_cm[0] / 2
        half_w = geo.table_size_cm[1] / 2 * M_PER_CM
        y_c = geo.table_centre_xy_cm[1] * M_PER_CM
        h = float(surf.height_cm)

        def block(x0, x1, z_top):  # a flat-topped block from x0 to x1, standing on the table
            t = z_top * M_PER_CM
            _box(bc, [(x1 - x0) / 2 * M_PER_CM, half_w, t / 2], rgba, [(x0 + x1) / 2 * M_PER_CM, y_c, t - t / 2],
                 pb.getQuaternionFromEuler([0.0, 0.0, 0.0]))

        if surf.kind == "step":
            block(float(surf.x_cm), x_end, h)
            return
        x0, x1 = float(surf.x0_cm), float(surf.x1_cm)
        ang = math.atan2(h, x1 - x0)
        length = math.hypot(x1 - x0, h)
        thick = 0.5
        # a thin slab whose top face runs from (x0, 0) to (x1, h)
        mid_x, mid_z = (x0 + x1) / 2, h / 2
        centre = [(mid_x + math.sin(ang) * thick / 2) * M_PER_CM, y_c, (mid_z - math.cos(ang) * thick / 2) * M_PER_CM]
        _box(bc, [length / 2 * M_PER_CM, half_w, thick / 2 * M_PER_CM], rgba, centre,
             pb.getQuaternionFromEuler([0.0, -ang, 0.0]))
        block(x1, x_end, h)

    def build_objects(self, bc, spec) -> None:
        """The white object (kinematic: moved by the target motion, massless to the solver)."""
        obj = spec.object
        th = obj.thickness_cm * M_PER_CM
        self._half_h = th / 2
        self._quat = [0.0, 0.0, 0.0, 1.0]
        s = self.shape
        if s.kind == "disk":
            r = obj.radius_cm * M_PER_CM
            col = bc.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=th)
            vis = _disk(bc, r, th, [*obj.rgb, 1])
        else:
            w, h = (s.side_cm,) * 2 if s.kind == "square" else s.sides_cm
            half = [w * M_PER_CM / 2, h * M_PER_CM / 2, th / 2]
            col = bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
            vis = bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[*obj.rgb, 1])
            self._quat = list(pb.getQuaternionFromEuler([0.0, 0.0, math.radians(s.yaw_deg)]))
        self.object = bc.createMultiBody(0, col, vis, basePosition=[0, 0, th / 2], baseOrientation=self._quat)

    # ------------------------------------------------------------- rendering
    def covers_view(self, T_base_cam_cm: np.ndarray, K: np.ndarray, size, margin_px: float = 2.0) -> bool:
        """Whether the table's top covers the whole image: every ray through the image's
        corners (``margin_px`` beyond them) points down and meets the plane z = 0 inside
        the table.  The image of a rectangle on a plane is convex, so then every pixel's
        ray meets the table top (or something standing on it) first: the floor and the
        table's sides cannot be seen.  Never with a relief on the table (its blocks'
        bottom faces lie in the table's top)."""
        if self.surface is not None:
            return False
        g = self.spec.geometry
        (cx, cy), (sx, sy) = g.table_centre_xy_cm, g.table_size_cm
        w, h = size
        R, o = T_base_cam_cm[:3, :3], T_base_cam_cm[:3, 3]
        if o[2] <= 0.0:
            return False
        for u in (-0.5 - margin_px, w - 0.5 + margin_px):
            for v in (-0.5 - margin_px, h - 0.5 + margin_px):
                ray = R @ np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0])
                if ray[2] >= 0.0:
                    return False
                s = -o[2] / ray[2]
                x, y = o[0] + s * ray[0], o[1] + s * ray[1]
                if not (cx - sx / 2 < x < cx + sx / 2 and cy - sy / 2 < y < cy + sy / 2):
                    return False
        return True

    def show_ground(self, floor: bool = True, table: bool = True) -> None:
        """Draw the floor and the table, or leave either out of the renderer's picture
        (its colour's alpha 0; a visual change only: the collision shapes are as they
        were)."""
        shown = (bool(floor), bool(table))
        if shown == self._ground_shown:
            return
        for body, was, now in zip((self.floor, self.table), self._ground_shown, shown):
            if was != now:
                rgba = self._ground_rgba[body]
                self.bc.changeVisualShape(body, -1, rgbaColor=rgba if now else [*rgba[:3], 0.0])
        self._ground_shown = shown

    # ---------------------------------------------------------------- motion
    @property
    def moving(self) -> bool:
        """Whether ``update`` must run on every physics step."""
        return bool(getattr(self.target, "moving", False))

    def place(self, target, t_s: float) -> None:
        """Give the object a motion (``targets.Static``/``Linear``/``Circular``) from ``t_s``."""
        self.target = target
        self.update(t_s)

    def update(self, t_s: float) -> None:
        """Put the object where its motion has it at sim time ``t_s`` (before each look of a
        kinematic scene, every physics step of a dynamic one: PyBullet is called directly
        with the client's id)."""
        x, y = self.target.xy_cm(t_s)
        self._reset_pose(self.object, [x * M_PER_CM, y * M_PER_CM, self._half_h], self._quat)

    def surface_height_cm(self, x_cm: float) -> float:
        """Height of the relief's top at base x (0 where there is none), cm."""
        return 0.0 if self.surface is None else self.surface.height_at_cm(x_cm)


class GraspScene(TableScene):
    """The grasp world (the second source's experiment): the object a dynamic puck of
    ``gripper.object_height_cm`` with dark dots on its top (texture for the SSD tracker),
    resting on a black carrier plate that a fixed constraint of ``carrier_max_force_N``
    drives along the target path: the carriage of the linear motion, or a patch of the
    turntable of the circular one.  Lifted, the puck leaves it."""

    needs_hand = True
    kinematic = False  # the carrier is driven and the puck rides on it: every physics step

    def build_objects(self, bc, spec) -> None:
        g, obj = spec.gripper, spec.object
        r = obj.radius_cm * M_PER_CM
        h = g.object_height_cm * M_PER_CM
        ct = g.carrier_thickness_cm * M_PER_CM
        half_c = [g.carrier_side_cm * M_PER_CM / 2] * 2 + [ct / 2]
        self._carrier_top = ct
        self._carrier_z = ct / 2 + 0.0005
        self.carrier = bc.createMultiBody(float(g.carrier_mass_kg), bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half_c),
                                          _walls(bc, half_c, [*spec.table.rgb, 1]), basePosition=[0, 0, self._carrier_z])
        bc.changeDynamics(self.carrier, -1, lateralFriction=float(g.object_friction))
        self._carrier_cid = bc.createConstraint(self.carrier, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                                [0, 0, self._carrier_z])
        # the dots: thin cylinders standing on the top face (the tiny renderer draws no boxes in a shape array)
        d = g.texture_dot_diameter_cm * M_PER_CM / 2
        dots = [tuple(v * M_PER_CM for v in xy) for xy in g.texture_dots_cm]
        vis = bc.createVisualShapeArray(
            shapeTypes=[pb.GEOM_CYLINDER] * (1 + len(dots)), radii=[r] + [d] * len(dots),
            lengths=[h] + [0.0006] * len(dots),
            rgbaColors=[[*obj.rgb, 1]] + [[*g.texture_rgb, 1]] * len(dots),
            visualFramePositions=[[0, 0, 0]] + [[x, y, h / 2 + 0.0002] for x, y in dots])
        col = bc.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=h)
        self._half_h = h / 2
        self._quat = [0.0, 0.0, 0.0, 1.0]
        if self.shape.kind == "rectangle":  # a bar: a box, its dots fixed links on its top face
            half = [v * M_PER_CM / 2 for v in self.shape.sides_cm] + [h / 2]
            dot = bc.createVisualShape(pb.GEOM_CYLINDER, radius=d, length=0.0006, rgbaColor=[*g.texture_rgb, 1])
            n = len(dots)
            self.object = bc.createMultiBody(
                float(g.object_mass_kg), bc.createCollisionShape(pb.GEOM_BOX, halfExtents=half),
                bc.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[*obj.rgb, 1]),
                basePosition=[0, 0, ct + h / 2], linkMasses=[0.0] * n, linkCollisionShapeIndices=[-1] * n,
                linkVisualShapeIndices=[dot] * n, linkPositions=[[x, y, h / 2 + 0.0002] for x, y in dots],
                linkOrientations=[[0, 0, 0, 1]] * n, linkInertialFramePositions=[[0, 0, 0]] * n,
                linkInertialFrameOrientations=[[0, 0, 0, 1]] * n, linkParentIndices=[0] * n,
                linkJointTypes=[pb.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n)
        else:
            self.object = bc.createMultiBody(float(g.object_mass_kg), col, vis, basePosition=[0, 0, ct + h / 2])
        bc.changeDynamics(self.object, -1, lateralFriction=float(g.object_friction))

    @property
    def moving(self) -> bool:
        return True  # the carrier's drive is updated on every step, at rest too

    def place(self, target, t_s: float) -> None:
        """The carrier and the puck on it put at the path's start, at rest."""
        self.target = target
        x, y = target.xy_cm(t_s)
        quat = pb.getQuaternionFromEuler([0.0, 0.0, target.yaw_rad(t_s)])
        self.bc.resetBasePositionAndOrientation(self.carrier, [x * M_PER_CM, y * M_PER_CM, self._carrier_z], quat)
        self.bc.resetBasePositionAndOrientation(self.object, [x * M_PER_CM, y * M_PER_CM,
                                                              self._carrier_top + self._half_h], quat)
        for body in (self.carrier, self.object):
            self.bc.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])
        self.update(t_s)

    def update(self, t_s: float) -> None:
        """The carrier's drive follows the path; the puck rides on it."""
        x, y = self.target.xy_cm(t_s)
        quat = pb.getQuaternionFromEuler([0.0, 0.0, self.target.yaw_rad(t_s)])
        self.bc.changeConstraint(self._carrier_cid, [x * M_PER_CM, y * M_PER_CM, self._carrier_z], quat,
                                 maxForce=float(self.spec.gripper.carrier_max_force_N))

    def object_pose_cm(self) -> np.ndarray:
        """T_base_object of the puck as PyBullet has it now, cm."""
        pos, quat = self.bc.getBasePositionAndOrientation(self.object)
        return pose_matrix(pos, quat, CM_PER_M)

    @property
    def carrier_top_cm(self) -> float:
        """Height of the carrier plate's top (where the puck rests), cm."""
        return self._carrier_top * CM_PER_M
