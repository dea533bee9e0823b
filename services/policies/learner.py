"""The policy of a virtual goal: follow (and learn on-line) its expected-utility model.

Each tick: the sample (distance to the goal's object, gripper speed) is added to the
model's trace, closed as reached when the motivation service reports the goal achieved
(or, without motivation, when the world model was surprised by the goal's object);
a few SGD steps; then N candidate tool targets around the object and around the tool
are predicted kinematically (next distance, next speed) and the one of highest expected
utility is executed, with an exploration rate that falls as the goal is reached more
often. For a push the fingers are closed; otherwise they stay open and the executive's
close-gripper reflex does the grasping. Push candidates lie on lines through the object
towards the middle of the workspace; other candidates include points over the object and,
once the tool is over it, down between the open fingers (grasping from above). Paths that
could push an object other than towards the middle are not used, so objects stay in
reach (and in view) while a skill is practised. If the goal's object is not perceived
(the arm may hide it from the ceiling camera) or no candidate is reachable, the arm goes
back to the ready pose, which uncovers the table.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np

from motive.messages import WorldModelError
from motive.messages.ltm import Policy
from services.policies.exploration import object_middle, pushes_outward, swings
from services.policies.kinematics import ArmKinematics, IKError
from services.policies.types import Action, Observation, StepResult
from services.policies.utility import UtilityModel


class UtilityLearner:
    def __init__(self, kin: ArmKinematics, goal_id: str, goal: Any, cfg: Any, seed: int = 0) -> None:
        self.kin = kin
        self.goal_id = goal_id
        target = dict(getattr(goal, "target", {}) or {})
        self.cls = str(target.get("object", ""))
        # the kind of effect (from the motivation's effect detector): a push is made with the
        # fingers closed; for anything else the fingers stay open and the reflex closes them
        self.effect = str(target.get("effect", ""))
        self.policy_id = f"um_{goal_id}"
        self.um = UtilityModel(self.policy_id, goal_id, seed=seed)
        self.cfg = cfg
        self.rng = random.Random(seed)
        self.n_candidates = 25
        self.max_step = 0.15
        self.max_ik = 6  # IK attempts per tick
        self.steps = 0
        self._stored_at = 0
        self.last_u = 0.0
        self.last_tick = -10**9
        # middle of the workspace (the explorer's ranges): objects are pushed towards it
        ex = cfg.explore
        self.centre = np.array(ex.centre())
        self.ranges = ([ex.x_range[0] - 0.1, ex.x_range[1] + 0.1], [ex.y_range[0] - 0.1, ex.y_range[1] + 0.1])

    def _object(self, obs: Observation):
        if self.cls:
            return obs.nearest(self.cls)  # never another class: that is not this goal's object
        if obs.percept is not None and obs.percept.focus >= 0:
            o = obs.track(obs.percept.focus)
            if o is not None and not self.cls:
                self.cls = o.cls
            return o
        return None

    def features(self, obs: Observation) -> tuple[float, float] | None:
        o = self._object(obs)
        if o is None:
            return None
        return self.distance(obs, o), obs.tool_speed

    @staticmethod
    def distance(obs: Observation, o) -> float:
        """From the tool tip (our own FK) to the object's middle (its perceived top centre,
        half its height down): 0 = between the pads, where the candidates are measured to."""
        return float(np.linalg.norm(object_middle(o) - obs.tool))

    def watch(self, obs: Observation, achieved: bool) -> None:
        """A sample of a tick in which another policy ran (off-policy, the robot's own)."""
        f = self.features(obs)
        if f is None:
            return
        self.um.observe(f[0], f[1], achieved)
        if self.um.samples:
            self.um.train(steps=5)

    def step(self, obs: Observation, achieved: bool, wm: WorldModelError | None) -> StepResult:
        self.steps += 1
        self.last_tick = obs.tick
        o = self._object(obs)
        if o is None:
            return StepResult(self._uncover(obs), "search", "running",
                              f"object {self.cls or 'in focus'} not perceived")
        mid = object_middle(o)
        d = self.distance(obs, o)
        reached = achieved
        if obs.motivation is None and wm is not None and wm.error > 0.5:
            reached = True
        self.um.observe(d, obs.tool_speed, reached)
        self.um.train(steps=10)
        # candidates: around the object (at its mid height and above it) and around the tool
        cands = []
        table = mid[2] - 0.5 * o.size[2]
        inward = self.centre - mid[:2]
        th0 = float(np.arctan2(inward[1], inward[0])) if np.linalg.norm(inward) > 0.05 else None
        for _ in range(self.n_candidates):
            r = self.rng.random()
            if self.effect == "push" and r < 0.6:
                # along a line through the object, low over the table: behind it, at it, beyond it
                # (the line points to the middle of the workspace, within +-0.8 rad)
                th = self.rng.uniform(-np.pi, np.pi) if th0 is None else th0 + self.rng.uniform(-0.8, 0.8)
                u = np.array([np.cos(th), np.sin(th), 0.0])
                t = mid + u * self.rng.uniform(-0.10, 0.06)
                t[2] = table + self.rng.uniform(0.008, 0.02)
            elif r < 0.3:
                # onto the object from above: over it while the tool is off to the side, down
                # between the open fingers once the tool is over it
                over = float(np.linalg.norm(obs.tool[:2] - mid[:2])) < 0.025
                t = mid + np.array([self.rng.gauss(0.0, 0.01), self.rng.gauss(0.0, 0.01),
                                    self.rng.uniform(0.0, 0.03) if over else self.rng.uniform(0.03, 0.08)])
            elif r < 0.6:
                t = mid + np.array([self.rng.uniform(-0.06, 0.06), self.rng.uniform(-0.06, 0.06),
                                    self.rng.uniform(0.0, 0.08)])
            else:
                t = obs.tool + np.array([self.rng.uniform(-1, 1) for _ in range(3)]) * self.max_step
            step = t - obs.tool
            n = float(np.linalg.norm(step))
            if n > self.max_step:
                t = obs.tool + step / n * self.max_step
            cands.append(self._bounded(t, table))
        # the gradient step: move so that distance and speed change along +dU
        g = self.um.gradient(d, obs.tool_speed)
        toward = (mid - obs.tool) / max(1e-6, float(np.linalg.norm(mid - obs.tool)))
        mag = float(np.clip(-g[0] * 0.1 + g[1] * 0.05, -self.max_step, self.max_step))
        cands.append(self._bounded(obs.tool + toward * max(0.03, abs(mag)) * (1 if mag >= 0 else -1), table))
        preds = [(float(np.linalg.norm(mid - t)), float(np.linalg.norm(t - obs.tool))) for t in cands]
        explore = max(0.05, 0.5 / (1 + self.um.reached))
        order = [self.um.choose(preds, explore)]
        order += [int(i) for i in np.argsort(-self.um.value(np.array([p[0] for p in preds]),
                                                            np.array([p[1] for p in preds])))]
        order = [k for k in dict.fromkeys(order) if not pushes_outward(obs, cands[k], tuple(self.centre))]
        for k in order[: self.max_ik]:  # bounded: a failing IK costs tens of ms
            try:
                res = self.kin.ik(cands[k], 0.0, seed=obs.q)
            except IKError:
                continue
            if swings(obs, res.q, cands[k], table):
                continue  # another arm posture near the table: the swing would sweep it
            self.last_u = float(self.um.value(*preds[k])[0])
            act = Action(arm=res.q, speed=0.5, tool_target=cands[k],
                         gripper=self._fingers(obs))
            return StepResult(act, "learn", "running",
                              f"U={self.last_u:.2f} samples={len(self.um.samples)} reached={self.um.reached}")
        return StepResult(self._uncover(obs), "learn", "running", "no reachable candidate")

    def _bounded(self, t: np.ndarray, table: float) -> np.ndarray:
        """Inside the workspace (the explorer's ranges and 0.1 m around them: an object may
        lie just outside them) and at most 0.2 m above the table."""
        t = t.copy()
        if self.ranges is not None:
            t[0] = min(max(t[0], self.ranges[0][0]), self.ranges[0][1])
            t[1] = min(max(t[1], self.ranges[1][0]), self.ranges[1][1])
        t[2] = min(max(t[2], table + 0.008), table + 0.20)
        return t

    def _fingers(self, obs: Observation) -> str | None:
        """Closed for a push (kept open while something is still between them: closing would
        grasp it, e.g. right after the reflex let go of it); otherwise open (after a push, or
        a catch that failed and is not between the pads any more), so the reflex can close
        them on the object."""
        if obs.holding:
            return None
        if self.effect == "push":
            return "open" if obs.between_pads and obs.gripper_open else "close"
        if not obs.gripper_open and not obs.between_pads:
            return "open"
        return None

    def _uncover(self, obs: Observation) -> Action:
        """Back to the ready pose (open), where the arm hides little of the table."""
        return Action(arm=self.kin.ready.copy(), speed=0.5, tool_target=self.kin.ready_pos.copy(),
                      gripper="open" if not obs.holding and not obs.gripper_open else None)

    def store(self, knowledge: Any) -> None:
        """Put the model (with its curve) and its policy in LTM."""
        if knowledge is None:
            return
        knowledge.put_model(self.um.to_model(name=f"utility model of {self.goal_id}", policy=self.policy_id))
        knowledge.put_policy(Policy(id=self.policy_id, name=f"follow {self.um.id}", skill="utility_model",
                                    params={"object": self.cls}, model_id=self.um.id,
                                    doc=f"learned on-line for goal {self.goal_id}"))
        self._stored_at = self.um.updates
