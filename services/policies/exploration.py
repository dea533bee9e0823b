"""Novelty exploration: N random candidate actions, their predicted next states, the most
novel one executed.

A candidate is a gripper target over the table (random, within ``max_step`` of the tool,
low over the table more often than high, so that objects get touched by chance); a
fraction (``object_fraction``) are aimed at perceived objects (not those in the storage
area, the assembly area or the basket: the task's work): over one, or, from above it
(within 10 cm, on a steep line), straight down to its middle if the fingers can pinch it
(between the open fingers, opened on the way if closed, where the close-gripper reflex may
catch it; a kinematic prediction of the range sensor marks such a candidate, so it is novel
while that state is rare). Low moves are straight (fine) steps, as the skills make them. Its
predicted next state is kinematic: the tool at the target, the gripper speed of that
motion, and the percept variables that follow from it (distance and bearing to the
object in focus). Candidates are scored by the ``motivation/novelty`` queryable (the
motivation service's trajectory buffer); if the query fails or times out, by a local
buffer of the last M states with the paper's formula (n = 0.5). The most novel
reachable candidate is executed; a candidate whose path could push a perceived object
other than towards the middle of the workspace (out of reach: :func:`pushes_outward`), or
sideways into an assembled piece (it tips over: :func:`knocks_over`), or low over the storage
area, the assembly area or the basket while they hold something (:func:`over_results`), is not used. Every executed step is kept in ``trajectory``. With
probability ``policy_prob`` per tick the executive tries a random Table 2 policy of the LTM
instead (on a random perceived object; ask_nicely needs none), then goes on exploring.
"""

from __future__ import annotations

import logging
import math
import random
from collections import deque
from collections.abc import Callable

import msgspec
import numpy as np

from motive.messages import PerceivedObject
from motive.regions import in_footprint
from services.policies.kinematics import ArmKinematics, IKError
from services.policies.skills.base import Skill, SkillConfig, in_area
from services.policies.types import Action, Observation, StepResult

log = logging.getLogger("policies.exploration")

# areas whose objects are the task's work, done or under way, which exploration leaves alone
# (aims at, low moves over, random policies on): a brick waiting in the assembly area, caught by
# the grasp reflex after the run-out, had the task put it back while the helper's refill came
# (nothing learned: the pursuit explained it; Fig. 10 seed 4 shifted, session 7)
KEEP_OUT = ("storage_area", "assembly_area", "basket")
MAX_JOINT_STEP = 1.2  # rad: a one-tick motion that turns a joint more is a posture change, not a step

NoveltyFn = Callable[[list[str], list[list[float]]], "list[float] | None"]


class ExploreConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    candidates: int = 25  # N
    variables: list[str] = msgspec.field(
        default_factory=lambda: ["focus_distance", "focus_angle", "gripper_speed", "object_between_pads"]
    )  # predicted percept variables sent to motivation/novelty
    x_range: list[float] = msgspec.field(default_factory=lambda: [0.50, 0.85])  # m, base frame
    y_range: list[float] = msgspec.field(default_factory=lambda: [-0.55, 0.12])
    z_above_table: list[float] = msgspec.field(default_factory=lambda: [0.015, 0.16])
    low_fraction: float = 0.6  # fraction of candidates in the lowest quarter of z_above_table
    # fraction of candidates aimed at a perceived object: over it (1.5-6 cm above its top),
    # or, once the tool is over it, straight down between the open fingers; novelty decides
    # whether one of them is taken (states at an object are rare, so novel, until visited)
    object_fraction: float = 0.3
    # the finger tips' gap closed and open (m, the sim's Baxter: services/sim_baxter/robot.py):
    # "down onto it" candidates aim only at objects whose narrower side lies between, the ones
    # the fingers can pinch; at a narrower one the reflex closed on nothing, at a wider one the
    # fingers came down on its top (bootstrap seeds 4, 5 and 10, session 8: 800 steps, no grasp)
    grip_width: list[float] = msgspec.field(default_factory=lambda: [0.026, 0.058])
    fine_below: float = 0.08  # m above the table: lower moves are straight (fine) steps
    # m: a move whose straight path stays this far above an object's top does not push it
    # (pushes_outward); 3 cm kept exploration from a brick pushed past the middle (bootstrap
    # seed 5, session 9: 600 steps, never within 5 cm of it)
    pass_above: float = 0.015
    max_step: float = 0.25  # m from the current tool position
    table_z: float = -0.18  # m, used until the Percept shows the table height
    buffer: int = 20  # M of the local fallback buffer
    exponent: float = 0.5  # n
    query_timeout: float = 0.3  # s
    speed: float = 0.5
    policy_prob: float = 0.05  # per exploring tick: try a random Table 2 policy of the LTM instead
    max_ik: int = 6  # IK attempts per tick (most novel first)
    trajectory: int = 2000  # executed steps kept
    seed: int = 0

    def centre(self) -> tuple[float, float]:
        """The middle of the workspace (x, y): objects are pushed towards it, not away."""
        return 0.5 * sum(self.x_range), 0.5 * sum(self.y_range)


