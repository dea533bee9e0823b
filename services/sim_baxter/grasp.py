"""Physical grasping: a fixed constraint between the gripper and an object, made ONLY
when the gripper is closing, both fingers touch the same piece from its sides (contact
normals along the line between the fingers: ``PINCH_COS``), that piece is graspable by
size, it lies between the fingers (the finger tips reach at least ``TIPS_DOWN`` below its
top along the approach axis) and the fingers closed onto it (not forced apart by it: the
opening at most ``SPREAD`` above its lowest since the closing began); released when the
gripper opens.

Closed fingers driven down onto a piece touch it with both tips, or spread around it as it
wedges between them; closed fingers pushing a piece face-on touch it with both fingers from
one side: no grasp. Measured (bootstrap seeds 4 and 7, session 8): all 5 reaches
of a grasp goal were the push learner's closed fingers brought down onto the green brick,
which spread them to an opening of 0.04-0.3. Over bootstrap seeds 1-10, 58 of 122 grasps
were made by fingers closed the tick before; with the tips and spread rules alone 14 of 76
were left, face-on pushes (session 8).
In tests/sim_baxter/test_motion.py a grasp from above holds the green brick's (4 cm) centre
0.133 m along the approach axis (the tips end at 0.136); closed tips pressed onto its top
touched it with its centre at 0.158 (its top 1.5 mm past the tips).

The finger tips' gap is 0.026 m closed and 0.058 m open (robot.FINGER_CLOSED): an object
narrower than 0.026 m is never touched by both fingers and slips; one wider than 0.056 m
is not graspable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from services.sim_baxter.robot import PAD_END, Robot
from services.sim_baxter.world import Obj, World

MIN_WIDTH = 0.028  # m: narrowest object that can be grasped (closed tip gap 0.026 m)
MAX_WIDTH = 0.056  # m: widest (open tip gap 0.058 m)
TIPS_DOWN = 0.006  # m: how far below a grasped piece's top the finger tips reach at least
# a finger's contact pinches when its normal is within 45 deg of the line between the fingers
# (about the pads' friction cone)
PINCH_COS = 0.7
SPREAD = 0.02  # opening (0-1) the fingers may be pushed back while closing onto a piece


@dataclass
class Grasp:
    name: str  # the object the constraint holds
    constraint: int


class Grasper:
    def __init__(self, world: World, robot: Robot) -> None:
        self.world, self.robot = world, robot
        self.held: dict[str, Grasp] = {}
        self._closed_to: dict[str, float] = {}  # side -> the lowest opening of this closing

    def _touching(self, side: str) -> tuple[set[int], set[int]]:
        """Bodies pinched by the left and by the right finger (incl. tips) of ``side``: touched
        with a contact normal along the line between the fingers (``PINCH_COS``)."""
        r = self.robot
        lj, rj = (r.joints[n].index for n in r.fingers[side])
        prefix = r.fingers[side][0][:2]
        ltip, rtip = r.link[f"{prefix}gripper_l_finger_tip"], r.link[f"{prefix}gripper_r_finger_tip"]
        left, right = set(), set()
        contacts = p.getContactPoints(bodyA=r.body, physicsClientId=r.cid)
        if not contacts:
            return left, right
        _, _, across = r.gripper_axis(side)  # the closing axis: the line between the fingers
        for cp in contacts:
            if abs(float(np.dot(cp[7], across))) < PINCH_COS:
                continue  # from above (tips on its top) or face-on (a push), not a pinch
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
            self._closed_to.pop(side, None)
            if g is not None:
                self.release(side)
            return None
        opening = self.robot.opening(side)
        lowest = self._closed_to[side] = min(opening, self._closed_to.get(side, opening))
        if g is None and opening > lowest + SPREAD:
            return None  # forced apart by what is between them, not closed onto it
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
            if not MIN_WIDTH <= width <= MAX_WIDTH or not self._between_fingers(side, obj):
                continue
            self._attach(side, obj.name, obj.body)
            return obj.name
        return None

    def _between_fingers(self, side: str, obj: Obj) -> bool:
        """Do the finger tips reach ``TIPS_DOWN`` or more below the piece's top (its centre
        less half its height along the approach axis)?"""
        base, approach, _ = self.robot.gripper_axis(side)
        pos, _ = p.getBasePositionAndOrientation(obj.body, physicsClientId=self.robot.cid)
        top = float(np.dot(np.asarray(pos) - base, approach)) - 0.5 * float(obj.size[2])
        return top <= PAD_END - TIPS_DOWN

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
