"""The executive: the selected goal -> a policy -> one tick of motor commands.

Policy choice for the selected goal (``MotivationState.selected_goal``):

1. the goal is unknown in LTM -> failure "goal G unknown in LTM", arm to the safe pose;
2. the goal is already achieved in this percept -> idle (hold);
3. a virtual goal (origin ``virtual``) -> its utility model (section 4.2), learned on-line;
4. the LTM contexts of the goal whose conditions hold now: the policy with the highest
   success rate (Laplace (s+1)/(s+f+2)) among those that reached it at least once and
   did not just fail (a policy that failed waits ``retry_after`` ticks);
5. else the goal's ``target`` hint ``policy`` (designer given);
6. else exploration for novelty (the goals of the novelty drive end here too); when it
   stands in for policies that just failed, it ends once they may be retried
   (``retry_after``), so a goal is not explored for as long as it stays selected, and it
   tries no random Table 2 policies (those are novelty's).

Objects and places of a policy: ``Policy.params`` overlaid with the goal's ``target``
hints (``object``, ``place``, ``to``, ``human``). A hint ``<key>_when_<scalar>`` replaces
``<key>`` while that percept scalar is > 0.5 (for example ``object: green_brick,
object_when_piece_in_assembly_area: orange_brick``). Values may be ``a|b`` lists: the
first class perceived now is used. Then these binding rules (``Executive._bind``):

- ``object: brick``: the orange brick if a green brick lies in the assembly area
  (``piece_in_assembly_area``), else the green one; bricks lying in an area (assembly,
  storage, basket) are not picked; the nearest of the class is taken;
- ``object: assembled_piece``: one outside the storage area when the place is the storage
  area (G7; a stored one is never taken), else one in the storage area if any (G5, G6:
  pieces shown or collected come from it; one already in the basket is not collected
  again); without a place or human (G11, a sub-goal) the
  place is that of the most activated assembled-piece goal of the selected drive; a piece
  to show is one not put back (within ``shown_radius``) after being shown to the humans
  in view (forgotten once nobody has been in view for ``forget_shown_after`` ticks), if
  there is one;
- ``put_object_in`` with an empty gripper grasps ``object`` first; with no ``place`` it
  sets the held piece down on the table (``set_down``, e.g. G10 gripper_is_free), except an
  assembled piece, which goes back into the storage area when one is perceived; an
  orange brick put into the assembly area goes on top of the green brick lying there;
- ``push_object`` pushes ``object`` to ``place`` (as ``to``); ``show_object`` shows to the
  ``human`` role; equal success rates are broken by ``policy_preference``.

Preemption rule (when the selected goal changes while a policy runs):

- every commanded motion is one tick long, so the switch happens at the next tick
  boundary, after the motion of this tick (the atomic motion) has been executed;
- a skill in an atomic phase (closing or releasing the gripper, pressing, lifting a
  fresh grasp) finishes that phase first (at most ``cfg.atomic_ticks`` ticks); showing
  (raise, present) is atomic only against the goals of the drive that started it;
- a held piece is never dropped in mid-air: if the gripper holds something and the new
  policy does not use a held piece (put_object_in, show_object), the executive first
  sets it down on the table below (``set_down``), then switches; the same when a policy
  that needs a free gripper (grasp, push, press) is to start while something is held;
- a piece that has been presented (show_object's present phase) goes back (the put or
  set-down that returns it runs on) before a show starts again: otherwise the goal of
  showing, available as long as a piece is held, had the same piece shown over and over;
- the interrupted policy is reported ``aborted`` with the reason; it is not recorded as
  a failure in the LTM contexts.

Every tick produces a command for the arm (the current position when there is nothing
to do) so that the robot side's watchdog never fires; failures become a status with the
reason and the arm goes to the safe pose. ``step`` never raises.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np

from motive.expr import Expr, ExprError, compile_expr
from motive.messages import PolicyStatus, WorldModelError
from motive.regions import AREAS
from services.policies.exploration import KEEP_OUT, ExploreConfig, Explorer, NoveltyFn
from services.policies.kinematics import ArmKinematics, IKError
from services.policies.learner import UtilityLearner
from services.policies.skills import SKILLS, Skill, SkillConfig
from services.policies.skills.base import in_area
from services.policies.types import Action, Observation, StepResult
from services.policies.world_model import WorldModel, action_vector

log = logging.getLogger("policies.executive")

USES_HELD = ("put_object_in", "show_object", "set_down")
NEEDS_FREE = ("grasp_object", "push_object", "press_object")  # skills that start with a free gripper


def kn_policy_model(knowledge: Any, policy_id: str) -> str:
    """The model id a utility_model policy follows ("" if none)."""
    pol = knowledge.policy(policy_id) if knowledge is not None else None
    return pol.model_id if pol is not None else ""


class ExecutiveConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    skills: SkillConfig = msgspec.field(default_factory=SkillConfig)
    explore: ExploreConfig = msgspec.field(default_factory=ExploreConfig)
    context_scalars: list[str] = msgspec.field(
        default_factory=lambda: ["holding", "human_present", "verifier_present", "collector_present",
                                 "button_present", "basket_present", "piece_in_assembly_area"]
    )  # binarized (> 0.5) into the context of an LTM record; bricks_on_table as > 0
    exploration_goals: list[str] = msgspec.field(default_factory=list)  # goals always served by exploration
    shown_radius: float = 0.04  # m: a stored piece this near where a shown one was put back is that one
    # the pieces shown are forgotten once nobody has been in view for this many ticks (a new
    # visitor has seen nothing); a shorter gap is the head camera missing the human (the
    # raised arm hides the badge while showing), and had the same piece shown again
    forget_shown_after: int = 10
    retry_after: int = 5  # ticks a policy that just failed is not chosen again for the same goal
    atomic_ticks: int = 3  # at most this many ticks to finish an atomic phase before a switch
    reflex: bool = True  # close the gripper when an object is between the pads (while exploring)
    reflex_open_after: int = 2  # reopen after this many ticks if nothing was caught
    release_after: int = 3  # exploring / learning: put a caught piece down after this many ticks
    learn_every: int = 1  # world-model and utility-model updates every N ticks
    store_every: int = 25  # store learning utility models in LTM every N updates
    table_z: float = -0.18  # m, default table height in the base frame
    policy_preference: list[str] = msgspec.field(
        default_factory=lambda: ["press_object", "put_object_in", "grasp_object", "show_object",
                                 "ask_nicely", "push_object", "follow_utility_model", "explore"]
    )  # breaks ties between policies of equal success rate (first wins)


@dataclass
class Running:
    goal: str
    policy: str  # policy id ("explore", "set_down", a LTM policy id, "um:<goal>")
    kind: str  # skill name, "explore" or "utility_model"
    skill: Skill | None
    context: dict[str, float]
    started: int
    achieved: bool = False
    atomic_waited: int = 0
    then: str | None = None  # goal to switch to after a set_down
    sub_policy: str = ""  # exploration: the random policy being tried
    retry_at: int = -1  # exploration standing in for policies that just failed: try them again then
    drive: str = ""  # the drive that selected the goal when the policy started


@dataclass
class TickOutput:
    action: Action
    statuses: list[PolicyStatus] = field(default_factory=list)
    world_model: WorldModelError | None = None
    step_ms: float = 0.0


class Executive:
    def __init__(self, cfg: ExecutiveConfig, kin: ArmKinematics, knowledge: Any = None,
                 novelty: NoveltyFn | None = None) -> None:
        self.cfg = cfg
        self.kin = kin
        self.knowledge = knowledge  # services.policies.knowledge.Knowledge or None (no LTM)
        self.explorer = Explorer(kin, cfg.explore, novelty)
        self.world_model = WorldModel()
        self.learners: dict[str, UtilityLearner] = {}
        self.current: Running | None = None
        self.failed_at: dict[tuple[str, str], int] = {}
        self.held: dict[str, Any] = {}
        self.reflex_closed: int = -1
        self.holding_since: int = -1
        self.gripper_cmd: str | None = None
        self._prev: tuple[Observation, Action] | None = None
        # the world model's learning step of the last tick, run by learn_pending() once the
        # tick is acknowledged (off the lockstep's critical path) or else by the next step
        self._pending_learn: tuple[np.ndarray, ...] | None = None
        self._stepped = ""  # the virtual goal whose learner ran this tick
        # pieces shown to the humans in view: where each was put back (xy), so that the next
        # show picks another stored piece (forgotten once nobody is in view)
        self.shown_xy: list[np.ndarray] = []
        self._reach_cache: dict[tuple[float, float, float], bool] = {}
        self._exprs: dict[str, Expr] = {}  # compiled LTM context conditions
        self._holding_shown = False
        self._nobody_since = -1  # tick since which no human has been in view (-1: someone is)
        self.stats = {"ticks": 0, "errors": 0, "successes": 0, "failures": 0, "aborted": 0}

    # --- helpers ----------------------------------------------------------------------
    def context(self, obs: Observation) -> dict[str, float]:
        ctx = {n: 1.0 if obs.scalar(n) > 0.5 else 0.0 for n in self.cfg.context_scalars}
        ctx["bricks_on_table"] = 1.0 if obs.scalar("bricks_on_table") > 0 else 0.0
        return ctx

    def _status(self, obs: Observation, run: Running | None, res: StepResult | None,
                result: str | None = None, reason: str | None = None) -> PolicyStatus:
        return PolicyStatus(
            tick=obs.tick, policy=run.policy if run else "", goal_id=run.goal if run else "",
            phase=res.phase if res else "", result=result or (res.result if res else "idle"),
            reason=reason if reason is not None else (res.reason if res else ""),
            progress=float(res.progress) if res else 0.0,
        )

    def _params(self, goal: Any, policy_params: dict[str, Any], obs: Observation) -> dict[str, Any]:
        params = dict(policy_params)
        hints = dict(goal.target) if goal is not None else {}
        for k, v in list(hints.items()):
            if "_when_" in k:
                continue
            params[k] = v
        for k, v in hints.items():
            if "_when_" in k:
                base, scalar = k.split("_when_", 1)
                if obs.scalar(scalar) > 0.5:
                    params[base] = v
        for k in ("object", "place"):
            v = params.get(k)
            if isinstance(v, str) and "|" in v:
                opts = v.split("|")
                params[k] = next((o for o in opts if obs.objects(o)), opts[0])
        params.pop("policy", None)
        return params

    def _bind(self, skill: str, params: dict[str, Any], obs: Observation) -> tuple[str, dict[str, Any]]:
        """Domain rules that turn the LTM's hints into concrete skill parameters (documented above)."""
        params = dict(params)
        held = str(self.held.get("cls", ""))
        obj = params.get("object")
        if obj == "brick" and not (skill in ("put_object_in",) and obs.holding):
            order = (["orange_brick", "green_brick"] if obs.scalar("piece_in_assembly_area") > 0.5
                     else ["green_brick", "orange_brick"])
            o = self._pick(obs, order, avoid_inside=True)
            params["object"] = o.cls if o is not None else order[0]
            params["avoid_areas"] = list(AREAS)  # a lost track is never replaced by a brick in an area
            if o is not None:
                params["track_id"] = o.track_id
        elif obj == "assembled_piece" and not (skill == "put_object_in" and obs.holding):
            place = params.get("place")
            showing = skill == "show_object"
            if place is None and "human" not in params:
                place = self._served_place(obs)  # a bare sub-goal (G11): the place of the goal it serves
                showing = place == ""  # it serves a show (G6): take a piece not shown yet
            pieces = obs.objects("assembled_piece")
            pieces = [o for o in pieces if self._reachable(o)] or pieces
            if place == "storage_area":  # to be stored: never one that already is
                pref = [o for o in pieces if in_area(obs, o) != "storage_area"]
                params["avoid_areas"] = ["storage_area"]
            else:  # shown or collected: a stored one if there is one, never one already there
                pieces = [o for o in pieces if not place or in_area(obs, o) != place]
                pref = [o for o in pieces if in_area(obs, o) == "storage_area"] or pieces
                if place:
                    params["avoid_areas"] = [place]
                if showing:  # one not shown yet to the humans in view, if any
                    pref = [o for o in pref if not self._was_shown(o)] or pref
            if pref:
                params["track_id"] = pref[0].track_id
        if skill == "put_object_in":
            place = params.get("place", "")
            if not place and obs.holding and held == "assembled_piece" and obs.objects("storage_area"):
                place = params["place"] = "storage_area"  # a shown piece goes back where pieces are kept
            if not place:
                return "set_down", {"table_z": self.cfg.table_z,
                                    "held_height": float(self.held.get("size", [0, 0, 0.05])[2])}
            if place == "assembly_area" and (held == "orange_brick" or (not obs.holding and params.get("object")
                                                                        == "orange_brick")):
                greens = [o for o in obs.objects("green_brick") if in_area(obs, o) == "assembly_area"]
                if greens:
                    params["place"] = "green_brick"  # assembling: the orange goes on the green one
            if obs.holding:
                params.pop("object", None)
                params.pop("track_id", None)
        if skill == "push_object" and "to" not in params and params.get("place"):
            params["to"] = params.pop("place")
        if skill == "show_object" and "human" in params:
            params.setdefault("role", params.pop("human"))
        return skill, params

    def _served_place(self, obs: Observation) -> str | None:
        """The place of the most activated goal of the selected drive that moves an assembled
        piece somewhere (storage, basket) or shows it (''), available ones first; None when
        there is none."""
        mot, kn = obs.motivation, self.knowledge
        if mot is None or kn is None:
            return None
        best, best_a = None, (False, -999, -1.0)
        for ga in mot.goals:
            g = kn.goal(ga.goal_id)
            if (ga.drive != mot.selected_drive or g is None or g.target.get("object") != "assembled_piece"
                    or not ({"place", "human"} & set(g.target))):
                continue
            # an available goal first, then the one with fewer unmet contexts: G5 (basket) and
            # G6 (show) share the human drive's activation and both wait for a piece in the
            # gripper; the one whose operator is there has only that context unmet
            key = (ga.available, -self._unmet_contexts(g, obs), ga.activation)
            if key > best_a:
                best, best_a = g, key
        return None if best is None else best.target.get("place", "")

    def _unmet_contexts(self, goal: Any, obs: Observation) -> int:
        """How many of the goal's LTM context conditions do not hold in this percept."""
        env = obs.percept.scalars if obs.percept is not None else {}
        n = 0
        for c in goal.contexts:
            try:
                ex = self._exprs.get(c.expr)
                if ex is None:
                    ex = self._exprs[c.expr] = compile_expr(c.expr)
                n += not ex.truth(env)
            except (ExprError, KeyError):
                n += 1
        return n

    def _reachable(self, o: Any) -> bool:
        """The arm reaches the pre-grasp point over the object (gripper pointing down, either
        yaw); answers are cached on a 1 cm grid (a failed IK search costs tens of ms)."""
        x, y, z = (float(v) for v in o.position[:3])
        top = z + float(o.size[2]) / 2 if len(o.size) > 2 else z
        p = (round(x, 2), round(y, 2), round(top + self.cfg.skills.approach_height, 2))
        ok = self._reach_cache.get(p)
        if ok is None:
            ok = self.kin.reachable(p, 0.0) or self.kin.reachable(p, np.pi)
            if len(self._reach_cache) > 4096:
                self._reach_cache.clear()
            self._reach_cache[p] = ok
        return ok

    def _pick(self, obs: Observation, classes: list[str], avoid_inside: bool):
        """The nearest object of the first class that has one (outside the areas if asked),
        preferring those the arm can reach (a brick pushed to the far edge of the table is
        not chosen while another one will do)."""
        for c in classes:
            objs = [o for o in obs.objects(c) if not (avoid_inside and in_area(obs, o))]
            objs = [o for o in objs if self._reachable(o)] or objs
            if objs:
                return min(objs, key=lambda o: float(np.linalg.norm(np.array(o.position[:2]) - obs.tool[:2])))
        return None

    def _choose_policy(self, goal_id: str, goal: Any, obs: Observation) -> tuple[str, str, dict] | None:
        """(policy id, skill, params) for a goal, or None for exploration."""
        kn = self.knowledge
        now = self.context(obs)
        best, best_score = None, -1.0
        if kn is not None:
            from services.policies.knowledge import context_matches

            for c in kn.contexts_for(goal_id):
                if c.successes < 1 or not context_matches(c.conditions, now):
                    continue
                if obs.tick - self.failed_at.get((goal_id, c.policy), -10**9) < self.cfg.retry_after:
                    continue
                score = (c.successes + 1) / (c.successes + c.failures + 2)
                pref = self.cfg.policy_preference
                score += 1e-6 * (len(pref) - pref.index(c.policy)) if c.policy in pref else 0.0
                if score > best_score and kn.policy(c.policy) is not None:
                    best, best_score = c.policy, score
        if best is None and goal is not None and goal.target.get("policy"):
            pid = goal.target["policy"]
            if obs.tick - self.failed_at.get((goal_id, pid), -10**9) >= self.cfg.retry_after:
                best = pid
        if best is None:
            return None
        pol = kn.policy(best) if kn is not None else None
        skill = pol.skill if pol is not None else best
        params = self._params(goal, pol.params if pol is not None else {}, obs)
        return best, skill, params

    def _start(self, goal_id: str, obs: Observation) -> tuple[Running | None, PolicyStatus | None]:
        ctx = self.context(obs)
        if goal_id == "" :
            return None, None
        goal = self.knowledge.goal(goal_id) if self.knowledge is not None else None
        if goal_id in self.cfg.exploration_goals:
            return Running(goal_id, "explore", "explore", None, ctx, obs.tick), None
        if goal is None:
            return None, PolicyStatus(tick=obs.tick, policy="", goal_id=goal_id, phase="",
                                      result="failure", reason=f"goal {goal_id} unknown in LTM")
        if goal.origin == "virtual":
            lr = self.learners.get(goal_id)
            if lr is None:
                lr = self.learners[goal_id] = UtilityLearner(self.kin, goal_id, goal, self.cfg)
            return Running(goal_id, lr.policy_id, "utility_model", None, ctx, obs.tick), None
        chosen = self._choose_policy(goal_id, goal, obs)
        if chosen is None:
            run = Running(goal_id, "explore", "explore", None, ctx, obs.tick)
            waits = [t + self.cfg.retry_after for (g, _), t in self.failed_at.items()
                     if g == goal_id and t + self.cfg.retry_after > obs.tick]
            if waits:  # the goal's policies failed just now: explore until one may be retried
                run.retry_at = min(waits)
            return run, None
        pid, skill, params = chosen
        if skill in SKILLS:
            skill, params = self._bind(skill, params, obs)
        if skill == "explore":
            return Running(goal_id, pid, "explore", None, ctx, obs.tick), None
        if skill == "utility_model":
            if goal_id not in self.learners and goal.origin != "virtual":
                lr = self._load_learner(goal_id, goal, kn_policy_model(self.knowledge, pid))
                if lr is None:
                    return Running(goal_id, "explore", "explore", None, ctx, obs.tick), None  # no model yet
            lr = self.learners.get(goal_id)
            if lr is None:
                lr = self.learners[goal_id] = UtilityLearner(self.kin, goal_id, goal, self.cfg)
            return Running(goal_id, pid, "utility_model", None, ctx, obs.tick), None
        cls = SKILLS.get(skill)
        if cls is None:
            return None, PolicyStatus(tick=obs.tick, policy=pid, goal_id=goal_id, phase="", result="failure",
                                      reason=f"policy {pid}: unknown skill {skill}")
        if skill == "put_object_in" and "held_height" not in params and self.held.get("size"):
            params["held_height"] = float(self.held["size"][2])
        if skill == "set_down":
            params.setdefault("table_z", self.cfg.table_z)
        sk = cls(self.kin, self.cfg.skills, params)
        return Running(goal_id, pid, skill, sk, ctx, obs.tick), None

    def _load_learner(self, goal_id: str, goal: Any, model_id: str) -> UtilityLearner | None:
        """A stored utility model (a skill learned earlier) from the LTM, to follow and refine."""
        if not model_id or self.knowledge is None:
            return None
        try:
            from services.policies.utility import UtilityModel

            m = self.knowledge.model(model_id)
            lr = UtilityLearner(self.kin, goal_id, goal, self.cfg)
            lr.um = UtilityModel.from_model(m)
            lr.policy_id = model_id
            pol = self.knowledge.policy(m.policy or model_id)
            if not lr.cls and pol is not None:
                lr.cls = str(pol.params.get("object", ""))
            self.learners[goal_id] = lr
            return lr
        except Exception as exc:  # noqa: BLE001 - the LTM may be away: explore instead
            log.warning("utility model %s not loaded: %s", model_id, exc)
            return None

    def start_skill(self, goal_id: str, policy: str, skill: str, params: dict[str, Any], obs: Observation) -> None:
        """Run a skill directly (tests, benchmarks, designer tools): no LTM involved."""
        sk = SKILLS[skill](self.kin, self.cfg.skills, params)
        self.current = Running(goal_id, policy, skill, sk, self.context(obs), obs.tick)

    def reset_episode(self) -> None:
        """The robot side was reset: drop the running policy and per-episode state."""
        self.current = None
        self.held = {}
        self.reflex_closed = -1
        self._prev = None
        self.shown_xy = []
        self._holding_shown = False
        self._nobody_since = -1

    def safe_action(self, obs: Observation) -> Action:
        return Action(arm=self.kin.ready.copy(), speed=self.cfg.skills.speed, gripper=None)

    # --- the tick ---------------------------------------------------------------------
    def step(self, obs: Observation, goal_id: str | None = None) -> TickOutput:
        """One tick; ``goal_id`` None means the motivation state's selected goal."""
        t0 = time.perf_counter()
        self.stats["ticks"] += 1
        self._stepped = ""
        try:
            out = self._step(obs, goal_id)
            self._watch(obs)
        except Exception as exc:  # noqa: BLE001 - the executive never crashes
            self.stats["errors"] += 1
            log.exception("executive step failed at tick %d", obs.tick)
            self.current = None
            out = TickOutput(self.safe_action(obs), [PolicyStatus(
                tick=obs.tick, policy="", goal_id=goal_id or "", phase="", result="failure",
                reason=f"internal error: {exc!r}")])
        if out.action.arm is None:
            out.action.arm = obs.q.copy()
        if out.action.gripper is not None:
            self.gripper_cmd = out.action.gripper
        self._prev = (obs, out.action)
        out.step_ms = (time.perf_counter() - t0) * 1000
        return out

    def _watch(self, obs: Observation) -> None:
        """Every unretired virtual goal's utility model learns from this tick's sample, also
        while another policy runs (off-policy: the robot's own samples, e.g. a grasp made by
        the reflex while practising a push); the one that ran this tick has its sample."""
        if self.knowledge is not None:
            for g in self.knowledge.virtual_goals():
                if g.id not in self.learners:
                    self.learners[g.id] = UtilityLearner(self.kin, g.id, g, self.cfg)
        achieved = set(obs.motivation.achieved) if obs.motivation is not None else set()
        retired = self.knowledge.retired_ids() if self.knowledge is not None else set()
        for gid, lr in self.learners.items():
            if gid != self._stepped and gid not in retired:
                lr.watch(obs, gid in achieved)

    def learn_pending(self) -> None:
        """The world model's SGD step on the last tick's sample. Nothing of a tick's decision
        reads the weights after its prediction, so the service runs this after acknowledging
        the tick (while the simulator integrates the next one); a step that finds it still
        pending runs it first, so the order of updates is the same either way."""
        if self._pending_learn is None:
            return
        sample, self._pending_learn = self._pending_learn, None
        self.world_model.learn(*sample)

    def _learn(self, obs: Observation) -> WorldModelError | None:
        self.learn_pending()
        if self._prev is None:
            return None
        pobs, pact = self._prev
        s0, m0 = self.world_model.state(pobs)
        s1, m1 = self.world_model.state(obs)
        a = action_vector(pobs.tool, pact.tool_target if pact.tool_target is not None else pobs.tool,
                          (pact.gripper or self.gripper_cmd) == "close")
        pred = self.world_model.predict(pobs.tool, s0, m0, a)
        valid = m0 & m1
        err = self.world_model.error(pred, s1, valid)
        self.world_model.errors.append(err)
        if obs.tick % max(1, self.cfg.learn_every) == 0:
            self._pending_learn = (pobs.tool, s0, m0, a, s1, m1)
        names = [n for n, v in zip(self.world_model.variables, valid, strict=True) if v]
        return WorldModelError(tick=obs.tick, model_id=self.world_model.id, error=err, variables=names,
                               predicted=[float(p) for p, v in zip(pred, valid, strict=True) if v],
                               actual=[float(p) for p, v in zip(s1, valid, strict=True) if v])

    def _step(self, obs: Observation, goal_id: str | None) -> TickOutput:
        wm = self._learn(obs)
        mot = obs.motivation
        if goal_id is None:
            goal_id = mot.selected_goal if mot is not None else ""
        achieved = set(mot.achieved) if mot is not None else set()
        statuses: list[PolicyStatus] = []
        cur = self.current
        if self._holding_shown and not obs.holding:  # the shown piece was put back here
            self.shown_xy.append(np.asarray(obs.tool[:2], dtype=float).copy())
            self._holding_shown = False
        if obs.percept and obs.percept.humans:
            self._nobody_since = -1
        elif self._nobody_since < 0:
            self._nobody_since = obs.tick
        elif obs.tick - self._nobody_since >= self.cfg.forget_shown_after:
            self.shown_xy = []  # a new visitor has seen nothing

        if cur is not None and cur.goal in achieved:
            cur.achieved = True
        # --- preemption ---
        if cur is not None and cur.goal != goal_id and cur.then is None:
            sk = cur.skill
            same_drive = mot is not None and bool(cur.drive) and mot.selected_drive == cur.drive
            if (sk is not None and (sk.atomic() or (same_drive and sk.atomic_within_drive()))
                    and cur.atomic_waited < self.cfg.atomic_ticks):
                cur.atomic_waited += 1  # finish the atomic phase first
            elif (self._holding_shown and obs.holding and cur.kind in ("put_object_in", "set_down")
                  and self._next_policy(goal_id, obs) == "show_object"):
                pass  # a shown piece goes back before another is shown (not the same one again)
            elif obs.holding and cur.kind != "set_down" and not self._next_uses_held(goal_id, obs):
                statuses.append(self._status(obs, cur, None, "aborted", f"preempted by {goal_id or 'no goal'}"))
                self.stats["aborted"] += 1
                self._sync_learner(cur)
                sd = SKILLS["set_down"](self.kin, self.cfg.skills, {
                    "table_z": self.cfg.table_z,
                    "held_height": float(self.held.get("size", [0, 0, 0.05])[2])})
                cur = self.current = Running(cur.goal, "set_down", "set_down", sd, cur.context, obs.tick,
                                             then=goal_id)
            else:
                statuses.append(self._status(obs, cur, None, "aborted", f"preempted by {goal_id or 'no goal'}"))
                self.stats["aborted"] += 1
                self._sync_learner(cur)
                cur = self.current = None
        if cur is not None and cur.then is not None and cur.skill is not None and cur.skill.finished:
            cur = self.current = None
        if (cur is not None and cur.kind == "explore" and 0 <= cur.retry_at <= obs.tick
                and cur.skill is None and not obs.holding):
            # exploring in place of policies that failed: their wait is over, try them again
            statuses.append(self._status(obs, cur, None, "aborted", "retrying the goal's policies"))
            cur = self.current = None

        # --- start ---
        if cur is None and goal_id:
            if goal_id in achieved and goal_id not in self.cfg.exploration_goals:
                return self._finish(obs, TickOutput(Action(arm=obs.q.copy()), statuses, wm),
                                    PolicyStatus(tick=obs.tick, policy="", goal_id=goal_id, phase="",
                                                 result="idle", reason="goal already achieved"))
            cur, err = self._start(goal_id, obs)
            if cur is not None and mot is not None:
                cur.drive = mot.selected_drive
            if cur is not None and obs.holding and cur.kind in NEEDS_FREE:
                # a piece is still held (the last policy ended holding it): set it down first
                sd = SKILLS["set_down"](self.kin, self.cfg.skills, {
                    "table_z": self.cfg.table_z, "held_height": float(self.held.get("size", [0, 0, 0.05])[2])})
                cur = Running(goal_id, "set_down", "set_down", sd, cur.context, obs.tick, then=goal_id)
            self.current = cur
            if err is not None:
                self.stats["failures"] += 1
                statuses.append(err)
                return self._finish(obs, TickOutput(self.safe_action(obs), statuses, wm), None)
        if cur is None:
            return self._finish(obs, TickOutput(Action(arm=obs.q.copy()), statuses, wm),
                                PolicyStatus(tick=obs.tick, policy="", goal_id="", phase="", result="idle"))

        # --- run ---
        if cur.kind == "explore":
            res = self._explore(obs, cur)
        elif cur.kind == "utility_model":
            res = self.learners[cur.goal].step(obs, cur.goal in achieved, wm)
            self._stepped = cur.goal
        else:
            assert cur.skill is not None
            res = cur.skill.step(obs)
            if cur.skill.held:
                self.held = dict(cur.skill.held)
            if cur.kind == "show_object" and cur.skill.phase == "present":
                self._holding_shown = True  # the piece in the gripper has been presented
        if res.result in ("success", "failure"):
            self._end(obs, cur, res)
            if res.result == "failure":
                res.action = self.safe_action(obs) if not obs.holding else res.action
        statuses.append(self._status(obs, cur, res))
        return self._finish(obs, TickOutput(res.action, statuses, wm), None)

    def _explore(self, obs: Observation, cur: Running) -> StepResult:
        """Novelty exploration; now and then (``policy_prob``) a random Table 2 policy instead,
        but not while standing in for an operational goal's failed policies (``retry_at``):
        random policies are novelty's (4.3.4); a task drive stuck in the dark asked for help
        by chance and had the light turned on, which its coefficients say it never does."""
        if (cur.skill is None and self.knowledge is not None and cur.retry_at < 0
                and self.explorer.rng.random() < self.cfg.explore.policy_prob):
            choice = self._random_policy(obs)
            if choice is not None:
                cur.skill = SKILLS[choice[1]](self.kin, self.cfg.skills, choice[2])
                cur.sub_policy = choice[0]
        if cur.skill is not None:
            res = cur.skill.step(obs)
            res.phase = f"{cur.sub_policy}/{res.phase}"
            if res.result != "running":
                res = StepResult(res.action, res.phase, "running", f"random policy {cur.sub_policy}: "
                                 f"{res.result} {res.reason}")
                cur.skill = None
            return res
        return self.explorer.step(obs)

    def _random_policy(self, obs: Observation) -> tuple[str, str, dict[str, Any]] | None:
        """A random LTM policy whose skill is a Table 2 skill, with a random perceived object."""
        rng = self.explorer.rng
        pols = [p for p in self.knowledge.policies.values() if p.skill in SKILLS and p.skill not in ("set_down", "safe_pose")]
        rng.shuffle(pols)
        # not the task's results (pieces in the storage area or the basket): a random push on a
        # stored piece after the run-out had the task's G7 put it back, which knocked it apart
        # and explained the refill away (Fig. 10 seed 9, session 7)
        things = [o for o in obs.objects() if o.cls not in AREAS and in_area(obs, o) not in KEEP_OUT]
        areas = [o.cls for o in obs.objects() if o.cls in AREAS]
        for p in pols:
            params = dict(p.params)
            if p.skill == "ask_nicely":
                return p.id, p.skill, params
            if p.skill in ("grasp_object", "push_object", "press_object", "show_object") and things and not obs.holding:
                o = rng.choice(things)
                params.update(object=o.cls, track_id=o.track_id)
                if p.skill == "show_object" and not (obs.percept and obs.percept.humans):
                    continue
                return p.id, p.skill, params
            if p.skill == "put_object_in" and obs.holding and areas:
                params["place"] = rng.choice(areas)
                return p.id, p.skill, params
        return None

    def _finish(self, obs: Observation, out: TickOutput, idle: PolicyStatus | None) -> TickOutput:
        if idle is not None:
            out.statuses.append(idle)
        self._reflex(obs, out.action)
        return out

    def _reflex(self, obs: Observation, action: Action) -> None:
        """Close the gripper when something is between the pads, unless a skill owns the gripper."""
        cur = self.current
        owns = cur is not None and cur.kind not in ("explore", "utility_model")
        if not self.cfg.reflex or owns or action.gripper is not None:
            return
        if obs.holding:
            self.reflex_closed = -1
            self.holding_since = self.holding_since if self.holding_since >= 0 else obs.tick
            if obs.tick - self.holding_since >= self.cfg.release_after:
                self._put_down(obs, action)  # learning to grasp: put it down, to grasp it again
            return
        self.holding_since = -1
        if self.reflex_closed >= 0:
            if obs.tick - self.reflex_closed >= self.cfg.reflex_open_after:
                action.gripper = "open"
                self.reflex_closed = -1
            return
        # the reflex: something between open pads, close on it; between closed fingers and not
        # held (wedged there, brought down onto it), let go, so that the reflex can close onto
        # it. Measured (bootstrap seed 6, session 9): a green brick wedged so was carried 23
        # ticks, 20 cm and 8 cm up, and dropped out of exploration's way; no grasp in 600 ticks
        if obs.between_pads and (obs.gripper_open or self.gripper_cmd == "close"):
            action.gripper = "close" if obs.gripper_open else "open"
            action.arm, action.mode, action.tool_target = obs.q.copy(), "position", obs.tool.copy()  # still
            if obs.gripper_open:
                self.reflex_closed = obs.tick

    def _put_down(self, obs: Observation, action: Action) -> None:
        """Lower the held piece to the table (never let it fall from high), then open."""
        low = self.cfg.table_z + 0.06
        if obs.tool[2] > low + 0.01:
            try:
                q = self.kin.ik((obs.tool[0], obs.tool[1], low), seed=obs.q).q
                action.arm, action.mode, action.tool_target = q, "velocity", np.array([obs.tool[0], obs.tool[1], low])
                action.gripper = None
                return
            except IKError:
                pass
        action.arm, action.mode, action.gripper = obs.q.copy(), "position", "open"

    def _next_policy(self, goal_id: str, obs: Observation) -> str:
        """The skill the executive would choose for ``goal_id`` now ("" if none)."""
        if not goal_id or self.knowledge is None:
            return ""
        goal = self.knowledge.goal(goal_id)
        if goal is None or goal.origin == "virtual":
            return ""
        chosen = self._choose_policy(goal_id, goal, obs)
        return chosen[1] if chosen is not None else ""

    def _next_uses_held(self, goal_id: str, obs: Observation) -> bool:
        return self._next_policy(goal_id, obs) in USES_HELD

    def _sync_learner(self, run: Running) -> None:
        if run.kind == "utility_model" and run.goal in self.learners:
            self.learners[run.goal].store(self.knowledge)

    def _was_shown(self, o: Any) -> bool:
        xy = np.asarray(o.position[:2], dtype=float)
        return any(float(np.linalg.norm(xy - s)) < self.cfg.shown_radius for s in self.shown_xy)

    def _end(self, obs: Observation, run: Running, res: StepResult) -> None:
        ok = res.result == "success"
        self.stats["successes" if ok else "failures"] += 1
        if run.kind == "set_down":
            self.current = None
            return
        success = run.achieved or (ok and obs.motivation is None)
        if obs.motivation is not None and ok and run.goal in set(obs.motivation.achieved):
            success = True
        if not success:
            self.failed_at[(run.goal, run.policy)] = obs.tick
        if (self.knowledge is not None and run.goal and run.kind != "explore"
                and self.knowledge.goal(run.goal) is not None):
            self.knowledge.record(run.goal, run.policy, run.context, success, obs.tick)
        self.current = None
        try:
            if not obs.holding:
                self.held = {}
        except IKError:
            pass
