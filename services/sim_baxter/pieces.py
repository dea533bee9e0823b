"""What the bricks mean: assembly (an orange brick resting on a green one snaps onto it,
like interlocking bricks), pieces in the storage area, in the basket, loose on the table.

A *piece* is one green brick with its orange brick welded on top; its id is the green
brick's name. Loose bricks are single bricks that are neither welded nor held and lie on
the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pybullet as p

from services.sim_baxter.world import TABLE_TOP, Obj, World

SNAP_XY = 0.6  # fraction of the brick width: max horizontal offset to snap
SNAP_Z = 0.012  # m: tolerance on the stacking height
SNAP_SPEED = 0.05  # m/s: the orange brick must be (nearly) at rest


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

    def forget(self, name: str) -> None:
        """Drop the weld of a piece whose bricks were removed from the world."""
        w = self.welds.pop(name, None)
        if w is not None:
            try:
                p.removeConstraint(w[1], physicsClientId=self.cid)
            except p.error:
                pass

    # --- where pieces are ------------------------------------------------------
    def _inside(self, area: Obj, pos: tuple[float, ...], margin: float = 0.0) -> bool:
        ap = self._pos(area)
        return abs(pos[0] - ap[0]) <= area.size[0] / 2 - margin and abs(pos[1] - ap[1]) <= area.size[1] / 2 - margin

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
            if self.on_table(pos, obj.size[2]) and any(self._inside(a, pos) for a in areas):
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
                if self._inside(b, pos, 0.005) and bz < pos[2] < bz + b.size[2] + 0.04:
                    out.append(g)
        return out

    def loose(self, held: set[str]) -> list[str]:
        """Single bricks on the table: not welded, not held, not in storage or basket."""
        welded = set(self.welds) | {o for o, _ in self.welds.values()}
        baskets = self.world.by_class("basket")
        out = []
        for o in self.world.objects.values():
            if o.cls not in ("green_brick", "orange_brick") or o.name in welded or o.name in held:
                continue
            pos = self._pos(o)
            if pos[2] < TABLE_TOP:  # fell off the table
                continue
            if any(self._inside(b, pos) for b in baskets):
                continue
            out.append(o.name)
        return out

    def in_area(self, cls: str, held: set[str]) -> list[str]:
        """Objects (not held) whose centre lies over an area of class ``cls``."""
        areas = self.world.by_class(cls)
        return [o.name for o in self.world.objects.values()
                if o.cls in ("green_brick", "orange_brick") and o.name not in held
                and any(self._inside(a, self._pos(o)) for a in areas)]

    def no_pair(self) -> bool:
        """The helper's "no bricks": the single bricks the robot can still assemble lack a
        green or an orange one. Usable: loose and held bricks (not welded, not in a basket),
        except those lying in the storage area (stored, not for assembly) and an orange one
        lying in the assembly area (beside the green, not on it: the robot's skills take
        neither). Counting those, the helper found "nothing to do" while the robot had no
        brick it could use, and the learned G8 -> G3 was forgotten (extinction)."""
        stored = set(self.in_area("storage_area", set()))
        aside = {n for n in self.in_area("assembly_area", set()) if self.world.objects[n].cls == "orange_brick"}
        classes = {self.world.objects[n].cls for n in self.loose(set()) if n not in stored | aside}
        return not {"green_brick", "orange_brick"} <= classes
