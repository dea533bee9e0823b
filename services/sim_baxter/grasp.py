"""Physical grasping: a fixed constraint between the gripper and an object, made ONLY
when the gripper is closing, both fingers touch the same piece and that piece is
graspable by size; released when the gripper opens.

The finger tips' gap is 0.026 m closed and 0.058 m open (robot.FINGER_CLOSED): an object
narrower than 0.026 m is never touched by both fingers and slips; one wider than 0.056 m
is not graspable.
"""

from __future__ import annotations

from dataclasses import dataclass

import pybullet as p

from services.sim_baxter.robot import Robot
from services.sim_baxter.world import World

MIN_WIDTH = 0.028  # m: narrowest object that can be grasped (closed tip gap 0.026 m)
MAX_WIDTH = 0.056  # m: widest (open tip gap 0.058 m)


@dataclass
class Grasp:
    name: str  # the object the constraint holds
    constraint: int


class Grasper:
    def __init__(self, world: World, robot: Robot) -> None:
        self.world, self.robot = world, robot
        self.held: dict[str, Grasp] = {}

    def _touching(self, side: str) -> tuple[set[int], set[int]]:
        """Bodies touched by the left and by the right finger (incl. tips) of ``side``."""
        r = self.robot
        lj, rj = (r.joints[n].index for n in r.fingers[side])
        prefix = r.fingers[side][0][:2]
        ltip, rtip = r.link[f"{prefix}gripper_l_finger_tip"], r.link[f"{prefix}gripper_r_finger_tip"]
        left, right = set(), set()
        for cp in p.getContactPoints(bodyA=r.body, physicsClientId=r.cid):
            if cp[3] in (lj, ltip):
                left.add(cp[2])
            elif cp[3] in (rj, rtip):
                right.add(cp[2])
        return left, right

    def update(self, side: str, closing: bool, group_of: dict[int, str]) -> str | None:
        """Form or release the grasp of ``side``; returns the name of a newly grasped object.

        ``group_of`` maps a body to its piece id (bricks welded into one piece share it),
        so fingers touching two bricks of one assembled piece still grasp it."""
        g = self.held.get(side)
        if not closing:
            if g is not None:
                self.release(side)
            return None
        if g is not None:
            if g.name not in self.world.objects:  # removed (e.g. collected with the basket)
                self.release(side)
            return None
        left, right = self._touching(side)
        lg = {group_of.get(b) for b in left} - {None}
        rg = {group_of.get(b) for b in right} - {None}
        both = sorted(lg & rg)
        for piece in both:
            bodies = [b for b in left | right if group_of.get(b) == piece]
            obj = self.world.by_body(bodies[0])
            if obj is None or not obj.graspable:
                continue
            width = min(obj.size[0], obj.size[1])
            if not MIN_WIDTH <= width <= MAX_WIDTH:
                continue
            self._attach(side, obj.name, obj.body)
            return obj.name
        return None

    def _attach(self, side: str, name: str, body: int) -> None:
        r = self.robot
        link = r.link[f"{side}_gripper"]  # the wrist, which carries the merged gripper links
        # the constraint's parent frame is given in the link's centre-of-mass frame
        ls = p.getLinkState(r.body, link, computeForwardKinematics=True, physicsClientId=r.cid)
        gpos, gorn = ls[0], ls[1]
        opos, oorn = p.getBasePositionAndOrientation(body, physicsClientId=r.cid)
        inv_pos, inv_orn = p.invertTransform(gpos, gorn)
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, opos, oorn)
        cid = p.createConstraint(r.body, link, body, -1, p.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                                 parentFrameOrientation=rel_orn, physicsClientId=r.cid)
        p.changeConstraint(cid, maxForce=60, physicsClientId=r.cid)
        self.held[side] = Grasp(name, cid)

    def release(self, side: str) -> None:
        g = self.held.pop(side, None)
        if g is not None:
            p.removeConstraint(g.constraint, physicsClientId=self.robot.cid)

    def holding(self, side: str) -> str | None:
        g = self.held.get(side)
        return g.name if g else None
