"""Effectance: the world model's prediction error, effects, and virtual goals.

The effectance drive itself is a designer drive (drives.yaml) over the internal scalar
``prediction_error`` through the Fig. 6-left function. This module supplies that scalar and
manages virtual goals (sections 3.2 and 4.2):

* prediction error: the executive publishes ``WorldModelError`` on ``policies/world_model``.
  For percept tick k the error used is the newest one with tick <= k that is at most
  ``stale_ticks`` old (0 otherwise), so a replay of the same messages gives the same values.
* effect: an unpredicted change, i.e. an error above ``effect_error`` reported for tick k
  while one of the designer's ``effects`` detectors holds at percept k (e.g. an object moved
  while the gripper was near it, or the holding sensor turned on). The error of tick k is
  computed by the executive from percept k, so it arrives after it: effects are looked for
  one step late, at percept k while processing k+1 (deterministic in lockstep and replay).
* virtual goal: created at that point, with a predicate that describes the region of percept
  space where the effect happened (the detector's ``region`` templates filled with the
  values of that percept, e.g. ``(delta(holding) > 0.5) and (near_class ==
  'green_brick')``), origin ``virtual``, linked effectance -> goal. Its activation is the effectance
  drive's weighted value (high while the effect is unpredicted). No new goal is made where
  an active virtual goal of the same kind (push, grasp) already holds.
* interest: the world-model error related to the goal: the error that created it, then
  moved towards the error seen each time the goal is reached, fading slowly with time. The
  largest interest is the internal scalar ``virtual_error``; a drive that reads
  ``max(prediction_error, virtual_error)`` (experiments/bootstrap/drives.yaml) stays active
  until the goal is mastered; ``min_interest`` keeps it from fading below a level before the
  goal is retired or dropped (the world model may predict an effect long before the robot
  reproduces it consistently).
* retirement: once it is reached consistently (``retire_reaches`` rising edges of its
  predicate within the last ``retire_window`` steps) while the world model predicts the
  effect (the mean error at its last ``retire_reaches`` reaches below ``retire_error``), it
  is retired (goal ``retired`` in LTM, event). The error of a reach is the one the executive
  reports for that very tick (it arrives one step later, as for effects; a reach without
  one for ``stale_ticks`` steps takes the error current at the reach). The utility model
  learned for it is kept in LTM by the executive as a skill. A goal not reached for
  ``abandon_after`` steps is dropped (retired with ``[abandoned]`` in its doc, event detail
  ``mastered`` 0): an effect the robot cannot reproduce now stops being interesting (3.2:
  a goal "for a limited period"). The goals share the effectance drive, so when one is retired
  or dropped the clock of the others starts again (their turn comes).
* scalars of object motion (:class:`ObjectMotion`): which object moved, how far, how near
  the gripper was, and the class of the object nearest to the gripper (``near_class``: the
  grasp region names the object that was caught, not the attention focus).
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import msgspec

from motive.expr import ExprError, compile_expr
from motive.messages import PerceivedObject, Percept, WorldModelError
from motive.messages.ltm import Goal

HELD_NEVER = 1000  # since_holding when the gripper never held anything
ABANDONED = "[abandoned]"  # in the doc of a virtual goal dropped without being mastered


class EffectSpec(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    name: str  # e.g. push, grasp
    when: str  # expression: the change that is an effect
    # predicate parts; {scalar} or {scalar:.3f} is replaced by its current value
    region: list[str]
    target: dict[str, str] = {}  # hints for the executive ({object: '{focus_class}'})


def _default_effects() -> list[EffectSpec]:
    return [
        EffectSpec(
            name="push",
            # an object moved more than 2 cm while the gripper was near it (within 15 cm at
            # the percept before: at 1 percept/s the moment of contact itself is rarely seen),
            # and not a piece the gripper let go of: the holding sensor was off at this percept
            # and the two before (``since_holding``). A released piece drops by centimetres with
            # the arm still, and its blob shifts as the arm uncovers it; counted as pushes,
            # those taught the push model that speed 0 is best
            when="objects_moved > 0.02 and moved_gripper_distance < 0.15 and since_holding > 2",
            # the point to reach again: an object pushed (moved near the gripper, not carried
            # by it, not let go of); Fig. 7-left is the utility model the executive learns for
            # it over distance and gripper speed, practised on the object first pushed
            region=["objects_moved > 0.02", "moved_gripper_distance < 0.15", "holding < 0.5",
                    "since_holding > 2"],
            target={"object": "{moved_class}", "effect": "push"},
        ),
        EffectSpec(
            name="grasp",
            # the holding sensor turned on; the object caught is the one nearest to the gripper
            when="delta(holding) > 0.5",
            region=["delta(holding) > 0.5", "near_class == '{near_class}'"],
            target={"object": "{near_class}", "effect": "grasp"},
        ),
    ]


class EffectanceConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    drive: str = "effectance"  # the drive virtual goals are linked to
    stale_ticks: int = 3  # a prediction error older than this is treated as 0
    effect_error: float = 0.3  # e above this: the change was not predicted
    effects: list[EffectSpec] = msgspec.field(default_factory=_default_effects)
    # retire only when the mean error at recent reaches is below this: the world model
    # predicts the effect (the error the executive reports is normalized, 1 = the whole
    # change unpredicted; see services/policies/world_model.py)
    retire_error: float = 0.3
    retire_window: int = 50  # steps
    retire_reaches: int = 5  # reaches within the window that count as 'consistently'
    max_active: int = 8  # at most this many unretired virtual goals
    id_prefix: str = "V"  # virtual goal ids: V1, V2, ...
    side: str = "right"  # the primary gripper (distances of PerceivedObject.distance)
    # interest of a virtual goal: starts at the error that created it, moves towards the
    # error seen at each reach by this fraction, and halves every `interest_half_life` steps
    # (a temporarily-interesting point is a goal "for a limited period", 3.2)
    interest_rate: float = 0.3
    # a retired goal's point does not become a virtual goal again for this many steps
    recreate_after: int = 100
    # the same for a goal dropped without being mastered (-1: as recreate_after): an effect
    # the robot could not reproduce there (its object out of reach) is worth a new try once
    # it happens again unpredicted
    recreate_abandoned_after: int = -1
    interest_half_life: float = 150.0
    # the interest of a virtual goal does not fall below this until it is retired or dropped
    # (0 = no floor): 4.2, "the drive is fulfilled if the robot consistently achieves the
    # virtual goal"; the world model may predict the effect well before the utility model
    # reaches it consistently (measured, seed 3: a push goal made with error 0.40, reached
    # twice with errors ~0.1, faded to an effectance drive of 0.2 against novelty's 0.6 and was
    # practised 17 times in 150 steps, then dropped)
    min_interest: float = 0.0
    # a virtual goal not reached for this many steps (since it was made or last reached) is
    # dropped as not learnable now: retired in LTM with "[abandoned]" in its doc, not mastered
    # (0 = never)
    abandon_after: int = 0


@dataclass
class VirtualGoalState:
    goal: Goal
    interest: float = 0.0  # the world-model error related to this goal (see the config)
    reaches: deque[int] = field(default_factory=deque)  # ticks of the last reaches
    errors: deque[float] = field(default_factory=deque)  # error at each of those reaches
    pending: list[tuple[int, float]] = field(default_factory=list)  # (reach tick, error then)
    progress: int = -1  # tick it was made or last reached


class _Env(dict):
    def __missing__(self, key: str) -> Any:
        raise KeyError(key)


class Effectance:
    """Prediction-error bookkeeping and the virtual goal life cycle."""

    def __init__(self, cfg: EffectanceConfig) -> None:
        self.cfg = cfg
        self._lock = threading.Lock()
        self._errors: deque[tuple[int, float]] = deque(maxlen=64)
        self.received = 0
        self.late = 0  # steps that went on without the previous tick's error (it came too late)
        self.effects = [(e, compile_expr(e.when)) for e in cfg.effects]
        for e in cfg.effects:
            for part in e.region:
                if not part.strip():
                    raise ValueError(f"effect {e.name}: empty region part")
        self.active: dict[str, VirtualGoalState] = {}
        self.retired_at: dict[str, int] = {}  # predicate -> tick it was retired
        self.abandoned: set[str] = set()  # predicates whose last goal was dropped, not mastered
        self.next_id = 1

    # --- prediction error ----------------------------------------------------------------
    def on_error(self, msg: WorldModelError) -> None:
        """An error the executive reported (applied by the service between steps)."""
        if not math.isfinite(msg.error) or msg.error < 0:
            raise ValueError(f"prediction error must be finite and >= 0, got {msg.error}")
        with self._lock:
            self._errors.append((msg.tick, float(msg.error)))
            self.received += 1

    def has_error(self, tick: int) -> bool:
        """Whether the error of ``tick`` or a later one is in (or none was ever heard)."""
        with self._lock:
            return self.received == 0 or any(t >= tick for t, _ in self._errors)

    def error_at(self, tick: int) -> float:
        with self._lock:
            best: tuple[int, float] | None = None
            for t, e in self._errors:
                if t <= tick and (best is None or t >= best[0]):
                    best = (t, e)
        if best is None or tick - best[0] > self.cfg.stale_ticks:
            return 0.0
        return best[1]

    def error_of(self, tick: int) -> float | None:
        """The prediction error reported for exactly ``tick`` (None if none arrived)."""
        with self._lock:
            for t, e in reversed(self._errors):
                if t == tick:
                    return e
        return None

    def virtual_error(self) -> float:
        """The largest interest of the unretired virtual goals (0 if none): while a virtual
        goal is not mastered the effectance drive stays active (section 4.2)."""
        return max((st.interest for st in self.active.values()), default=0.0)

    # --- virtual goals -------------------------------------------------------------------
    def adopt(self, goals: Iterable[Goal]) -> None:
        """Take over the virtual goals already in LTM (after a restart)."""
        for g in goals:
            if g.origin != "virtual":
                continue
            if g.id.startswith(self.cfg.id_prefix) and g.id[len(self.cfg.id_prefix) :].isdigit():
                self.next_id = max(self.next_id, int(g.id[len(self.cfg.id_prefix) :]) + 1)
            if not g.retired:
                # after a restart the goal is still unmastered: as interesting as when made
                self.active.setdefault(g.id, VirtualGoalState(g, interest=self.cfg.effect_error * 2))

    def detect(
        self,
        tick: int,
        env: Mapping[str, Any],
        prev: Mapping[str, Any] | None,
        error: float,
        achieved: Callable[[str], bool] | None = None,
    ) -> Goal | None:
        """A new virtual goal if an unpredicted effect happened at ``tick`` (``env``) and no
        active virtual goal covers that point (its predicate holds there)."""
        if error <= self.cfg.effect_error or len(self.active) >= self.cfg.max_active:
            return None
        for spec, when in self.effects:
            try:
                if not when.truth(env, prev):
                    continue
            except ExprError:
                continue
            # an unretired virtual goal already describes this point: nothing new
            if achieved is None:
                def achieved(gid: str) -> bool:
                    try:
                        return compile_expr(self.active[gid].goal.predicate).truth(env, prev)
                    except ExprError:
                        return False
            # (an active goal of the same kind: a grasp that also moved the object is still
            # a new grasp effect, not a push)
            kind = f"virtual_{spec.name}_"
            if any(achieved(gid) for gid, st in self.active.items() if st.goal.name.startswith(kind)):
                return None
            try:
                values = _Env(env)
                parts = [p.format_map(values) for p in spec.region]
                target = {k: v.format_map(values) for k, v in spec.target.items()}
            except (KeyError, ValueError, IndexError):
                continue
            predicate = " and ".join(f"({p})" for p in parts)
            t_ret = self.retired_at.get(predicate)
            wait = self.cfg.recreate_after
            if predicate in self.abandoned and self.cfg.recreate_abandoned_after >= 0:
                wait = self.cfg.recreate_abandoned_after
            if t_ret is not None and tick - t_ret < wait:
                continue  # retired a moment ago: not interesting again yet
            try:
                if not compile_expr(predicate).truth(env, prev):
                    continue  # the region must contain the point where the effect happened
            except ExprError:
                continue
            gid = f"{self.cfg.id_prefix}{self.next_id}"
            self.next_id += 1
            goal = Goal(
                id=gid,
                name=f"virtual_{spec.name}_{gid}",
                predicate=predicate,
                origin="virtual",
                target=target,
                created_tick=tick,
                doc=f"unpredicted {spec.name} effect at tick {tick} (prediction error {error:.3g})",
            )
            self.active[gid] = VirtualGoalState(goal, interest=max(error, self.cfg.min_interest), progress=tick)
            return goal
        return None

    def update(self, tick: int, reached: set[str], error: float) -> list[Goal]:
        """Count reaches; return the virtual goals to retire now. ``error`` is the error
        current at ``tick``; a reach's own error is looked up as it arrives."""
        out: list[Goal] = []
        w = self.cfg.retire_window
        fade = 0.5 ** (1.0 / self.cfg.interest_half_life) if self.cfg.interest_half_life > 0 else 1.0
        for gid, st in list(self.active.items()):
            st.interest *= fade
            if st.progress < 0:
                st.progress = tick  # adopted after a restart
            if gid in reached:
                st.pending.append((tick, error))
                st.progress = tick
            still = []
            for t, e_then in st.pending:  # the error of tick t arrives after percept t
                e = self.error_of(t)
                if e is None and tick - t < self.cfg.stale_ticks:
                    still.append((t, e_then))
                    continue
                e = e_then if e is None else e
                st.reaches.append(t)
                st.errors.append(e)
                st.interest += self.cfg.interest_rate * (e - st.interest)
            st.pending = still
            st.interest = max(st.interest, self.cfg.min_interest)
            while st.reaches and st.reaches[0] <= tick - w:
                st.reaches.popleft()
                st.errors.popleft()
            n = self.cfg.retire_reaches
            if len(st.reaches) >= n:
                recent = list(st.errors)[-n:]
                if sum(recent) / n < self.cfg.retire_error:
                    out.append(msgspec.structs.replace(st.goal, retired=True))
                    self.retired_at[st.goal.predicate] = tick
                    self.abandoned.discard(st.goal.predicate)
                    del self.active[gid]
                    continue
            if self.cfg.abandon_after > 0 and tick - st.progress > self.cfg.abandon_after:
                out.append(msgspec.structs.replace(st.goal, retired=True, doc=f"{st.goal.doc} {ABANDONED}"))
                self.retired_at[st.goal.predicate] = tick
                self.abandoned.add(st.goal.predicate)
                del self.active[gid]
        if out:
            # the virtual goals share the effectance drive and one of them holds it at a time:
            # a goal that waited while another was practised gets its own turn from now on
            # (measured, seed 4: a grasp goal made at 26 waited while a push goal made at 11
            # was practised until it retired at 147, and was dropped at 176 after 29 steps of
            # its own, never reached; no grasp goal came again in the 620 steps left)
            for st in self.active.values():
                st.progress = max(st.progress, tick)
        return out

    @staticmethod
    def mastered(goal: Goal) -> bool:
        """A retired virtual goal that was learned (not abandoned)."""
        return goal.retired and ABANDONED not in goal.doc

    def reach_errors(self) -> dict[str, list[tuple[int, float]]]:
        """(tick, error) of the counted reaches of each active virtual goal (diagnostics)."""
        return {gid: list(zip(st.reaches, st.errors, strict=True)) for gid, st in self.active.items()}


