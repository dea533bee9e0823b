"""Effectance: the world model's prediction error, effects, and virtual goals.

The effectance drive itself is a designer drive (drives.yaml) over the internal scalar
``prediction_error`` through the Fig. 6-left function. This module supplies that scalar and
manages virtual goals (sections 3.2 and 4.2):

* prediction error: the executive publishes ``WorldModelError`` on ``policies/world_model``.
  For percept tick k the error used is the newest one with tick <= k that is at most
  ``stale_ticks`` old (0 otherwise), so a replay of the same messages gives the same values.
* effect: an unpredicted change, i.e. ``prediction_error > effect_error`` while one of the
  designer's ``effects`` detectors holds (e.g. the focus object moved while the gripper
  touched it, or the holding sensor turned on).
* virtual goal: created at that point, with a predicate that describes the region of percept
  space where the effect happened (the detector's ``region`` templates filled with the
  current values, e.g. ``focus_class == 'orange_brick' and focus_distance < 0.05 and
  gripper_speed > 0.01``), origin ``virtual``, linked effectance -> goal. Its activation is
  the effectance drive's weighted value (high while the effect is unpredicted).
* retirement: once it is reached consistently (``retire_reaches`` rising edges of its
  predicate within the last ``retire_window`` steps) while the prediction error is low (the
  mean error at its last ``retire_reaches`` reaches below ``retire_error``), it is retired
  (goal ``retired`` in LTM, event). The utility model learned for it is kept in LTM by the
  executive as a skill.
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
            # the object in focus moved more than 1 cm while the gripper was on it
            when="focus_moved > 0.01 and focus_distance < 0.05",
            region=[
                "focus_class == '{focus_class}'",
                "focus_distance < 0.05",
                "gripper_speed > 0.01",
            ],
            target={"object": "{focus_class}", "effect": "push"},
        ),
        EffectSpec(
            name="grasp",
            # the holding sensor turned on
            when="delta(holding) > 0.5",
            region=["delta(holding) > 0.5", "focus_class == '{focus_class}'"],
            target={"object": "{focus_class}", "effect": "grasp"},
        ),
    ]


class EffectanceConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    drive: str = "effectance"  # the drive virtual goals are linked to
    stale_ticks: int = 3  # a prediction error older than this is treated as 0
    effect_error: float = 0.3  # e above this: the change was not predicted
    effects: list[EffectSpec] = msgspec.field(default_factory=_default_effects)
    retire_error: float = 0.1  # retire only when the error at recent reaches is below this
    retire_window: int = 50  # steps
    retire_reaches: int = 5  # reaches within the window that count as 'consistently'
    max_active: int = 8  # at most this many unretired virtual goals
    id_prefix: str = "V"  # virtual goal ids: V1, V2, ...


@dataclass
class VirtualGoalState:
    goal: Goal
    reaches: deque[int] = field(default_factory=deque)  # ticks of the last reaches
    errors: deque[float] = field(default_factory=deque)  # error at each of those reaches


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
        self.effects = [(e, compile_expr(e.when)) for e in cfg.effects]
        for e in cfg.effects:
            for part in e.region:
                if not part.strip():
                    raise ValueError(f"effect {e.name}: empty region part")
        self.active: dict[str, VirtualGoalState] = {}
        self.next_id = 1

    # --- prediction error ----------------------------------------------------------------
    def on_error(self, msg: WorldModelError) -> None:
        """From the bus thread."""
        if not math.isfinite(msg.error) or msg.error < 0:
            raise ValueError(f"prediction error must be finite and >= 0, got {msg.error}")
        with self._lock:
            self._errors.append((msg.tick, float(msg.error)))
            self.received += 1

    def error_at(self, tick: int) -> float:
        with self._lock:
            best: tuple[int, float] | None = None
            for t, e in self._errors:
                if t <= tick and (best is None or t >= best[0]):
                    best = (t, e)
        if best is None or tick - best[0] > self.cfg.stale_ticks:
            return 0.0
        return best[1]

    # --- virtual goals -------------------------------------------------------------------
    def adopt(self, goals: Iterable[Goal]) -> None:
        """Take over the virtual goals already in LTM (after a restart)."""
        for g in goals:
            if g.origin != "virtual":
                continue
            if g.id.startswith(self.cfg.id_prefix) and g.id[len(self.cfg.id_prefix) :].isdigit():
                self.next_id = max(self.next_id, int(g.id[len(self.cfg.id_prefix) :]) + 1)
            if not g.retired:
                self.active.setdefault(g.id, VirtualGoalState(g))

    def detect(
        self,
        tick: int,
        env: Mapping[str, Any],
        prev: Mapping[str, Any] | None,
        error: float,
        achieved: Callable[[str], bool],
    ) -> Goal | None:
        """A new virtual goal if an unpredicted effect happened here and no goal covers it."""
        if error <= self.cfg.effect_error or len(self.active) >= self.cfg.max_active:
            return None
        for spec, when in self.effects:
            try:
                if not when.truth(env, prev):
                    continue
            except ExprError:
                continue
            # an unretired virtual goal already describes this point: nothing new
            if any(achieved(gid) for gid in self.active):
                return None
            try:
                values = _Env(env)
                parts = [p.format_map(values) for p in spec.region]
                target = {k: v.format_map(values) for k, v in spec.target.items()}
            except (KeyError, ValueError, IndexError):
                continue
            predicate = " and ".join(f"({p})" for p in parts)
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
            self.active[gid] = VirtualGoalState(goal)
            return goal
        return None

    def update(self, tick: int, reached: set[str], error: float) -> list[Goal]:
        """Count reaches; return the virtual goals to retire now."""
        out: list[Goal] = []
        w = self.cfg.retire_window
        for gid, st in list(self.active.items()):
            if gid in reached:
                st.reaches.append(tick)
                st.errors.append(error)
            while st.reaches and st.reaches[0] <= tick - w:
                st.reaches.popleft()
                st.errors.popleft()
            n = self.cfg.retire_reaches
            if len(st.reaches) >= n:
                recent = list(st.errors)[-n:]
                if sum(recent) / n < self.cfg.retire_error:
                    out.append(msgspec.structs.replace(st.goal, retired=True))
                    del self.active[gid]
        return out


# --- internal scalars from the percept's objects ---------------------------------------


class ObjectMotion:
    """focus_class, focus_moved and objects_moved from successive percepts (by track id)."""

    def __init__(self) -> None:
        self._pos: dict[int, list[float]] = {}

    def step(self, p: Percept) -> dict[str, Any]:
        objs: dict[int, PerceivedObject] = {o.track_id: o for o in p.objects}
        moved: dict[int, float] = {}
        for tid, o in objs.items():
            old = self._pos.get(tid)
            if old is not None and len(old) == len(o.position):
                moved[tid] = math.dist(old, o.position)
        self._pos = {tid: list(o.position) for tid, o in objs.items()}
        focus = objs.get(p.focus)
        return {
            "focus_class": focus.cls if focus is not None else "",
            "focus_moved": moved.get(p.focus, 0.0),
            "objects_moved": max(moved.values(), default=0.0),
        }
