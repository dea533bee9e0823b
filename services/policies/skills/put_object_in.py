"""put_object_in: carry the held piece to a place from the Percept and release it there.

Places: ``assembly_area``, ``storage_area``, ``basket`` (flat areas or a container:
the piece is released above their top), or ``green_brick`` (on top of the green brick,
the one nearest the assembly area). In an area the release spot is the free point
farthest from the pieces already there that the arm reaches. Phases: carry -> lower -> release -> retreat, one
tick each when nothing goes wrong; success once the gripper no longer holds the piece and
the retreat straight up reaches the fingers' clearance over its top within the tick's
motion (else the retreat goes on the next tick).
Params: ``place`` (class), ``held_height`` (m, default from the grasp or 0.05), ``object``
(class, optional: with an empty gripper, grasp it first, as show_object does).
"""

from __future__ import annotations

import numpy as np

from motive.regions import AREAS
from services.policies.skills.base import SkillError
from services.policies.skills.grasp_object import GraspFirstSkill
from services.policies.types import Observation, StepResult


class PutObjectIn(GraspFirstSkill):
    name = "put_object_in"
    needs_holding = True

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.place = str(self.params.get("place", self.params.get("target", "storage_area")))
        self.held_height = float(self.params.get("held_height", 0.05))
        self.spot: np.ndarray | None = None  # xy and the top z of what we put it on

    def atomic(self) -> bool:
        return self.phase in ("release", "retreat") or (self.sub is not None and self.sub.atomic())

    def choose_spot(self, obs: Observation) -> np.ndarray:
        if self.place in AREAS:
            area = self.need(obs, self.place)
            c = np.array(area.position, dtype=float)
            # a flat area: the piece's half width and 2.5 cm (4.5 cm in all: a piece stored
            # 3.5 cm in crept to 1 cm from the edge under the nudges of puts beside it and,
            # partly hidden by the arm, read as outside the area); a container (the basket):
            # its walls too (a piece lowered onto a wall stalls the arm)
            margin = 0.06 if self.place == "basket" else 0.045
            half = np.maximum(np.array(area.size[:2], dtype=float) / 2 - margin, 0.0)
            others = [np.array(o.position[:2]) for o in obs.objects()
                      if o.cls not in AREAS and o.track_id != area.track_id
                      and np.all(np.abs(np.array(o.position[:2]) - c[:2]) <= half + 0.05)]
            cands = []
            # an 11 x 11 grid (1 cm apart in the storage area): a 5 x 5 one (2.6 cm) chose
            # the middle of four stored pieces, 5.6 cm from the nearest where a spot 6.6 cm
            # from all lay 2 cm away, and the piece lowered there knocked one over
            for gx in np.linspace(-1, 1, 11):
                for gy in np.linspace(-1, 1, 11):
                    p = c[:2] + np.array([gx, gy]) * half
                    d = min((float(np.linalg.norm(p - o)) for o in others), default=1.0)
                    d -= 0.01 * float(np.linalg.norm(p - c[:2]))  # prefer the centre among equals
                    cands.append((-d, len(cands), p))
            cands.sort(key=lambda t: (t[0], t[1]))
            # the free spot farthest from the pieces there that the arm can reach (a corner
            # of the basket, far to the left, is out of the right arm's reach with a piece)
            for _, _, p in cands:
                spot = np.array([p[0], p[1], c[2]])
                if self._reachable(spot):
                    return spot
            return np.array([cands[0][2][0], cands[0][2][1], c[2]])
        objs = obs.objects(self.place)
        if not objs:
            raise SkillError(f"place {self.place} not perceived")
        ref = obs.nearest("assembly_area")
        if ref is not None:
            o = min(objs, key=lambda o: float(np.linalg.norm(np.array(o.position[:2]) - np.array(ref.position[:2]))))
        else:
            o = obs.nearest(self.place)
        return np.array(o.position, dtype=float)

    def _reachable(self, spot: np.ndarray) -> bool:
        """Both the carry and the release point over ``spot`` have an IK solution."""
        saved, self.spot = self.spot, spot
        try:
            pts = [self.release_point(), self.carry_point(None)]
        finally:
            self.spot = saved
        for q in pts:
            if not (self.kin.reachable(tuple(q), 0.0) or self.kin.reachable(tuple(q), np.pi)):
                return False
        return True

    def release_point(self) -> np.ndarray:
        assert self.spot is not None
        z = self.spot[2] + self.held_height / 2 + self.cfg.release_clearance
        return np.array([self.spot[0], self.spot[1], z])

    def carry_point(self, obs: Observation | None) -> np.ndarray:
        assert self.spot is not None
        z = max(self.release_point()[2] + self.cfg.approach_height, self.spot[2] + self.cfg.carry_height)
        return np.array([self.spot[0], self.spot[1], z])

    def _step(self, obs: Observation) -> StepResult:
        if self.phase == "start" and not obs.holding and self.params.get("object"):
            self.start_grasp(self.params["object"])
        if self.phase == "grasp":
            res = self.step_grasp(obs)
            if res.result != "success":
                return res
            if "held_height" not in self.params and self.held.get("size"):
                self.held_height = float(self.held["size"][2])
            self.set_phase("start")
            return self.running(res.action, "grasped")
        if self.phase == "start":
            if not obs.holding:
                raise SkillError("nothing in the gripper to put")
            self.spot = self.choose_spot(obs)
            self.set_phase("carry")
            self._carry = self.carry_point(obs)
            return self.running(self.move(obs, self._carry, gripper="close"))
        if self.phase == "carry":
            if not obs.holding:
                return self.failure(self.hold(obs, "open"), "dropped the piece while carrying")
            if self.arrived(obs):
                self.set_phase("lower")
                return self.running(self.move(obs, self.release_point(), gripper="close", fine=True))
            return self.running(self.move(obs, self._carry, gripper="close"))
        if self.phase == "lower":
            if self.arrived(obs):
                self.set_phase("release")
                return self.running(self.hold(obs, gripper="open"))
            return self.running(self.move(obs, self.release_point(), gripper="close", fine=True))
        if self.phase == "release":
            if obs.holding and self.phase_ticks <= self.cfg.close_ticks:
                return self.running(self.hold(obs, gripper="open"))
            if obs.holding:
                return self.failure(self.hold(obs, "open"), "gripper did not release")
            # released: the retreat straight up starts with this tick's motion
            self.set_phase("retreat")
            # the fingertips clear the piece's top by approach_height
            self._up = self.release_point() + np.array([0, 0, self.held_height / 2 + self.cfg.approach_height])
            return self.retreat(obs, self._up, f"put in {self.place}")
        if self.phase == "retreat":
            return self.retreat(obs, self._up, f"put in {self.place}")
        raise SkillError(f"unknown phase {self.phase}")