def object_middle(o: PerceivedObject) -> np.ndarray:
    """A perceived object's middle: its perceived top centre, half its height down."""
    return np.array(o.position, dtype=float) - np.array([0.0, 0.0, 0.5 * o.size[2]])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(1e-12, float(np.dot(ab, ab))), 0.0, 1.0))
    return float(np.linalg.norm(a + t * ab - p))


def pushes_outward(obs: Observation, target: np.ndarray, centre: tuple[float, float],
                   contact: float = 0.08, keep: float = 0.08, clear: float = 0.03) -> bool:
    """The straight tool path to ``target`` comes near a perceived object (within ``contact``
    of its middle: the hand is wider than the fingers) without moving towards the workspace
    ``centre``, while the object is more than ``keep`` from it: a push could take the object
    out of reach (or out of the ceiling camera's view). A path that stays more than ``clear``
    above the object's top does not touch it."""
    path = target - obs.tool
    n = float(np.linalg.norm(path[:2]))
    if n < 1e-3:
        return False
    c = np.array(centre, dtype=float)
    low = min(float(obs.tool[2]), float(target[2]))
    for o in obs.objects():
        if o.size[2] <= 0.005:  # flat areas are not pushed
            continue
        if low > float(o.position[2]) + clear:
            continue  # the whole path passes well above its top
        mid = object_middle(o)
        inward = c - mid[:2]
        r = float(np.linalg.norm(inward))
        if r <= keep or _segment_distance(mid, obs.tool, target) > contact:
            continue
        if float(np.dot(path[:2] / n, inward / r)) < 0.5:
            return True
    return False


def knocks_over(obs: Observation, target: np.ndarray, contact: float = 0.08, clear: float = 0.03,
                tall: float = 0.06, straight: float = 0.02) -> bool:
    """The tool path to ``target`` moves sideways (more than ``straight`` in xy) within
    ``contact`` of a tall perceived object's middle (an assembled piece: higher than
    ``tall``), lower than ``clear`` above its top. Pushed at its upper half, a piece tips
    over and comes apart whichever way it goes: after the run-out, exploration that pushed
    stored pieces "towards the middle" knocked two apart and gave the robot a pair, and the
    table never ran empty (Fig. 10 seed 8, session 6). Straight down onto it is a grasp
    attempt, not a push."""
    path = target - obs.tool
    if float(np.linalg.norm(path[:2])) <= straight:
        return False
    low = min(float(obs.tool[2]), float(target[2]))
    for o in obs.objects():
        if o.size[2] <= tall or low > float(o.position[2]) + clear:
            continue
        if _segment_distance(object_middle(o), obs.tool, target) <= contact:
            return True
    return False


