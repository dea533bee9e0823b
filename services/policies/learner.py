"""The policy of a virtual goal: follow (and learn on-line) its expected-utility model.

Each tick: the sample (distance to the goal's object, gripper speed) is added to the
model's trace, closed as reached when the motivation service reports the goal achieved
(or, without motivation, when the world model was surprised by the goal's object); no
sample while the gripper holds what it caught (the effect goes on, nothing is reached) nor
in the two ticks after it let go, nor while the object is only remembered (hidden by the
arm: :meth:`UtilityLearner.samples_now`); a few SGD steps; then N candidate tool targets
are predicted kinematically (next distance, next speed) and the one of highest expected
utility is executed, with an exploration rate that falls as the goal is reached more often
(until the first reach every candidate is random: the model knows nothing yet). The
candidates are
parametrised so that following the model's gradient ("closer", and for a grasp "slower")
leads to the effect:

* a push is made with closed fingers; its candidates lie on lines through the object
  towards the middle of the workspace, low over the table (behind it, at it, beyond it),
  or over the start of such a line (behind it, above its top: from the middle's side the
  way there is over the object, not through it);
* for anything else the fingers stay open and the executive's close-gripper reflex does the
  grasping; the candidates approach from above: points over the object, and, once the tool
  is over it, straight down between the fingers; a target near the object but off its
  middle is kept above its top (a low sideways move would knock it over).

Moves near the objects are the skills' straight (fine) steps (``Skill.move``). Paths that
could push an object other than towards the middle are not used, so objects stay in
reach (and in view) while a skill is practised. While the arm is over the object the
last fix of its position from farther away is used (the arm hides part of its blob). If
the goal's object is not perceived (the arm may hide it from the ceiling camera) or no
candidate is reachable, the arm goes back to the ready pose, which uncovers the table.
"""

from __future__ import annotations

import random
from collections import deque
from typing import Any

import numpy as np

from motive.messages import WorldModelError
from motive.messages.ltm import Policy
from services.policies.exploration import object_middle, pushes_outward, swings
from services.policies.kinematics import ArmKinematics, IKError
from services.policies.skills.base import Skill
from services.policies.types import Action, Observation, StepResult
from services.policies.utility import UtilityModel


