"""The static world and the objects on the table: floor, table, bricks, button, box,
areas, basket, lamp. Bodies only; what they mean (pieces, storage) is in pieces.py.

Frame: the pybullet world frame IS the robot base frame (Baxter's torso base link at the
origin, x forward, y left, z up). The table top is at ``TABLE_TOP`` (0.18 m below base).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pybullet as p

from services.sim_baxter.scenario import PALETTE, ObjectSpec

FLOOR_Z = -0.926  # bottom of Baxter's pedestal
TABLE_TOP = -0.18  # table top 0.75 m above the floor
TABLE_CENTER = (0.80, 0.0)  # m, centre of the table top (x, y)
TABLE_SIZE = (0.90, 1.40)  # m, extent along x and y
TABLE_THICK = 0.04
WALL_X = 2.6  # m: the far wall of the room (behind the humans)
WALL_HALF = (0.02, 3.0, 1.3)  # m: the wall's half extents (x thickness, y width, z height)
FLOOR_RGBA = [0.45, 0.45, 0.47, 1]
WALL_RGBA = [0.67, 0.71, 0.75, 1]
WALL_POS = (WALL_X, 0.0, FLOOR_Z + WALL_HALF[2])

# Class defaults: size [x, y, z] m and mass kg.
DEFAULT_SIZE: dict[str, tuple[float, float, float]] = {
    "green_brick": (0.04, 0.04, 0.04),
    "orange_brick": (0.04, 0.04, 0.04),
    "button": (0.05, 0.05, 0.03),
    "box": (0.022, 0.022, 0.03),
    "storage_area": (0.20, 0.20, 0.002),
    "assembly_area": (0.14, 0.14, 0.002),
    "basket": (0.18, 0.18, 0.05),
}
DEFAULT_MASS = {"green_brick": 0.08, "orange_brick": 0.08, "button": 0.3, "box": 0.05}
FLAT = ("storage_area", "assembly_area")
BASKET_WALL = 0.01


def rgba(cls: str, alpha: float = 1.0) -> list[float]:
    r, g, b = PALETTE[cls]
    return [r / 255, g / 255, b / 255, alpha]


@dataclass
class Obj:
    """An object of the scenario in the world."""

    name: str
    cls: str
    body: int
    size: tuple[float, float, float]
    graspable: bool
    spec: ObjectSpec | None = None

    def pose(self, cid: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return p.getBasePositionAndOrientation(self.body, physicsClientId=cid)


@dataclass
class World:
    cid: int
    objects: dict[str, Obj] = field(default_factory=dict)
    table: int = -1
    floor: int = -1
    floor_visual: int = -1
    wall: int = -1
    lamp_bulb: int = -1

    def build_static(self, split_floor: bool = True) -> None:
        """Floor, table, wall, lamp. ``split_floor``: the floor's collision and its look are two
        bodies, so a camera that cannot see the floor renders without it (Sim.render_frame)."""
        c = self.cid
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[3, 3, 0.01], physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[3, 3, 0.01], rgbaColor=FLOOR_RGBA, physicsClientId=c)
        if not split_floor:  # one body (session 1's world)
            self.floor = self.floor_visual = p.createMultiBody(0, col, vis, [1.0, 0, FLOOR_Z - 0.01], physicsClientId=c)
        else:
            self.floor = p.createMultiBody(0, col, -1, [1.0, 0, FLOOR_Z - 0.01], physicsClientId=c)
            # TinyRenderer draws a body without a visual shape as its collision shape: alpha 0 keeps
            # this one out of every frame (drawn, it cost 12 ms of each ceiling frame under the
            # table, and z-fought with the visual floor in the head frame: docs/performance.md)
            p.changeVisualShape(self.floor, -1, rgbaColor=[0, 0, 0, 0], physicsClientId=c)
            # the look ends at the far wall's front face: beyond it the floor is hidden from every
            # head pan, and its fragments, drawn before the wall covers them, cost 5 ms of each head
            # frame; nothing drawn lies behind the wall (backdrop.py fills the wall in)
            near = 1.0 - 3.0
            hx = (WALL_X - WALL_HALF[0] - near) / 2
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[hx, 3, 0.01], rgbaColor=FLOOR_RGBA, physicsClientId=c)
            self.floor_visual = p.createMultiBody(0, -1, vis, [near + hx, 0, FLOOR_Z - 0.01], physicsClientId=c)
        he = [TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2, TABLE_THICK / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=he, physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=he, rgbaColor=rgba("table"), physicsClientId=c)
        self.table = p.createMultiBody(
            0, col, vis, [TABLE_CENTER[0], TABLE_CENTER[1], TABLE_TOP - TABLE_THICK / 2], physicsClientId=c
        )
        p.changeDynamics(self.table, -1, lateralFriction=0.6, physicsClientId=c)
        # the room's far wall behind the humans (visual only): the head camera sees the room
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=list(WALL_HALF), rgbaColor=WALL_RGBA, physicsClientId=c)
        self.wall = p.createMultiBody(0, -1, vis, list(WALL_POS), physicsClientId=c)
        self._build_lamp()

    def _build_lamp(self) -> None:
        """A lamp at the table's far left corner (visual only): a pole and a bulb."""
        c = self.cid
        x, y = TABLE_CENTER[0] + TABLE_SIZE[0] / 2 - 0.06, TABLE_CENTER[1] + TABLE_SIZE[1] / 2 - 0.06
        pole = p.createVisualShape(p.GEOM_CYLINDER, radius=0.012, length=0.30, rgbaColor=[0.2, 0.2, 0.2, 1], physicsClientId=c)
        p.createMultiBody(0, -1, pole, [x, y, TABLE_TOP + 0.15], physicsClientId=c)
        bulb = p.createVisualShape(p.GEOM_SPHERE, radius=0.045, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        self.lamp_bulb = p.createMultiBody(0, -1, bulb, [x, y, TABLE_TOP + 0.33], physicsClientId=c)

    def set_lamp(self, level: float) -> None:
        g = 0.25 + 0.75 * max(0.0, min(1.0, level))
        p.changeVisualShape(self.lamp_bulb, -1, rgbaColor=[g, g, g * 0.9, 1], physicsClientId=self.cid)

    def add(self, spec: ObjectSpec, x: float, y: float, yaw: float) -> Obj:
        """Create the body of ``spec`` resting on the table at (x, y, yaw)."""
        size = tuple(spec.size) if spec.size else DEFAULT_SIZE[spec.cls]
        if spec.cls == "basket":
            obj = self._basket(spec.name, size, x, y)
        else:
            obj = self._box(spec.name, spec.cls, size, x, y, yaw, spec.mass, spec.friction)
            obj.graspable = spec.graspable and spec.cls not in FLAT
        obj.spec = spec
        self.objects[spec.name] = obj
        return obj

    def _box(self, name: str, cls: str, size: tuple[float, ...], x: float, y: float, yaw: float,
             mass: float | None, friction: float) -> Obj:
        c = self.cid
        he = [s / 2 for s in size]
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=he, rgbaColor=rgba(cls), physicsClientId=c)
        quat = p.getQuaternionFromEuler([0, 0, yaw])
        if cls in FLAT:  # flat coloured patch on the table: visual only, objects rest on the table
            body = p.createMultiBody(0, -1, vis, [x, y, TABLE_TOP + he[2] + 0.0005], quat, physicsClientId=c)
        else:
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=he, physicsClientId=c)
            m = mass if mass is not None else DEFAULT_MASS[cls]
            body = p.createMultiBody(m, col, vis, [x, y, TABLE_TOP + he[2] + 0.0005], quat, physicsClientId=c)
            p.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=0.001,
                             rollingFriction=0.0005, physicsClientId=c)
        return Obj(name, cls, body, tuple(size), False)

    def _basket(self, name: str, size: tuple[float, ...], x: float, y: float) -> Obj:
        """An open box (floor + 4 walls), static."""
        c = self.cid
        sx, sy, sz = size
        w = BASKET_WALL
        parts = [  # (half extents, offset)
            ([sx / 2, sy / 2, w / 2], [0, 0, w / 2]),
            ([w / 2, sy / 2, sz / 2], [sx / 2 - w / 2, 0, sz / 2]),
            ([w / 2, sy / 2, sz / 2], [-sx / 2 + w / 2, 0, sz / 2]),
            ([sx / 2, w / 2, sz / 2], [0, sy / 2 - w / 2, sz / 2]),
            ([sx / 2, w / 2, sz / 2], [0, -sy / 2 + w / 2, sz / 2]),
        ]
        hes = [h for h, _ in parts]
        offs = [o for _, o in parts]
        n = len(parts)
        col = p.createCollisionShapeArray([p.GEOM_BOX] * n, halfExtents=hes, collisionFramePositions=offs, physicsClientId=c)
        vis = p.createVisualShapeArray([p.GEOM_BOX] * n, halfExtents=hes, visualFramePositions=offs,
                                       rgbaColors=[rgba("basket")] * n, physicsClientId=c)
        body = p.createMultiBody(0, col, vis, [x, y, TABLE_TOP + 0.0005], physicsClientId=c)
        return Obj(name, "basket", body, tuple(size), False)

    def remove(self, name: str) -> None:
        obj = self.objects.pop(name, None)
        if obj is not None:
            p.removeBody(obj.body, physicsClientId=self.cid)

    def by_class(self, cls: str) -> list[Obj]:
        return [o for o in self.objects.values() if o.cls == cls]

    def by_body(self, body: int) -> Obj | None:
        for o in self.objects.values():
            if o.body == body:
                return o
        return None