# --- internal scalars from the percept's objects ---------------------------------------


class ObjectMotion:
    """Internal scalars of object motion between successive percepts.

    An object is matched to the previous percept by track id, else (the tracker may give an
    object that jumped a new id) to the nearest previous object of the same class.
    focus_class, focus_moved (m), objects_moved (m, the largest move), moved_class (its
    class), moved_gripper_distance (m, from the gripper to that object before it moved) and
    near_class (the class of the object nearest to the gripper now, '' if none) and
    since_holding (percepts since the holding sensor was last on: 0 = on now, 1000 if never;
    a piece the gripper lets go of moves by itself for a percept or two: it drops, and its
    blob shifts as the arm uncovers it).

    An object missing from the previous percept (the arm hid it) is matched to its last
    sighting within ``recall`` percepts: pushed, a small brick went under the arm and came
    back in view 1-3 percepts later elsewhere; matching only successive percepts missed 3 of
    the 7 pushes of the orange brick in 290 steps, and the push goal was dropped with 4
    reaches (bootstrap seed 9, session 9). ``recall`` stays below the supply's refill delay
    (15): a brick put down for one that fell off the table is not that one moved.
    """

    # things the gripper acts on (areas and the basket are places, not objects)
    near_classes = ("green_brick", "orange_brick", "button", "box", "assembled_piece")

    def __init__(self, side: str = "right", recall: int = 8) -> None:
        self.side = side
        self.recall = recall
        self._prev: list[PerceivedObject] = []
        self._gone: dict[int, tuple[PerceivedObject, int]] = {}  # track id -> (last sighting, percepts since)
        self._since_held = HELD_NEVER  # percepts since the holding sensor was last on

    @staticmethod
    def _match(o: PerceivedObject, pools: tuple[list[PerceivedObject], ...]) -> PerceivedObject | None:
        """The same track in the previous percept, else its last sighting; else the nearest
        object of its class in the previous percept, else among the last sightings."""
        for pool in pools:
            same = [q for q in pool if q.track_id == o.track_id and len(q.position) == len(o.position)]
            if same:
                return same[0]
        for pool in pools:
            cands = [q for q in pool if q.cls == o.cls and len(q.position) == len(o.position)]
            if cands:
                return min(cands, key=lambda q: (math.dist(q.position, o.position), q.track_id))
        return None

    def _remember_gone(self, p: Percept) -> None:
        """Objects of the previous percept missing from this one, kept ``recall`` percepts."""
        now = {o.track_id for o in p.objects}
        self._gone = {tid: (q, n + 1) for tid, (q, n) in self._gone.items()
                      if tid not in now and n + 1 <= self.recall}
        for q in self._prev:
            if q.track_id not in now:
                self._gone[q.track_id] = (q, 1)

    def step(self, p: Percept) -> dict[str, Any]:
        moved: dict[int, tuple[float, PerceivedObject]] = {}
        pools = (self._prev, [q for q, _ in self._gone.values()])
        for o in p.objects:
            q = self._match(o, pools)
            if q is not None:
                moved[o.track_id] = (math.dist(q.position, o.position), q)
        self._remember_gone(p)
        self._prev = list(p.objects)
        if p.scalars.get("holding", 0.0) > 0.5:
            self._gone = {}  # what the gripper carries and puts down moved by the robot's hand
            self._since_held = 0
        else:
            self._since_held = min(HELD_NEVER, self._since_held + 1)
        focus = next((o for o in p.objects if o.track_id == p.focus), None)
        big = max(
            ((d, tid, q) for tid, (d, q) in moved.items()), key=lambda x: (x[0], -x[1]),
            default=None,
        )
        out: dict[str, Any] = {
            "focus_class": focus.cls if focus is not None else "",
            "focus_moved": moved[p.focus][0] if p.focus in moved else 0.0,
            "objects_moved": 0.0,
            "moved_class": "",
            "moved_gripper_distance": 1e3,
            "near_class": "",
            "since_holding": float(self._since_held),
        }
        near = [(float(o.distance[self.side]), o.track_id, o.cls) for o in p.objects
                if self.side in o.distance and o.cls in self.near_classes]
        if near:
            out["near_class"] = min(near)[2]
        if big is not None and big[0] > 0.0:
            d, tid, q = big
            obj = next(o for o in p.objects if o.track_id == tid)
            out["objects_moved"] = d
            out["moved_class"] = obj.cls
            out["moved_gripper_distance"] = float(q.distance.get(self.side, 1e3))
        return out
