"""One cognitive step of the motivation, without the bus: Percept -> MotivationState + events.

Order of a step (tick k):

1. env = percept scalars + internal scalars (novelty, novelty_best, prediction_error,
   focus_class, focus_moved, objects_moved, moved_class, moved_gripper_distance, tick);
   ``prev`` is the env of step k-1.
2. every drive is evaluated and weighted (drives.py).
3. activation is propagated down the graph, contexts and predicates are evaluated, the most
   activated available goal is selected (graph.py).
4. goals reached (rising edge of the predicate) and drives reduced become events.
5. effectance: reaches of virtual goals are counted, consistent ones retired, a new
   unpredicted effect creates a virtual goal (effectance.py).
6. learning (learning.py). 5 and 6 change the graph for step k+1, never the state of step k.

Nothing here reads a clock or an unseeded RNG: the same percepts (and prediction errors)
give the same states.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np

from motive.messages import (
    DriveState,
    GoalActivation,
    MotivationEvent,
    MotivationState,
    Percept,
)
from motive.messages.ltm import DeleteEdge, DriveRef, Edge, Goal, LtmChange
from services.motivation.config import MotivationConfig
from services.motivation.drives import DriveSet
from services.motivation.effectance import Effectance, ObjectMotion
from services.motivation.graph import DriveGoalGraph, GraphError
from services.motivation.learning import Learner
from services.motivation.novelty import Novelty, NoveltyError
from services.motivation.spec import DrivesSpec, spec_hash
from services.motivation.store import GraphData, ops_for

log = logging.getLogger("motivation")


@dataclass
class StepResult:
    state: MotivationState
    events: list[MotivationEvent]
    writes: list[Any] = field(default_factory=list)  # LTM write ops
    errors: list[str] = field(default_factory=list)


class Motivation:
    def __init__(self, cfg: MotivationConfig, spec: DrivesSpec, graph_data: GraphData) -> None:
        self.cfg = cfg
        for name, c in cfg.coefficients.items():
            if name not in spec.drives:
                raise ValueError(
                    f"coefficients.{name}: no such drive; the drives are {list(spec.drives)}"
                )
            if c < 0:
                raise ValueError(f"coefficients.{name}: must be >= 0, got {c}")
            spec.drives[name] = msgspec.structs.replace(spec.drives[name], coefficient=c)
        self.spec = spec
        self.drives = DriveSet(spec)
        self.graph = DriveGoalGraph(
            list(spec.drives), cfg.decay, cfg.min_activation, cfg.min_evidence, cfg.selection,
            cfg.context_grace,
        )
        self.errors = 0
        self.rejected_items: list[str] = []
        for g in graph_data.goals:
            self._add_goal(g)
        for e in graph_data.edges:
            self._add_edge(e)
        self.graph.ensure_compiled()
        self.novelty = Novelty(cfg.novelty, cfg.seed)
        self.effectance = Effectance(cfg.effectance)
        self.effectance.adopt(graph_data.goals)
        self.learner = Learner(
            cfg.learning, {n: d.kind for n, d in spec.drives.items()},
            {n: getattr(d.regulation, "satisfied", None) or "" for n, d in spec.drives.items()},
        )
        self.learner.adopt(graph_data.goals)
        self.reset()

    def drive_refs(self, source: str = "") -> list[DriveRef]:
        return [
            DriveRef(name=n, kind=d.kind, spec_hash=spec_hash(d), source=source, doc=d.doc)
            for n, d in self.spec.drives.items()
        ]

    def reset(self) -> None:
        """Forget the step state (a new run or a replay), keep the graph."""
        self.drives = DriveSet(self.spec)
        self.novelty = Novelty(self.cfg.novelty, self.cfg.seed)
        self.motion = ObjectMotion(self.cfg.effectance.side)
        self.prev_env: dict[str, Any] | None = None
        self.prev2_env: dict[str, Any] | None = None
        self.prev_achieved: dict[str, bool] = {}
        self.graph.forget_steps()
        self.last_tick: int | None = None
        self.selected_before = ""
        self.learner.reset()
        self.error_log: dict[str, int] = {}

    # --- graph changes -------------------------------------------------------------------
    def _add_goal(self, g: Goal) -> bool:
        try:
            return self.graph.add_goal(g)
        except GraphError as exc:
            self.rejected_items.append(str(exc))
            log.error("goal rejected: %s", exc)
            return False

    def _add_edge(self, e: Edge) -> bool:
        try:
            return self.graph.add_edge(e)
        except GraphError as exc:
            self.rejected_items.append(str(exc))
            log.error("edge rejected: %s", exc)
            return False

    def apply_change(self, ch: LtmChange) -> None:
        """A change made in LTM by another writer."""
        item = ch.item
        if ch.kind == "goal" and isinstance(item, Goal) and ch.op == "put":
            self._add_goal(item)
            if item.origin == "virtual":
                self.effectance.adopt([item])
                if item.retired:
                    self.effectance.active.pop(item.id, None)
        elif ch.kind == "edge":
            if ch.op == "put" and isinstance(item, Edge):
                self._add_edge(item)
            elif ch.op == "delete" and "->" in ch.id:
                src, dst = ch.id.split("->", 1)
                self.graph.remove_edge(src, dst)

    # --- the step ------------------------------------------------------------------------
    def _env(self, p: Percept) -> tuple[dict[str, Any], list[str]]:
        errors: list[str] = []
        env: dict[str, Any] = dict(p.scalars)
        env.update(self.motion.step(p))
        env["tick"] = float(p.tick)
        env["prediction_error"] = self.effectance.error_at(p.tick)
        env["virtual_error"] = self.effectance.virtual_error()
        try:
            env["novelty"], env["novelty_best"] = self.novelty.step(env)
        except NoveltyError as exc:
            errors.append(str(exc))
            prev = self.prev_env or {}
            env["novelty"] = prev.get("novelty", 0.0)
            env["novelty_best"] = prev.get("novelty_best", 0.0)
        return env, errors

    def step(self, p: Percept) -> StepResult:
        if self.last_tick is not None and p.tick < self.last_tick and self.cfg.reset_on_rewind:
            log.warning("percept tick went back from %d to %d: resetting", self.last_tick, p.tick)
            self.reset()
        env, errors = self._env(p)
        prev = self.prev_env
        tick = p.tick
        # 2. drives
        values = self.drives.step(env, prev)
        weighted = {v.name: v.weighted for v in values}
        errors += [v.error for v in values if v.error]
        # 3. graph
        if prev is None:
            changed = None
        else:
            changed = {k for k, v in env.items() if k not in prev or prev[k] != v}
            changed |= {k for k in prev if k not in env}
        view, sel = self.graph.step(weighted, env, prev, changed)
        graph_errors = self._graph_errors(tick) if self.graph.table.errors else []
        # 4. events: goals reached, drives reduced
        events: list[MotivationEvent] = []
        rising_idx = view.rising()
        rising = [view.ids[i] for i in rising_idx]
        for i in rising_idx:
            gid = view.ids[i]
            events.append(
                MotivationEvent(
                    tick=tick, kind="goal_achieved", goal_id=gid, drive=view.status(i).drive,
                    detail={"pursued": float(gid == self.selected_before),
                            "activation": round(float(view.prev_act[i]), 6)},
                )
            )
        reduced = [v.name for v in values if v.reduced]
        for v in values:
            if v.reduced:
                mine = self.graph.drive_goals(v.name)
                events.append(
                    MotivationEvent(
                        tick=tick, kind="drive_reduced", drive=v.name,
                        detail={"raw": round(v.raw, 6),
                                "goals": ",".join(g for g in rising if g in mine)},
                    )
                )
        # 5. effectance: virtual goals
        writes: list[Any] = []
        err = env["prediction_error"]
        retired_now = []  # put in the graph after this step's view is used (a retired goal
        # leaves the compiled graph: the view's indices would no longer match)
        for g in self.effectance.update(tick, set(rising), err):
            retired_now.append(g)
            writes += ops_for(goal=g)
            events.append(
                MotivationEvent(tick=tick, kind="virtual_goal_retired", goal_id=g.id,
                                drive=self.cfg.effectance.drive,
                                detail={"predicate": g.predicate, "error": round(err, 6),
                                        "mastered": float(self.effectance.mastered(g))})
            )
        # the world model's error for the transition into tick k arrives after percept k
        # (the executive computes it from that percept): an effect is looked for one step
        # late, at the previous percept, with the error reported for exactly that tick
        vg = None
        e_prev = None
        eff_spec = self.spec.drives.get(self.cfg.effectance.drive)
        if (prev is not None and self.last_tick is not None and eff_spec is not None
                and eff_spec.virtual_goals):
            e_prev = self.effectance.error_of(self.last_tick)
            if e_prev is not None:
                vg = self.effectance.detect(self.last_tick, prev, self.prev2_env, e_prev)
        if vg is not None and e_prev is not None:
            edge = Edge(src=self.cfg.effectance.drive, dst=vg.id, src_kind="drive",
                        origin="learned", evidence=1)
            if self._add_goal(vg) and self._add_edge(edge):
                writes += ops_for(goal=vg, edge=edge)
                events.append(
                    MotivationEvent(tick=tick, kind="virtual_goal_created", goal_id=vg.id,
                                    drive=edge.src,
                                    detail={"predicate": vg.predicate, "error": round(e_prev, 6),
                                            "at_tick": float(vg.created_tick)})
                )
        # 6. learning
        for item in self.learner.step(
            tick, self.graph, view, rising, reduced, self.selected_before, env, prev,
        ):
            if item.detail.get("rule") == "extinction":
                e = item.edge
                if e.evidence < 1:  # forgotten: out of the graph and out of LTM
                    if not self.graph.remove_edge(e.src, e.dst):
                        continue
                    writes.append(DeleteEdge(src=e.src, dst=e.dst))
                elif self._add_edge(e):
                    writes += ops_for(edge=e)
                else:
                    continue
                events.append(MotivationEvent(tick=tick, kind=item.kind, goal_id=e.dst,
                                              detail=dict(item.detail)))
                continue
            if item.goal is not None and not self._add_goal(item.goal):
                continue
            if not self._add_edge(item.edge) and item.add_evidence == 0:
                continue
            writes += ops_for(item.goal, item.edge, item.add_evidence)
            events.append(
                MotivationEvent(tick=tick, kind=item.kind,
                                goal_id=item.goal.id if item.goal else item.edge.dst,
                                drive=item.edge.src if item.edge.src_kind == "drive" else "",
                                detail=dict(item.detail))
            )
        # the state of this step
        state = self._state(tick, values, view, sel, errors + graph_errors)
        for g in retired_now:
            self._add_goal(g)
        self.prev2_env = prev
        self.prev_env = env
        self.last_tick = tick
        self.selected_before = sel.goal
        if errors:
            self.errors += len(errors)
            for e in errors:
                n = self.error_log.get(e, 0)
                self.error_log[e] = n + 1
                if n == 0:
                    log.warning("tick %d: %s", tick, e)
        return StepResult(state, events, writes, errors + graph_errors)

    def _graph_errors(self, tick: int) -> list[str]:
        """The predicate/context errors of this step, each logged the first time it happens."""
        t = self.graph.table
        cur: dict[str, list[str]] = {}
        for i, msg in t.errors.items():
            gid = self.graph.ids[int(self.graph._owner[i])]
            cur.setdefault(f"goal expression {t.exprs[i].source!r}: {msg}", []).append(gid)
        out = []
        for key, gids in sorted(cur.items()):
            shown = ", ".join(sorted(gids)[:5]) + (" ..." if len(gids) > 5 else "")
            out.append(f"{key} (goal {shown})")
            if key not in self.error_log:
                self.error_log[key] = 1
                self.errors += 1
                log.warning("tick %d: %s (goal %s)", tick, key, shown)
        return out

    def _state(self, tick: int, values: list[Any], view: Any, sel: Any,
               errors: list[str]) -> MotivationState:
        drives = [
            DriveState(name=v.name, kind=v.kind, raw=v.raw, coefficient=v.coefficient,
                       weighted=v.weighted, satiated=v.satiated)
            for v in values
        ]
        k = self.cfg.max_reported_goals
        order = view.ranking()
        picked = order[:k].tolist() if k > 0 else order.tolist()
        if sel.goal and k > 0:
            si = view.index[sel.goal]
            if si not in picked:
                picked.append(si)
        goals = []
        for i in picked:
            st = view.status(i)
            goals.append(
                GoalActivation(goal_id=st.id, activation=st.activation, available=st.available,
                               inhibited_reason=st.reason, drive=st.drive)
            )
        achieved = np.flatnonzero(view.achieved)
        if k > 0:
            achieved = achieved[:k]
        reason = sel.reason
        if errors:
            reason += "; errors: " + "; ".join(errors[:3])
        return MotivationState(
            tick=tick, drives=drives, goals=goals, selected_goal=sel.goal,
            selected_drive=sel.drive, reason=reason,
            achieved=[view.ids[i] for i in achieved],
        )


def scalars_of(env: Mapping[str, Any]) -> dict[str, float]:
    return {k: float(v) for k, v in env.items() if isinstance(v, int | float)}
