"""Learning the drive-goal graph: sub-goal edges and goals that reduce a drive.

Two rules, applied after every step (what they produce is applied to the in-memory graph at
once, so it counts from the next step, and written to LTM, so it survives a restart):

1. Sub-goals (section 4.3.4). When goal B becomes available because its context came to
   hold (context false for at least ``min_blocked`` steps in a row, true now, predicate not
   yet true), the most recent goal A achieved (rising edge of its predicate) in the last
   ``subgoal_window`` steps, and while B was blocked, is taken as what made B reachable.
   A becomes a sub-goal of B: the edge B -> A (``src`` the parent B, ``dst`` the sub-goal
   A, origin ``learned``) - the dashed 'G3 -> G8' of Fig. 8: asking a human (G3) made a
   piece graspable (G8), so G8 now passes its activation to G3. Nothing is learned when
   A and B are already on one path (the graph explains it), or when the robot was pursuing
   B or a goal of B's chain at the previous step (the pursuit explains it; in 4.3.4 it was
   exploring for novelty, G1). When several goals of one chain are unlocked at once (G7,
   G9, G11 and G8 in Fig. 8) only the deepest (G8) gets the edge: its ancestors reach A
   through it. Goals that only serve ``exclude_drives`` (G1 and G2 are reached all the time
   by exploration and a surprised world model) are never taken as A, except virtual goals
   (stepping stones, section 3.3). An unlocking within ``self_window`` steps of a change of
   the robot's own body state (``self_vars``: it put a piece down, grasped one) is its own
   doing and teaches nothing (an operator who happened to arrive then did not free the
   gripper). A is only a goal whose context held as it was reached (one the robot could have
   pursued then): the switch's G4, "the light jumped", reached by the helper's hand after the
   button's removal, is no means of the robot's.
   When the unlocking itself is the robot's doing (a self change, or its pursuit), one of B's
   context conditions that reads none of ``self_vars`` may still have come to hold earlier in
   B's blocked period, with no goal of B's chain reached just before (``self_window``): then A
   is the most recent goal reached within ``subgoal_window`` steps before that condition rose
   (and while B was blocked). The helper's refill (bricks on the table) came while the robot
   held a piece, and B (G8) became available only when the robot put it down (Fig. 10 seed 9,
   session 8).
2. Goals for a drive. When a drive of a kind in ``goal_drive_kinds`` is reduced while the
   robot was not pursuing a goal of that drive and no goal of that drive was reached in the
   last ``explain_window`` steps, the change of the percept that came with the reduction
   becomes a new goal (origin ``discovered``) linked drive -> goal: each scalar of
   ``goal_vars`` that changed gives ``name > m`` (it rose) or ``name < m`` (it fell), with m
   the midpoint of its old and new value. A goal with the same predicate is reused (its edge
   gets one more piece of evidence). A predicate equal to the drive's own ``satisfied``
   expression (the human drive's ``thumbs_up > 0.5``) restates the need and is not learned:
   such a goal, with no policy to reach it and first in ties as a learned goal, had the
   robot explore through a whole collector visit.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import msgspec
import numpy as np

from motive.messages.ltm import Edge, Goal
from services.motivation.graph import DriveGoalGraph, StepView


class LearningConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    subgoals: bool = True  # rule 1
    subgoal_window: int = 30  # steps between achieving A and B becoming available
    # B must have been blocked (context false) this many steps in a row, and A reached while
    # it was: a context that flickers for a step (an occluded object) teaches nothing. Not
    # more than 2: a helper called just before B got blocked (the energy drive's request for
    # light as the bricks ran out) arrives and refills the table after the helper's delay
    # (3 steps) less the step of the request; at 3 that G3 -> G8 was never learned
    min_blocked: int = 2
    # goals serving only these drives are never taken as A: G1 (novelty) and G2 (effectance)
    # are reached all the time by exploration and a surprised world model
    exclude_drives: list[str] = msgspec.field(default_factory=lambda: ["novelty", "effectance"])
    # the robot's own body state: an unlocking that comes with a change of one of these (the
    # robot put a piece down, grasped one) is its own doing and teaches nothing about A
    self_vars: list[str] = msgspec.field(
        default_factory=lambda: ["holding", "gripper_free", "piece_in_gripper", "assembled_in_gripper"]
    )
    self_window: int = 3  # ...in this step or the previous ones (perception lags a step or two)
    # extinction of learned sub-goal edges (0: off): A reached while B blocked, and B still
    # blocked this many steps later -> the edge B -> A loses one piece of evidence
    extinction_window: int = 10
    goals: bool = True  # rule 2
    goal_drive_kinds: list[str] = msgspec.field(default_factory=lambda: ["operational"])
    explain_window: int = 3  # a goal of the drive reached this recently explains a reduction
    # scalars a discovered goal may be made of (state-like ones, not speeds or distances)
    goal_vars: list[str] = msgspec.field(
        default_factory=lambda: [
            "light", "human_present", "verifier_present", "collector_present", "thumbs_up",
            "holding", "gripper_free", "piece_in_gripper", "assembled_in_gripper", "assembled",
            "in_storage", "pieces_in_storage", "piece_in_assembly_area", "pieces_in_basket",
            "basket_present", "bricks_on_table", "button_present",
        ]
    )
    min_change: float = 0.05  # smaller changes of a goal var are noise
    id_prefix: str = "L"  # ids of discovered goals: L1, L2, ...


@dataclass
class Learned:
    kind: str  # edge_learned | goal_learned
    edge: Edge  # for an extinction (detail rule "extinction"): the edge with its new evidence
    goal: Goal | None = None  # the new goal (goal_learned)
    add_evidence: int = 0  # > 0: the edge existed, grow its evidence
    detail: dict[str, str | float] = field(default_factory=dict)


class Rise(NamedTuple):
    """A context condition's value at the last step, the tick it last came to hold, and
    whether the robot's progress on its goal's chain explains that."""

    holds: bool
    tick: int
    explained: bool


class Learner:
    def __init__(self, cfg: LearningConfig, drive_kinds: Mapping[str, str],
                 satisfied: Mapping[str, str] | None = None) -> None:
        self.cfg = cfg
        self.drive_kinds = dict(drive_kinds)
        # each drive's own "need met" expression: a discovered goal equal to it restates the
        # need (the verifier's thumbs-up is what reduces the human drive) and teaches nothing
        self.satisfied = {d: " ".join(e.split()) for d, e in (satisfied or {}).items() if e}
        self.recent: deque[tuple[int, str]] = deque()  # (tick, goal) achievements, oldest first
        self.next_id = 1
        self._ids: list[str] | None = None
        self._blocked = np.zeros(0, dtype=np.int64)  # consecutive steps with the context false
        self.last_self_change = -(10**9)  # tick of the last change of the robot's body state
        self.trials: list[tuple[int, str, str]] = []  # (tick A reached, B, A) of learned edges B -> A
        self._conds: dict[tuple[str, int], Rise] = {}  # (goal, context position) -> its last rise

    def adopt(self, goals: list[Goal]) -> None:
        p = self.cfg.id_prefix
        for g in goals:
            if g.id.startswith(p) and g.id[len(p) :].isdigit():
                self.next_id = max(self.next_id, int(g.id[len(p) :]) + 1)

    def reset(self) -> None:
        self.trials = []
        self._conds = {}
        self.recent.clear()
        self.last_self_change = -(10**9)
        self._ids = None
        self._blocked = np.zeros(0, dtype=np.int64)

    def _blocked_before(self, view: StepView) -> np.ndarray:
        """Consecutive blocked steps of each goal up to the previous step (aligned with
        ``view.ids``); then counts this step."""
        if self._ids is not view.ids:
            old = dict(zip(self._ids or [], self._blocked.tolist(), strict=True))
            self._blocked = np.array([old.get(g, 0) for g in view.ids], dtype=np.int64)
            self._ids = view.ids
        before = self._blocked.copy()
        self._blocked = np.where(view.ok, 0, self._blocked + 1)
        return before

    def _self_changed(self, env: Mapping[str, Any], prev: Mapping[str, Any] | None) -> bool:
        """Did the robot's own body state change in this step (``self_vars``)?"""
        if prev is None:
            return False
        for v in self.cfg.self_vars:
            a, b = prev.get(v), env.get(v)
            if isinstance(a, int | float) and isinstance(b, int | float) and abs(a - b) > 0.5:
                return True
        return False

    def _serves_only_excluded(self, graph: DriveGoalGraph, gid: str) -> bool:
        node = graph.goals.get(gid)
        if node is None or node.goal.origin == "virtual":
            return False
        drives = graph.goal_drives(gid)
        return bool(drives) and drives <= set(self.cfg.exclude_drives)

    @staticmethod
    def _could_pursue(view: StepView, gid: str) -> bool:
        """Was ``gid``'s context true at the previous step (could the robot have pursued it
        as it came about)? A goal reached while its context ruled it out is a side effect,
        no means the robot has: G4 (the switch, "the light jumped") reached by the helper
        who turned the light on after the button's removal, perceived a step after the
        helper (G3), was taken for what brought the bricks (G8 -> G4)."""
        i = view.index.get(gid)
        if i is None or not bool(view.known_prev[i]):
            return True
        return bool(view.prev_ok[i])

    def step(
        self,
        tick: int,
        graph: DriveGoalGraph,
        view: StepView,
        achieved_rising: list[str],
        reduced: list[str],
        selected_before: str,
        env: Mapping[str, Any],
        prev: Mapping[str, Any] | None,
    ) -> list[Learned]:
        out: list[Learned] = []
        if not (self.cfg.subgoals or self.cfg.goals):
            return out
        w = self.cfg.subgoal_window
        for gid in achieved_rising:
            if not self._serves_only_excluded(graph, gid) and self._could_pursue(view, gid):
                self.recent.append((tick, gid))
        while self.recent and self.recent[0][0] < tick - max(w, self.cfg.explain_window):
            self.recent.popleft()
        blocked = self._blocked_before(view)
        if self._self_changed(env, prev):
            self.last_self_change = tick
        if self.cfg.subgoals and self.cfg.extinction_window > 0:
            out += self._extinction(tick, graph, view, achieved_rising)
        if self.cfg.subgoals:
            self._note_rises(tick, graph, view)
            if tick - self.last_self_change > self.cfg.self_window:
                out += self._subgoals(tick, graph, view, selected_before, blocked)
            else:  # the unlocking is the robot's own doing: only an earlier condition teaches
                unlocked = [view.ids[i] for i in view.unlocked() if blocked[i] >= self.cfg.min_blocked]
                for b in graph.deepest(unlocked) if unlocked else []:
                    out += self._earlier_edge(tick, b, int(blocked[view.index[b]]), graph)
        if self.cfg.goals and prev is not None:
            out += self._goals(tick, graph, reduced, selected_before, env, prev)
        return out

    def _extinction(
        self, tick: int, graph: DriveGoalGraph, view: StepView, achieved_rising: list[str],
    ) -> list[Learned]:
        """Test the learned sub-goal edges B -> A whose A was just reached while B was blocked
        (one open trial per edge)."""
        out: list[Learned] = []
        open_ = {(b, a) for _, b, a in self.trials}
        for a in achieved_rising:
            for (src, dst), e in graph.edges.items():
                if dst != a or e.src_kind != "goal" or e.origin != "learned" or src not in view.index:
                    continue
                i = view.index[src]
                if not view.ok[i] and not view.achieved[i] and (src, a) not in open_:
                    self.trials.append((tick, src, a))
                    open_.add((src, a))
        keep: list[tuple[int, str, str]] = []
        for t, b, a in self.trials:
            e = graph.edges.get((b, a))
            i = view.index.get(b)
            if e is None or i is None or view.ok[i] or view.achieved[i]:
                continue  # the edge is gone, or B became reachable: the trial is over
            if tick - t < self.cfg.extinction_window:
                keep.append((t, b, a))
                continue
            left = max(0, e.evidence - 1)
            out.append(
                Learned(
                    "edge_learned",
                    msgspec.structs.replace(e, evidence=left),
                    detail={
                        "src": b, "dst": a, "rule": "extinction", "evidence": float(left),
                        "why": f"{a} reached at tick {t} but {b} still blocked at tick {tick}",
                    },
                )
            )
        self.trials = keep
        return out

    def _note_rises(self, tick: int, graph: DriveGoalGraph, view: StepView) -> None:
        """Record, for each goal's context conditions that read none of ``self_vars``, the tick
        each came to hold and whether the robot's progress explains it: a goal of that goal's
        chain reached in the last ``self_window`` steps (a brick put in the assembly area, G9,
        makes the next brick the one to assemble)."""
        values = view.values
        self_vars = set(self.cfg.self_vars)
        progress = {g for t, g in self.recent if t >= tick - self.cfg.self_window}
        for gid, gi in view.index.items():
            for k, (ci, _) in enumerate(graph.ctx_i[gi]):
                if graph.table.exprs[ci].names & self_vars:
                    continue
                now = bool(values[ci])
                old = self._conds.get((gid, k))
                if old is None:
                    self._conds[(gid, k)] = Rise(now, -(10**9), False)
                elif now and not old.holds:
                    explained = any(g == gid or graph.linked(g, gid) for g in progress)
                    self._conds[(gid, k)] = Rise(True, tick, explained)
                elif now != old.holds:
                    self._conds[(gid, k)] = old._replace(holds=now)

    def _earlier_edge(self, tick: int, b: str, blocked: int, graph: DriveGoalGraph) -> list[Learned]:
        """The edge ``b`` -> A for an unlocking of ``b`` that the robot completed itself: a
        condition of ``b``'s context that reads no body state came to hold earlier in its
        blocked period, unexplained by the robot's progress on ``b``'s chain, within
        ``subgoal_window`` steps after A was reached ([] if there is none)."""
        w = self.cfg.subgoal_window
        best: tuple[int, str] | None = None
        gi = graph.index.get(b)
        if gi is None:
            return []
        for k in range(len(graph.ctx_i[gi])):
            st = self._conds.get((b, k))
            if st is None or not st.holds or st.explained or not (tick - blocked < st.tick < tick):
                continue
            rise = st.tick
            before = [(t, g) for t, g in self.recent if rise - w <= t <= rise and t >= tick - blocked and g != b]
            if not before:
                continue
            t_a = max(t for t, _ in before)
            a = sorted(g for t, g in before if t == t_a)[0]
            explained = a not in graph.goals or b in graph.descendants(a) | graph.ancestors(a)
            if not explained and (best is None or t_a > best[0]):
                best = (t_a, a)
        return [] if best is None else [self._edge(b, best[1], best[0], tick, "subgoal_earlier")]

    def _subgoals(
        self, tick: int, graph: DriveGoalGraph, view: StepView, selected_before: str,
        blocked: np.ndarray,
    ) -> list[Learned]:
        out: list[Learned] = []
        recent = [(t, g) for t, g in self.recent if t >= tick - self.cfg.subgoal_window]
        if not recent:
            return out
        # goals whose context has just come to hold (and that are not achieved yet), after
        # being blocked for at least min_blocked steps
        unlocked = [view.ids[i] for i in view.unlocked() if blocked[i] >= self.cfg.min_blocked]
        if not unlocked:
            return out
        # the most recent achievement; ties (same tick) by goal id
        t_a = max(t for t, _ in recent)
        # a goal whose own sub-goal was unlocked too is covered by it (activation reaches A
        # through that sub-goal): learn for the deepest ones only, e.g. G8 rather than G7..G9
        unlocked = graph.deepest(unlocked)
        cands_a = sorted({g for t, g in recent if t == t_a})
        around = {a: graph.descendants(a) | graph.ancestors(a) for a in cands_a}
        for b in unlocked:
            if selected_before and selected_before in graph.goals and graph.linked(selected_before, b):
                # the robot was working on b's own chain: that explains it, unless a condition
                # of b came to hold earlier without it
                out += self._earlier_edge(tick, b, int(blocked[view.index[b]]), graph)
                continue
            if t_a < tick - int(blocked[view.index[b]]):
                continue  # A was reached before B got blocked: no evidence
            cands = sorted(g for t, g in recent if t == t_a and g != b)
            if not cands:
                continue
            a = cands[0]
            if a not in graph.goals or b in around.get(a, ()):
                continue  # explained by the graph as it is
            out.append(self._edge(b, a, t_a, tick, "subgoal"))
        return out

    @staticmethod
    def _edge(b: str, a: str, t_a: int, tick: int, rule: str) -> Learned:
        why = f"{a} reached at tick {t_a} made {b} available at tick {tick}"
        if rule == "subgoal_earlier":
            why += " (a condition of its context came to hold after it; the robot completed the rest)"
        edge = Edge(src=b, dst=a, src_kind="goal", origin="learned", evidence=1)
        return Learned("edge_learned", edge, detail={"src": b, "dst": a, "rule": rule, "why": why})

    def _goals(
        self,
        tick: int,
        graph: DriveGoalGraph,
        reduced: list[str],
        selected_before: str,
        env: Mapping[str, Any],
        prev: Mapping[str, Any],
    ) -> list[Learned]:
        out: list[Learned] = []
        for d in reduced:
            if self.drive_kinds.get(d) not in self.cfg.goal_drive_kinds:
                continue
            mine = graph.drive_goals(d)
            if selected_before in mine:
                continue  # the robot was after this drive's goal: not exploration
            since = tick - self.cfg.explain_window
            if any(g in mine for t, g in self.recent if t >= since):
                continue  # a known goal explains it
            parts = []
            for v in self.cfg.goal_vars:
                if v not in env or v not in prev:
                    continue
                try:
                    a, b = float(prev[v]), float(env[v])
                except (TypeError, ValueError):
                    continue
                if abs(b - a) < self.cfg.min_change:
                    continue
                m = round((a + b) / 2.0, 6)
                parts.append(f"{v} > {m:g}" if b > a else f"{v} < {m:g}")
            if not parts:
                continue
            predicate = " and ".join(parts)
            if self.satisfied.get(d) == predicate:
                continue  # the drive's own satisfaction condition, not a way to reach it
            existing = next(
                (n.goal for n in graph.goals.values() if n.goal.predicate == predicate), None
            )
            if existing is not None:
                key = (d, existing.id)
                edge = Edge(src=d, dst=existing.id, src_kind="drive", origin="learned", evidence=1)
                if key in graph.edges:
                    old = graph.edges[key]
                    edge = msgspec.structs.replace(old, evidence=old.evidence + 1)
                    out.append(Learned("edge_learned", edge, add_evidence=1,
                                       detail={"src": d, "dst": existing.id, "rule": "evidence"}))
                else:
                    out.append(Learned("edge_learned", edge,
                                       detail={"src": d, "dst": existing.id, "rule": "drive"}))
                continue
            gid = f"{self.cfg.id_prefix}{self.next_id}"
            self.next_id += 1
            goal = Goal(
                id=gid, name=f"reduces_{d}_{gid}", predicate=predicate, origin="discovered",
                created_tick=tick, doc=f"{d} was reduced at tick {tick} when {predicate}",
            )
            edge = Edge(src=d, dst=gid, src_kind="drive", origin="learned", evidence=1)
            out.append(Learned("goal_learned", edge, goal=goal,
                               detail={"drive": d, "predicate": predicate}))
        return out
