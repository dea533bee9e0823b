"""What the bricks mean: assembly (an orange brick resting on a green one snaps onto it,
like interlocking bricks), pieces in the storage area, in the basket, loose on the table.

A *piece* is one green brick with its orange brick welded on top; its id is the green
brick's name. A piece that falls over on the table (its orange brick no longer above the
green one) comes apart into two single bricks. Loose bricks are single bricks that are
neither welded nor held and lie on the table outside the storage area.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pybullet as p

from motive.regions import in_footprint
from services.sim_baxter.world import TABLE_TOP, Obj, World

SNAP_XY = 0.6  # fraction of the brick width: max horizontal offset to snap
SNAP_Z = 0.012  # m: tolerance on the stacking height
SNAP_SPEED = 0.05  # m/s: the orange brick must be (nearly) at rest
# a piece has fallen over when the line from its green brick's centre to its orange one's
# leans more than this from the vertical
FALLEN_TILT = math.radians(45.0)


@dataclass
class Pieces:
    world: World
    welds: dict[str, tuple[str, int]] = field(default_factory=dict)  # green -> (orange, constraint)

    @property
    def cid(self) -> int:
        return self.world.cid

    def orange_of(self, green: str) -> str | None:
        w = self.welds.get(green)
        return w[0] if w else None

    def group_of(self) -> dict[int, str]:
        """body -> piece id (a welded orange maps to its green; other objects to themselves)."""
        out = {o.body: o.name for o in self.world.objects.values()}
        for green, (orange, _) in self.welds.items():
            if orange in self.world.objects:
                out[self.world.objects[orange].body] = green
        return out

    def _pos(self, o: Obj) -> tuple[float, ...]:
        return p.getBasePositionAndOrientation(o.body, physicsClientId=self.cid)[0]

    def snap(self, held: set[str]) -> list[str]:
        """Weld every orange brick that rests on a green one; return the new pieces' ids."""
        new = []
        welded_oranges = {o for o, _ in self.welds.values()}
        greens = [g for g in self.world.by_class("green_brick") if g.name not in self.welds]
        for orange in self.world.by_class("orange_brick"):
            if orange.name in welded_oranges or orange.name in held:
                continue
            v = p.getBaseVelocity(orange.body, physicsClientId=self.cid)[0]
            if sum(c * c for c in v) ** 0.5 > SNAP_SPEED:
                continue
            op = self._pos(orange)
            for green in greens:
                gp = self._pos(green)
                dz = op[2] - gp[2] - (green.size[2] + orange.size[2]) / 2
                lim = SNAP_XY * green.size[0]
                if abs(op[0] - gp[0]) < lim and abs(op[1] - gp[1]) < lim and abs(dz) < SNAP_Z:
                    self._weld(green, orange)
                    greens.remove(green)
                    new.append(green.name)
                    break
        return new

    def _weld(self, green: Obj, orange: Obj) -> None:
        gpos, gorn = p.getBasePositionAndOrientation(green.body, physicsClientId=self.cid)
        opos, oorn = p.getBasePositionAndOrientation(orange.body, physicsClientId=self.cid)
        ip, io = p.invertTransform(gpos, gorn)
        rp, ro = p.multiplyTransforms(ip, io, opos, oorn)
        c = p.createConstraint(green.body, -1, orange.body, -1, p.JOINT_FIXED, [0, 0, 0], rp, [0, 0, 0],
                               parentFrameOrientation=ro, physicsClientId=self.cid)
        p.changeConstraint(c, maxForce=200, physicsClientId=self.cid)
        # the welded bricks must not also collide with each other: their contact fighting the
        # constraint propelled a resting piece ~3 cm a minute (up to ~1.5 cm a tick seen in
        # runs), out of the storage area and off the table with nothing touching it
        p.setCollisionFilterPair(green.body, orange.body, -1, -1, 0, physicsClientId=self.cid)
        self.welds[green.name] = (orange.name, c)

    def fall_apart(self, held: set[str]) -> list[str]:
        """Pieces (not held) that have fallen over on the table come apart: the weld goes and
        the two bricks are single bricks again; returns their ids.

        A piece lying on its side shows from above as a green brick beside an orange one, and
        the robot's perception and skills take it for two bricks (they grasped one half,
        carried the whole piece into the assembly area and put an orange "on" it for the rest
        of the run); kept welded, it was a piece for the simulator and the operators, two
        unusable bricks for the robot (Fig. 10: the task never ran out of bricks, or a lone
        "green" at the storage area's edge kept a brick perceived after the run-out). Apart,
        both sides see the same two bricks, which the robot can assemble again. A piece in a
        basket stays whole: nothing more is done with it there, the collector takes it.
        """
        out = []
        baskets = self.world.by_class("basket")
        up = math.cos(FALLEN_TILT)
        for green, (orange, _) in list(self.welds.items()):
            if green in held or orange in held or green not in self.world.objects or orange not in self.world.objects:
                continue
            gp = self._pos(self.world.objects[green])
            op = self._pos(self.world.objects[orange])
            d = [op[i] - gp[i] for i in range(3)]
            n = math.sqrt(sum(v * v for v in d))
            if n < 1e-6 or d[2] / n >= up or any(self.inside(b, gp) for b in baskets):
                continue
            self.forget(green)
            out.append(green)
        return out

    def forget(self, name: str) -> None:
        """Drop the weld of a piece (before its bricks are removed from the world, or when it
        comes apart): the constraint, and the filter that kept its two bricks from colliding.
        pybullet gives a removed body's id to the next body made and keeps the filter of the
        id pair: a new green and orange brick with a taken piece's ids passed through each
        other (the orange put on the green fell into it, nothing snapped, Fig. 10 runs)."""
        w = self.welds.pop(name, None)
        if w is None:
            return
        try:
            p.removeConstraint(w[1], physicsClientId=self.cid)
        except p.error:
            pass
        green, orange = self.world.objects.get(name), self.world.objects.get(w[0])
        if green is not None and orange is not None:
            p.setCollisionFilterPair(green.body, orange.body, -1, -1, 1, physicsClientId=self.cid)

    # --- where pieces are ------------------------------------------------------
    def inside(self, area: Obj, pos: tuple[float, ...], margin: float = 0.0) -> bool:
        return in_footprint(pos, self._pos(area), area.size, margin)

    def pieces(self) -> list[str]:
        return [g for g, (o, _) in self.welds.items() if g in self.world.objects and o in self.world.objects]

    def on_table(self, pos: tuple[float, ...], height: float) -> bool:
        return abs(pos[2] - (TABLE_TOP + height / 2)) < 0.015

    def stored(self, held: set[str]) -> list[str]:
        """Pieces lying (upright, not held) in a storage area."""
        areas = self.world.by_class("storage_area")
        out = []
        for g in self.pieces():
            if g in held or self.orange_of(g) in held:
                continue
            obj = self.world.objects[g]
            pos = self._pos(obj)
            if self.on_table(pos, obj.size[2]) and any(self.inside(a, pos) for a in areas):
                out.append(g)
        return out

    def in_basket(self, held: set[str]) -> list[str]:
        """Pieces inside the basket (between its walls, below its rim + a piece height)."""
        baskets = self.world.by_class("basket")
        out = []
        for g in self.pieces():
            if g in held or self.orange_of(g) in held:
                continue
            pos = self._pos(self.world.objects[g])
            for b in baskets:
                bz = self._pos(b)[2]
                if self.inside(b, pos, 0.005) and bz < pos[2] < bz + b.size[2] + 0.04:
                    out.append(g)
        return out

    def singles(self, held: set[str]) -> list[str]:
        """Single bricks on the table: not welded, not held, not in a basket."""
        welded = set(self.welds) | {o for o, _ in self.welds.values()}
        baskets = self.world.by_class("basket")
        out = []
        for o in self.world.objects.values():
            if o.cls not in ("green_brick", "orange_brick") or o.name in welded or o.name in held:
                continue
            pos = self._pos(o)
            if pos[2] < TABLE_TOP:  # fell off the table
                continue
            if any(self.inside(b, pos) for b in baskets):
                continue
            out.append(o.name)
        return out

    def loose(self, held: set[str]) -> list[str]:
        """Single bricks on the table: not welded, not held, not in storage or basket (the
        percept's ``bricks_on_table``)."""
        stored = set(self.in_area("storage_area", held))
        return [n for n in self.singles(held) if n not in stored]

    def usable(self, held: set[str]) -> list[str]:
        """Loose bricks the robot's skills take for assembly: not an orange one lying in the
        assembly area (beside the green, not on it; the skills take no brick lying in an
        area, and the storage area's are not loose)."""
        aside = {n for n in self.in_area("assembly_area", held) if self.world.objects[n].cls == "orange_brick"}
        return [n for n in self.loose(held) if n not in aside]

    def in_area(self, cls: str, held: set[str]) -> list[str]:
        """Objects (not held) whose centre lies over an area of class ``cls``."""
        areas = self.world.by_class(cls)
        return [o.name for o in self.world.objects.values()
                if o.cls in ("green_brick", "orange_brick") and o.name not in held
                and any(self.inside(a, self._pos(o)) for a in areas)]

    def no_pair(self) -> bool:
        """The helper's "no bricks": the single bricks the robot can still assemble lack a
        green or an orange one. Usable: loose and held bricks (not welded, not in a basket),
        except those lying in the storage area (stored, not for assembly) and an orange one
        lying in the assembly area (beside the green, not on it: the robot's skills take
        neither). Counting those, the helper found "nothing to do" while the robot had no
        brick it could use, and the learned G8 -> G3 was forgotten (extinction)."""
        classes = {self.world.objects[n].cls for n in self.usable(set())}
        return not {"green_brick", "orange_brick"} <= classes