def results_tops(obs: Observation) -> list[tuple[PerceivedObject, float]]:
    """Each ``KEEP_OUT`` area that holds objects, with the height of the highest of them (the
    basket's rim counts): what :func:`over_results` keeps clear of, once per tick."""
    objs = obs.objects()
    tops: list[tuple[PerceivedObject, float]] = []
    for a in objs:
        if a.cls not in KEEP_OUT:
            continue
        inside = [float(o.position[2]) for o in objs
                  if o.size[2] > 0.005 and o.track_id != a.track_id and in_area(obs, o) == a.cls]
        if a.size[2] > 0.005:
            inside.append(float(a.position[2]))
        if inside:
            tops.append((a, max(inside)))
    return tops


def over_results(obs: Observation, target: np.ndarray, clear: float = 0.03, margin: float = 0.05,
                 samples: int = 8, tops: list[tuple[PerceivedObject, float]] | None = None) -> bool:
    """The straight tool path to ``target`` passes over a ``KEEP_OUT`` area that holds objects
    (its footprint grown by ``margin``: the hand is wider than the fingers) lower than
    ``clear`` above the highest of them (``tops``: :func:`results_tops`, computed if not
    given). Exploration leaves the task's results alone: its low moves over the storage area
    pushed and tipped stored pieces, which gave the robot loose bricks after the run-out
    (Fig. 10 seed 11, session 7). From a tool already low there (a skill left it so) a move up
    and out is allowed."""
    if tops is None:
        tops = results_tops(obs)
    if not tops:
        return False

    def low_over(p: np.ndarray) -> bool:
        return any(p[2] < top + clear and in_footprint(p[:2], a.position, a.size, -margin) for a, top in tops)

    target = np.asarray(target, dtype=float)
    if low_over(obs.tool):
        return low_over(target) or float(target[2]) < float(obs.tool[2])
    return any(low_over(obs.tool + s * (target - obs.tool)) for s in np.linspace(0.0, 1.0, samples + 1)[1:])


def swings(obs: Observation, q: np.ndarray, target: np.ndarray, table_z: float, low: float = 0.08) -> bool:
    """A one-tick motion to ``q`` that turns a joint more than MAX_JOINT_STEP (another arm
    posture) while the tool is, or goes, within ``low`` of the table: it would sweep it."""
    near = min(float(obs.tool[2]), float(target[2])) < table_z + low
    return near and float(np.max(np.abs(np.asarray(q) - obs.q))) > MAX_JOINT_STEP


def local_novelty(buffer: list[np.ndarray], cands: np.ndarray, n: float) -> np.ndarray:
    """Nov_k = 1/M sum_i dist(s_k, s_i)^n, normalized to [0, 1] over the candidates."""
    if not buffer:
        return np.ones(len(cands))
    b = np.array(buffer)
    d = np.linalg.norm(cands[:, None, :] - b[None, :, :], axis=-1) ** n
    nov = d.mean(axis=1)
    top = float(nov.max())
    return nov / top if top > 0 else nov