class UtilityLearner:
    def __init__(self, kin: ArmKinematics, goal_id: str, goal: Any, cfg: Any, seed: int = 0) -> None:
        self.kin = kin
        self.goal_id = goal_id
        target = dict(getattr(goal, "target", {}) or {})
        self.cls = str(target.get("object", ""))
        # the object whose effect made the goal, or the one in focus; if the goal's predicate
        # names no object (a push: "an object moved") and that one is not perceived for
        # `lost_ticks` ticks, the one in focus then takes its place. Measured (bootstrap seed 3,
        # session 8): a brick swept under the arm's ready pose was not perceived for the push
        # goal's last 50-106 ticks, while its learner waited for it at the ready pose
        self.class_given = bool(self.cls) and self.cls in str(getattr(goal, "predicate", ""))
        self.lost_ticks = 10
        self._perceived_at = -10**9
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
        self.mover = Skill(kin, cfg.skills, {})  # the skills' motions (fine straight steps near objects)
        self._fix: tuple[np.ndarray, list[float], str] | None = None
        # the tool's last positions under this learner: when it moved less than `unstick_step`
        # in `still_ticks` ticks, only moves of at least `unstick_step` are chosen
        self.still_ticks = 4
        self.unstick_step = 0.03  # m
        self._recent: deque[tuple[int, np.ndarray]] = deque(maxlen=self.still_ticks + 1)
        # no sample in the ticks right after the holding sensor went off (the effect's end: the
        # piece let go of lies between the open pads, the arm still): not a state on the way
        # to a reach. Measured (bootstrap seed 5, session 7): such states at distance ~0,
        # speed 0, labelled by the next reach 3-12 ticks later (targets 0-0.3), outweighed the
        # reaches' own (0.02 m, 0 m/s) samples and the grasp model rose with speed
        self.after_holding = 2  # ticks
        self._held_at = -10**9  # the last tick the holding sensor was on
        # ticks a remembered (hidden) object's position is still a sample: 0. Measured on
        # bootstrap seeds 1-7 (session 7): with 0, 6 of 7 learn both skills (seed 2's push
        # model then has no sample at contact: rated slow above fast there); with 3, seed 2's
        # push was not mastered in 800; with no limit, seeds 3 and 5 did not learn both
        self.trust_hidden = 0
        self._seen_at = -10**9  # the last tick the goal's object was seen (pixels > 0)
        # fingers close for a push only this far (m) from the object's footprint or over its top
        self.clear_side = 0.03
        self.clear_above = 0.03

    def _object(self, obs: Observation):
        if self.cls and not self.class_given and obs.tick - self._perceived_at > self.lost_ticks:
            self.cls = ""  # lost: the object in focus now
        if self.cls:
            o = obs.nearest(self.cls)  # never another class: that is not this goal's object
            if o is not None:
                self._perceived_at = obs.tick
            return o
        if obs.percept is not None and obs.percept.focus >= 0:
            o = obs.track(obs.percept.focus)
            if o is not None:
                self.cls = o.cls
                self._perceived_at = obs.tick
            return o
        return None

    @staticmethod
    def distance(obs: Observation, o) -> float:
        """From the tool tip (our own FK) to the object's middle (its perceived top centre,
        half its height down): 0 = between the pads, where the candidates are measured to."""
        return float(np.linalg.norm(object_middle(o) - obs.tool))

    def samples_now(self, obs: Observation, o, achieved: bool) -> bool:
        """Whether this tick is a sample of the goal's trace: always when the goal was reached;
        not while the gripper holds what it caught (the effect goes on) nor for
        ``after_holding`` ticks after it let go (the effect's end); not while the goal's
        object is only remembered (``pixels`` 0: the arm hides it from the ceiling camera)
        for more than ``trust_hidden`` ticks: its distance is then to where it was last
        seen, and the arm that hides it may have moved it. Measured (bootstrap seed 5,
        session 7): a push made while the closing fingers hid the brick was seen only 12
        ticks later, when the arm moved off; meanwhile the learner crept at 6-17 mm/s around
        the remembered place, 6 cm from the brick, and those states were labelled as the
        push's approach (the push model rated slow above fast at contact)."""
        if obs.holding:
            self._held_at = obs.tick
        if o is not None and getattr(o, "pixels", 1) > 0:
            self._seen_at = obs.tick
        if achieved:
            return True
        if obs.holding or obs.tick - self._held_at <= self.after_holding:
            return False
        return o is not None and obs.tick - self._seen_at <= self.trust_hidden

    def watch(self, obs: Observation, achieved: bool) -> None:
        """A sample of a tick in which another policy ran (off-policy, the robot's own)."""
        o = self._object(obs)
        if not self.samples_now(obs, o, achieved) or o is None:
            return
        self.um.observe(self.distance(obs, o), obs.tool_speed, achieved)
        # as many SGD steps as on its own ticks (was 5): the reaches of a goal come as often
        # from another policy (a grasp caught while practising a push) as from its own
        self.um.train(steps=10)

    def step(self, obs: Observation, achieved: bool, wm: WorldModelError | None) -> StepResult:
        self.steps += 1
        self.last_tick = obs.tick
        o = self._object(obs)
        reached = achieved
        if obs.motivation is None and wm is not None and wm.error > 0.5:
            reached = True
        sample = self.samples_now(obs, o, reached)
        if o is None:
            self._fix = None
            return StepResult(self._uncover(obs), "search", "running",
                              f"object {self.cls or 'in focus'} not perceived")
        mid, size = self._fixed(obs, o)
        d = float(np.linalg.norm(mid - obs.tool))
        if sample:
            self.um.observe(d, obs.tool_speed, reached)
        self.um.train(steps=10)
        table = mid[2] - 0.5 * size[2]
        top = mid[2] + 0.5 * size[2]
        if obs.holding:
            # the effect goes on (caught by the reflex, or by fingers closing on it): the arm
            # holds still until the reflex puts the piece down, so it is not carried off
            return StepResult(Action(arm=obs.q.copy(), speed=0.5, tool_target=obs.tool.copy()),
                              "learn", "running", "holding: still until it is put down")
        if (self.effect == "push" and not obs.holding and not obs.between_pads and obs.gripper is not None
                and obs.gripper.opening > 0.1):
            # a push is made with closed fingers: wait until they are (closing fingers that
            # meet the object grasp it), clear of the object: over it they catch it.
            # Measured (bootstrap seed 3, session 8): fingers closed 2.5 cm over a brick's middle
            # caught it, the reflex put it down, and so on, 50 times in 100 ticks
            if self._around(obs, mid, size, top):
                lift = obs.tool.copy()
                lift[2] = top + self.clear_above + 0.01
                try:
                    act = self.mover.move(obs, lift, gripper=None, speed=0.5, fine=True)
                    return StepResult(act, "learn", "running", "lifting clear of the object to close the fingers")
                except IKError:
                    pass
            return StepResult(Action(arm=obs.q.copy(), speed=0.5, gripper="close", tool_target=obs.tool.copy()),
                              "learn", "running", "closing the fingers for a push")
        cands = self._candidates(obs, mid, size, table, top, d)
        preds = [(float(np.linalg.norm(mid - t)), float(np.linalg.norm(t - obs.tool))) for t in cands]
        explore = self.exploration_rate()
        order = [self.um.choose(preds, explore)]
        order += [int(i) for i in np.argsort(-self.um.value(np.array([p[0] for p in preds]),
                                                            np.array([p[1] for p in preds])))]
        order = [k for k in dict.fromkeys(order) if not pushes_outward(obs, cands[k], tuple(self.centre))]
        # standing still does not reach the goal: a model that rates "slow" high (a grasp) may
        # rate creeping in place above every move (measured, seed 3: the tool stayed within
        # 1-10 mm/s for 60 ticks 4 cm from the brick, U 0.35). When it moved less than
        # `unstick_step` in the last `still_ticks` ticks, the best-rated move of at least
        # `unstick_step` is taken instead
        if self._recent.maxlen != self.still_ticks + 1:
            self._recent = deque(self._recent, maxlen=self.still_ticks + 1)
        self._recent.append((obs.tick, obs.tool.copy()))
        recent = [p for t, p in self._recent if t >= obs.tick - self.still_ticks]  # this learner's own ticks
        if (len(recent) == self.still_ticks + 1
                and max(float(np.linalg.norm(p - obs.tool)) for p in recent) < self.unstick_step):
            moving = [k for k in order if preds[k][1] >= self.unstick_step]
            order = moving or order
        for k in order[: self.max_ik]:  # bounded: a failing IK costs tens of ms
            t = cands[k]
            # near the objects a straight (fine) step, as the skills make it: a position-mode
            # move bends by centimetres and sweeps what it passes
            fine = min(float(obs.tool[2]), float(t[2])) < top + 0.05
            try:
                act = self.mover.move(obs, t, gripper=self._fingers(obs), speed=0.5, fine=fine)
            except IKError:
                continue
            if swings(obs, act.arm, t, table):
                continue  # another arm posture near the table: the swing would sweep it
            self.last_u = float(self.um.value(*preds[k])[0])
            return StepResult(act, "learn", "running",
                              f"U={self.last_u:.2f} samples={len(self.um.samples)} reached={self.um.reached}")
        return StepResult(self._uncover(obs), "learn", "running", "no reachable candidate")

    def _around(self, obs: Observation, mid: np.ndarray, size: list[float], top: float) -> bool:
        """Is the tool where closing fingers would catch the object: within its footprint and
        ``clear_side`` around it, lower than ``clear_above`` over its top?"""
        reach = 0.5 * max(size[0], size[1]) + self.clear_side
        return (float(np.linalg.norm(obs.tool[:2] - mid[:2])) < reach
                and float(obs.tool[2]) < top + self.clear_above)

    def exploration_rate(self) -> float:
        """The chance of a random candidate: falls as the goal is reached more often. A model
        that never saw its goal reached has learned only that nothing reached it (every
        target 0): its argmax is noise, so until the first reach every candidate is taken at
        random. Measured (bootstrap seed 4, session 7): a grasp learner with no reach followed
        such a model (U 0.08 -> 0.01) 5-18 cm from the brick for 150 ticks, never over it,
        and was dropped. A model loaded from LTM (a skill learned before) is followed."""
        if self.um.reached == 0 and not self.um.loaded:
            return 1.0
        return max(0.05, 0.5 / (1 + self.um.reached))

    def _fixed(self, obs: Observation, o) -> tuple[np.ndarray, list[float]]:
        """The object's middle and size; while the arm is over it (it hides part of the blob
        from the ceiling camera and its centroid moves) the last fix from farther away is kept,
        unless the object was seen to move more than that noise (a push)."""
        mid = object_middle(o)
        near = float(np.linalg.norm(obs.tool[:2] - mid[:2])) < self.cfg.skills.occlusion_radius
        if (self._fix is not None and near and self._fix[2] == o.cls
                and float(np.linalg.norm(self._fix[0][:2] - mid[:2])) < 0.04):
            return self._fix[0], self._fix[1]
        self._fix = (mid, list(o.size), o.cls)
        return mid, list(o.size)

    def _candidates(self, obs: Observation, mid: np.ndarray, size: list[float], table: float,
                    top: float, d: float) -> list[np.ndarray]:
        """N candidate tool targets (module docstring) and the step along the model's gradient."""
        cands = []
        inward = self.centre - mid[:2]
        th0 = float(np.arctan2(inward[1], inward[0])) if np.linalg.norm(inward) > 0.05 else None
        xy_off = float(np.linalg.norm(obs.tool[:2] - mid[:2]))
        # over the object, between the open fingers' reach: the way down is straight
        over = xy_off < 0.015 and float(obs.tool[2]) > mid[2] - 0.005
        grasp_z = max(mid[2], table + self.cfg.skills.min_tool_z_above_table)
        push = self.effect == "push"
        for _ in range(self.n_candidates):
            r = self.rng.random()
            if push and r < 0.6:
                # along a line through the object, low over the table: behind it, at it, beyond it
                # (the line points to the middle of the workspace, within +-0.8 rad)
                th = self.rng.uniform(-np.pi, np.pi) if th0 is None else th0 + self.rng.uniform(-0.8, 0.8)
                u = np.array([np.cos(th), np.sin(th), 0.0])
                t = mid + u * self.rng.uniform(-0.10, 0.06)
                t[2] = table + self.rng.uniform(0.008, 0.02)
            elif push and r < 0.75:
                # over the start of such a line (behind the object, 3-7 cm above its top): from
                # the middle's side of the object the way there is over it, not through it
                th = self.rng.uniform(-np.pi, np.pi) if th0 is None else th0 + self.rng.uniform(-0.5, 0.5)
                t = mid - np.array([np.cos(th), np.sin(th), 0.0]) * self.rng.uniform(0.04, 0.10)
                t[2] = top + self.rng.uniform(0.03, 0.07)
            elif push and r < 0.85:
                t = mid + np.array([self.rng.uniform(-0.08, 0.08), self.rng.uniform(-0.08, 0.08),
                                    self.rng.uniform(0.0, 0.08)])
            elif not push and r < 0.4:
                # the approach from above: a point over the object, 1.5-8 cm above its top
                s = self.rng.uniform(0.0, 0.04)
                t = np.array([mid[0] + self.rng.gauss(0.0, s), mid[1] + self.rng.gauss(0.0, s),
                              top + self.rng.uniform(0.015, 0.08)])
            elif not push and r < 0.75 and over:
                # straight down between the open fingers, around the object's middle
                t = np.array([mid[0] + self.rng.gauss(0.0, 0.003), mid[1] + self.rng.gauss(0.0, 0.003),
                              self.rng.uniform(grasp_z, max(grasp_z, float(obs.tool[2]) - 0.01))])
            else:
                t = obs.tool + np.array([self.rng.uniform(-1, 1) for _ in range(3)]) * self.max_step
            step = t - obs.tool
            n = float(np.linalg.norm(step))
            if n > self.max_step:
                t = obs.tool + step / n * self.max_step
            if not push and not (over and r < 0.75):
                t = self._from_above(t, mid, top)
            elif push and r >= 0.6:  # not down onto its top with the fingers closed
                t = self._from_above(t, mid, top, radius=0.5 * max(size[0], size[1]) + 0.025, margin=0.02)
            cands.append(self._bounded(t, table))
        # the gradient step: move so that distance and speed change along +dU (towards the
        # object, or away from it); for a grasp towards the point over it until over it
        g = self.um.gradient(d, obs.tool_speed)
        aim = mid if (push or over) else np.array([mid[0], mid[1], max(float(obs.tool[2]), top + 0.015)])
        toward = (aim - obs.tool) / max(1e-6, float(np.linalg.norm(aim - obs.tool)))
        mag = float(np.clip(-g[0] * 0.1 + g[1] * 0.05, -self.max_step, self.max_step))
        t = obs.tool + toward * max(0.03, abs(mag)) * (1 if mag >= 0 else -1)
        cands.append(self._bounded(t if push or over else self._from_above(t, mid, top), table))
        return cands

    @staticmethod
    def _from_above(t: np.ndarray, mid: np.ndarray, top: float, radius: float = 0.05,
                    margin: float = 0.015) -> np.ndarray:
        """A target near the object (within ``radius``) but off its middle is kept ``margin``
        above the object's top: a grasp comes from above (a low sideways move would knock
        it over), and a push does not come down on it."""
        if float(np.linalg.norm(t[:2] - mid[:2])) < radius and t[2] < top + margin:
            t = t.copy()
            t[2] = top + margin
        return t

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
        return self.mover.to_ready(obs, self.cfg.table_z, speed=0.5,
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