class Explorer:
    """One exploration action per tick, chosen for novelty."""

    def __init__(self, kin: ArmKinematics, cfg: ExploreConfig, novelty: NoveltyFn | None = None,
                 skills: SkillConfig | None = None) -> None:
        self.kin = kin
        self.cfg = cfg
        self.mover = Skill(kin, skills or SkillConfig(), {})  # the skills' motions
        self.novelty = novelty
        self.rng = random.Random(cfg.seed)
        self.buffer: deque[np.ndarray] = deque(maxlen=cfg.buffer)
        self.trajectory: deque[dict] = deque(maxlen=cfg.trajectory)
        self.query_failures = 0
        self.queries = 0
        self.fallbacks = 0
        self._skip_until = -1

    def table_z(self, obs: Observation) -> float:
        tops = [o.position[2] - o.size[2] for o in obs.objects() if o.size[2] > 0.005]
        return float(np.median(tops)) if tops else self.cfg.table_z

    def fits_fingers(self, o: PerceivedObject) -> bool:
        """The object's narrower side lies between the finger tips' closed and open gap."""
        lo, hi = self.cfg.grip_width
        return lo < min(float(o.size[0]), float(o.size[1])) < hi

    def candidates(self, obs: Observation) -> list[np.ndarray]:
        c, out = self.cfg, []
        tz = self.table_z(obs)
        lo, hi = c.z_above_table
        for _ in range(c.candidates):
            x = min(max(obs.tool[0] + self.rng.uniform(-c.max_step, c.max_step), c.x_range[0]), c.x_range[1])
            y = min(max(obs.tool[1] + self.rng.uniform(-c.max_step, c.max_step), c.y_range[0]), c.y_range[1])
            if self.rng.random() < c.low_fraction:
                z = tz + self.rng.uniform(lo, lo + (hi - lo) / 4)
            else:
                z = tz + self.rng.uniform(lo, hi)
            out.append(np.array([x, y, z]))
        # objects lying in the storage area or the basket are the task's results, not for
        # play: exploring after the run-out, the reflex caught a stored piece aimed at from
        # above, the task's G7 took over to put it back, and that pursuit explained away the
        # refill the robot's request brought (no G3 -> G8, Fig. 10 seed 5, session 6)
        objs = [o for o in obs.objects() if o.size[2] > 0.005 and in_area(obs, o) not in KEEP_OUT]
        for i in range(int(round(c.object_fraction * c.candidates)) if objs else 0):
            out[i] = self._at_object(obs, self.rng.choice(objs), tz)
        return out

    def _at_object(self, obs: Observation, o: PerceivedObject, tz: float) -> np.ndarray:
        """A candidate at a perceived object: over it, or down onto it from above (one the
        fingers can pinch: :meth:`fits_fingers`)."""
        mid = object_middle(o)
        top = mid[2] + 0.5 * o.size[2]
        # down onto it from where the tool is, if that is above its top and near enough for
        # a steep line (within 10 cm); else over it
        xy = float(np.linalg.norm(obs.tool[:2] - mid[:2]))
        steep = xy < 0.10 and float(obs.tool[2]) > top + 0.5 * xy
        if steep and self.fits_fingers(o) and self.rng.random() < 0.6:
            z = self.rng.uniform(max(mid[2], tz + 0.012), max(mid[2], tz + 0.012, float(obs.tool[2]) - 0.01))
            return np.array([mid[0], mid[1], z])
        t = np.array([mid[0] + self.rng.gauss(0.0, 0.01), mid[1] + self.rng.gauss(0.0, 0.01),
                      top + self.rng.uniform(0.015, 0.06)])
        step = t - obs.tool
        n = float(np.linalg.norm(step))
        if n > self.cfg.max_step:
            t = obs.tool + step / n * self.cfg.max_step
            t[2] = max(t[2], top + 0.015)  # not low and sideways into it
        return t

    def predict(self, obs: Observation, target: np.ndarray, period: float = 1.0) -> dict[str, float]:
        """Kinematic prediction of the percept variables after moving the tool to ``target``."""
        pred = {n: obs.scalar(n) for n in self.cfg.variables}
        fobj = obs.track(obs.percept.focus) if obs.percept else None
        if fobj is not None:
            d = np.array(fobj.position) - target
            pred["focus_distance"] = float(np.linalg.norm(d))
            pred["focus_angle"] = float(math.atan2(d[1], d[0]))
        pred["gripper_speed"] = float(np.linalg.norm(target - obs.tool)) / period
        if "object_between_pads" in pred:
            pred["object_between_pads"] = float(self.between_pads_at(obs, target))
        pred["tool_x"], pred["tool_y"], pred["tool_z"] = (float(v) for v in target)
        return pred

    def between_pads_at(self, obs: Observation, target: np.ndarray) -> bool:
        """Kinematic prediction of the range sensor: the tool at ``target`` has an object
        between its pads if the target lies inside the object's footprint (its middle within a
        third of its width) and below its top, and the fingers are open there (closed ones
        are opened on the way down onto an object they can pinch: :meth:`opens_onto`)."""
        return (obs.gripper_open and self.object_at(obs, target) is not None) or self.opens_onto(obs, target)

    def opens_onto(self, obs: Observation, target: np.ndarray) -> bool:
        """A move with closed fingers down onto an object they can pinch opens them: a push
        learner leaves the fingers closed, and exploration then never brought open fingers
        down onto the green brick (bootstrap seeds 4, 5 and 10, session 8). Opening them for
        every move (1a70f65) turned exploration's pushes into reflex closings."""
        if obs.gripper_open or obs.holding:
            return False
        o = self.object_at(obs, target)
        return o is not None and self.fits_fingers(o)

    @staticmethod
    def object_at(obs: Observation, target: np.ndarray) -> PerceivedObject | None:
        """The perceived object whose footprint (its middle within a third of its width) holds
        ``target`` below its top, if any."""
        for o in obs.objects():
            if o.size[2] <= 0.005:
                continue
            mid = object_middle(o)
            if (float(np.linalg.norm(target[:2] - mid[:2])) < max(o.size[0], o.size[1]) / 3
                    and mid[2] - 0.5 * o.size[2] < target[2] < mid[2] + 0.5 * o.size[2]):
                return o
        return None

    def score(self, obs: Observation, preds: list[dict[str, float]]) -> tuple[np.ndarray, str]:
        names = list(self.cfg.variables)
        rows = [[p.get(n, 0.0) for n in names] for p in preds]
        if self.novelty is not None and obs.tick >= self._skip_until:
            self.queries += 1
            nov = self.novelty(names, rows)
            if nov is not None and len(nov) == len(rows):
                self.query_failures = 0
                return np.array(nov, dtype=float), "motivation"
            self.query_failures += 1
            if self.query_failures >= 3:
                self._skip_until = obs.tick + 10  # do not pay the timeout every tick
        self.fallbacks += 1
        local = [[p["tool_x"], p["tool_y"], p["tool_z"]] + r for p, r in zip(preds, rows, strict=True)]
        return local_novelty(list(self.buffer), np.array(local), self.cfg.exponent), "local"

    def step(self, obs: Observation) -> StepResult:
        cands = self.candidates(obs)
        preds = [self.predict(obs, t) for t in cands]
        nov, source = self.score(obs, preds)
        centre = self.cfg.centre()
        tops = results_tops(obs)
        order = [k for k in np.argsort(-nov)
                 if not pushes_outward(obs, cands[int(k)], centre, clear=self.cfg.pass_above)
                 and not knocks_over(obs, cands[int(k)]) and not over_results(obs, cands[int(k)], tops=tops)]
        swung, tz = False, self.table_z(obs)
        for k in order[: self.cfg.max_ik]:  # bounded: a failing IK costs tens of ms
            t = cands[int(k)]
            # low moves are straight (fine) steps: a position-mode move bends by centimetres,
            # and sweeps what it passes in directions the check above did not see
            fine = min(float(obs.tool[2]), float(t[2])) < tz + self.cfg.fine_below
            try:
                act = self.mover.move(obs, t, speed=self.cfg.speed, fine=fine,
                                      gripper="open" if self.opens_onto(obs, t) else None)
            except IKError:
                continue
            if swings(obs, act.arm, t, tz):
                swung = True
                continue  # another arm posture, near the table: the swing would sweep it
            p = preds[int(k)]
            self.buffer.append(np.array([p["tool_x"], p["tool_y"], p["tool_z"]]
                                        + [p.get(n, 0.0) for n in self.cfg.variables]))
            self.trajectory.append({"tick": obs.tick, "tool": obs.tool.tolist(), "target": t.tolist(),
                                    "novelty": float(nov[int(k)]), "source": source,
                                    "predicted": {n: p.get(n, 0.0) for n in self.cfg.variables}})
            return StepResult(act, "explore", "running", f"novelty {nov[int(k)]:.2f} ({source})")
        if swung:  # up to the ready pose, from where the posture can change safely
            return StepResult(self.mover.to_ready(obs, tz, speed=self.cfg.speed), "explore", "running",
                              "posture change: to the ready pose")
        return StepResult(Action(arm=obs.q.copy()), "explore", "running", "no reachable candidate")
