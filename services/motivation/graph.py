"""The drive-goal graph: activation propagation, context inhibition and goal selection.

Nodes are the drives and the goals of the LTM; an edge (LTM ``Edge``) goes from a drive to a
goal, or from a goal to one of its sub-goals (``src`` is the parent, ``dst`` the sub-goal;
activation flows along the edge).

Propagation rule (one pass in topological order, numpy, linear in nodes + edges)::

    A[d, g] = max( w(d->g) * W_d ,  max over parents p of  decay * w(p->g) * A[d, p] )
    a(g)    = max over drives d of A[d, g];   drive(g) = the d that gives the max

where W_d = c_d * D_d is the drive's weighted value, w the edge's weight (1 by default) and
0 < decay < 1. Activation flows through every goal, available or not: an unreachable goal
still passes its drive's activation to the sub-goals that lead to it. Because decay < 1 a
goal always outranks its own sub-goals, so:

    the selected goal is the most activated AVAILABLE goal, where a goal is available when
    all its context conditions hold in the current percept and its predicate does not hold
    yet (it is not already achieved); activation must exceed ``min_activation``.

With the Fig. 8 chain task -> G7 -> G11 -> G9 -> G8 -> G10 this picks the step nearest the
top goal that can be done now: G7 while an assembled piece is in the gripper, otherwise G11,
G9, G8 (grasp a brick) or G10 (free the gripper), whichever is the first available going
down. Ties are broken by the goal id (string order), so the result is deterministic.
Retired goals and learned edges with ``evidence < min_evidence`` take no part.

Context conditions, predicates and the dependency cache: each is a motive.expr expression,
compiled once. An expression is re-evaluated only when one of the scalars it reads changed
since the previous step (or it reads prev()/delta()), so a step costs O(changed) evaluations
plus the O(nodes + edges) propagation.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motive.expr import Expr, ExprError, Node, compile_expr
from motive.messages.ltm import ContextCondition, Edge, Goal


class GraphError(ValueError):
    """A goal or edge that cannot be added (bad expression, unknown node, a cycle)."""


def _uses_history(node: Node) -> bool:
    if node.kind == "call" and node.value in ("prev", "delta"):
        return True
    return any(_uses_history(a) for a in node.args)


@dataclass
class GoalNode:
    goal: Goal
    predicate: Expr
    contexts: list[tuple[Expr, str]]

    @property
    def id(self) -> str:
        return self.goal.id


@dataclass
class GoalStatus:
    """One goal after a step."""

    id: str
    activation: float
    drive: str
    achieved: bool
    context_ok: bool
    reason: str  # "" when available

    @property
    def available(self) -> bool:
        return self.context_ok and not self.achieved


@dataclass
class Selection:
    goal: str  # "" if none
    drive: str
    activation: float
    reason: str
    path: list[str] = field(default_factory=list)  # drive, goal, ..., selected goal


class _ExprTable:
    """Every predicate/context expression of the graph, with a dependency-driven cache."""

    def __init__(self) -> None:
        self.exprs: list[Expr] = []
        self.history: list[int] = []
        self.by_name: dict[str, list[int]] = {}
        self.values: list[Any] = []
        self.errors: list[str] = []
        self.fresh = True

    def add(self, e: Expr) -> int:
        i = len(self.exprs)
        self.exprs.append(e)
        self.values.append(False)
        self.errors.append("")
        if _uses_history(e.ast):
            self.history.append(i)
        for n in e.names:
            self.by_name.setdefault(n, []).append(i)
        return i

    def _eval(self, i: int, env: Mapping[str, Any], prev: Mapping[str, Any] | None) -> None:
        try:
            self.values[i] = bool(self.exprs[i](env, prev))
            self.errors[i] = ""
        except ExprError as exc:
            self.values[i] = False
            self.errors[i] = exc.msg

    def evaluate(
        self, env: Mapping[str, Any], prev: Mapping[str, Any] | None, changed: set[str] | None
    ) -> int:
        """Re-evaluate what ``changed`` names affect (everything if None); returns the count."""
        if changed is None or self.fresh:
            for i in range(len(self.exprs)):
                self._eval(i, env, prev)
            self.fresh = False
            return len(self.exprs)
        dirty: set[int] = set(self.history)
        for n in changed:
            dirty.update(self.by_name.get(n, ()))
        for i in dirty:
            self._eval(i, env, prev)
        return len(dirty)


class DriveGoalGraph:
    """Goals, edges and the per-step evaluation. Not thread-safe: one owner thread."""

    def __init__(
        self,
        drives: Iterable[str],
        decay: float = 0.95,
        min_activation: float = 1e-6,
        min_evidence: int = 1,
    ) -> None:
        if not 0.0 < decay < 1.0:
            raise GraphError(f"decay must be in (0, 1), got {decay}")
        self.drive_names = list(drives)
        self.decay = decay
        self.min_activation = min_activation
        self.min_evidence = min_evidence
        self.goals: dict[str, GoalNode] = {}
        self.edges: dict[tuple[str, str], Edge] = {}
        self._dirty = True
        self.prev_status: dict[str, GoalStatus] = {}

    # --- building ----------------------------------------------------------------------
    def add_goal(self, goal: Goal) -> bool:
        """Insert or replace a goal; returns False if nothing changed."""
        old = self.goals.get(goal.id)
        if old is not None and old.goal == goal:
            return False
        try:
            pred = compile_expr(goal.predicate)
            ctx = [(compile_expr(c.expr), c.reason or c.expr) for c in goal.contexts]
        except ExprError as exc:
            raise GraphError(f"goal {goal.id}: {exc}") from None
        self.goals[goal.id] = GoalNode(goal, pred, ctx)
        self._dirty = True
        return True

    def add_edge(self, edge: Edge) -> bool:
        """Insert or replace an edge (cycles among goals are refused); False if unchanged."""
        key = (edge.src, edge.dst)
        if self.edges.get(key) == edge:
            return False
        if edge.src_kind == "goal":
            if edge.src == edge.dst:
                raise GraphError(f"edge {edge.src}->{edge.dst}: a self-loop")
            if self.reaches(edge.dst, edge.src):
                raise GraphError(f"edge {edge.src}->{edge.dst} would close a cycle")
        self.edges[key] = edge
        self._dirty = True
        return True

    def remove_edge(self, src: str, dst: str) -> bool:
        if self.edges.pop((src, dst), None) is None:
            return False
        self._dirty = True
        return True

    def children(self, gid: str) -> list[str]:
        return [d for (s, d), e in self.edges.items() if s == gid and e.src_kind == "goal"]

    def reaches(self, a: str, b: str) -> bool:
        """Is ``b`` reachable from goal ``a`` along goal->goal edges (a == b counts)?"""
        if a == b:
            return True
        kids: dict[str, list[str]] = {}
        for (s, d), e in self.edges.items():
            if e.src_kind == "goal":
                kids.setdefault(s, []).append(d)
        seen = {a}
        todo = [a]
        while todo:
            for k in kids.get(todo.pop(), ()):
                if k == b:
                    return True
                if k not in seen:
                    seen.add(k)
                    todo.append(k)
        return False

    def linked(self, a: str, b: str) -> bool:
        """Are goals ``a`` and ``b`` already on one path (either is an ancestor of the other)?"""
        return self.reaches(a, b) or self.reaches(b, a)

    def drive_goals(self, drive: str) -> set[str]:
        """Goals that receive activation from ``drive`` (directly or through sub-goals)."""
        out: set[str] = set()
        todo = [d for (s, d), e in self.edges.items() if s == drive and e.src_kind == "drive"]
        while todo:
            g = todo.pop()
            if g in out:
                continue
            out.add(g)
            todo.extend(self.children(g))
        return out

    # --- compiled form -------------------------------------------------------------------
    def _compile(self) -> None:
        ids = sorted(gid for gid, n in self.goals.items() if not n.goal.retired)
        self.ids = ids
        self.index = {g: i for i, g in enumerate(ids)}
        self.drive_index = {d: i for i, d in enumerate(self.drive_names)}
        n = len(ids)
        dsrc, ddst, dw = [], [], []
        gsrc, gdst, gw = [], [], []
        self.parents: list[list[tuple[str, str, float]]] = [[] for _ in range(n)]
        for (s, d), e in sorted(self.edges.items()):
            if d not in self.index:
                continue
            if e.origin == "learned" and e.evidence < self.min_evidence:
                continue
            if e.src_kind == "drive":
                if s not in self.drive_index:
                    continue  # an LTM drive this spec does not define
                dsrc.append(self.drive_index[s])
                ddst.append(self.index[d])
                dw.append(e.weight)
            else:
                if s not in self.index:
                    continue
                gsrc.append(self.index[s])
                gdst.append(self.index[d])
                gw.append(e.weight)
            self.parents[self.index[d]].append((e.src_kind, s, e.weight))
        self.d_src = np.array(dsrc, dtype=np.int64)
        self.d_dst = np.array(ddst, dtype=np.int64)
        self.d_w = np.array(dw, dtype=np.float64)
        # goal edges grouped by the topological level of their source
        level = np.zeros(n, dtype=np.int64)
        indeg = np.zeros(n, dtype=np.int64)
        kids: list[list[int]] = [[] for _ in range(n)]
        for s, d in zip(gsrc, gdst, strict=True):
            indeg[d] += 1
            kids[s].append(d)
        frontier = [i for i in range(n) if indeg[i] == 0]
        seen = 0
        while frontier:
            nxt = []
            for i in frontier:
                seen += 1
                for k in kids[i]:
                    level[k] = max(level[k], level[i] + 1)
                    indeg[k] -= 1
                    if indeg[k] == 0:
                        nxt.append(k)
            frontier = nxt
        if seen != n:
            raise GraphError("the goal graph has a cycle")
        gs = np.array(gsrc, dtype=np.int64)
        gd = np.array(gdst, dtype=np.int64)
        gwa = np.array(gw, dtype=np.float64) * self.decay
        self.levels: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        if len(gs):
            src_level = level[gs]
            for lv in range(int(src_level.max()) + 1):
                m = src_level == lv
                if m.any():
                    self.levels.append((gs[m], gd[m], gwa[m]))
        # expressions
        self.table = _ExprTable()
        self.pred_i = []
        self.ctx_i: list[list[tuple[int, str]]] = []
        for gid in ids:
            node = self.goals[gid]
            self.pred_i.append(self.table.add(node.predicate))
            self.ctx_i.append([(self.table.add(e), r) for e, r in node.contexts])
        self._dirty = False

    def ensure_compiled(self) -> None:
        if self._dirty:
            self._compile()

    # --- one step ----------------------------------------------------------------------
    def propagate(self, weighted: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """Activation a(g) and the index of the drive it comes from (-1 for none)."""
        self.ensure_compiled()
        n = len(self.ids)
        nd = len(self.drive_names)
        w = np.array([float(weighted.get(d, 0.0)) for d in self.drive_names])
        self._weighted = {d: float(w[i]) for i, d in enumerate(self.drive_names)}
        at = np.zeros((n, nd), dtype=np.float64)  # A transposed: goals x drives
        if len(self.d_src):
            np.maximum.at(at, (self.d_dst, self.d_src), self.d_w * w[self.d_src])
        for src, dst, wt in self.levels:
            np.maximum.at(at, dst, at[src] * wt[:, None])
        if nd == 0:
            return np.zeros(n), np.full(n, -1)
        drive = np.argmax(at, axis=1)
        act = at[np.arange(n), drive]
        drive = np.where(act > self.min_activation, drive, -1)
        self._at = at
        return act, drive

    def evaluate(
        self, env: Mapping[str, Any], prev: Mapping[str, Any] | None, changed: set[str] | None
    ) -> tuple[list[bool], list[bool], list[str]]:
        """Per goal (in ``ids`` order): achieved, context_ok, inhibition reason."""
        self.ensure_compiled()
        self.last_evaluated = self.table.evaluate(env, prev, changed)
        vals, errs = self.table.values, self.table.errors
        achieved, ok, reasons = [], [], []
        for p, ctx in zip(self.pred_i, self.ctx_i, strict=True):
            achieved.append(vals[p])
            reason = f"predicate error: {errs[p]}" if errs[p] else ""
            for ci, r in ctx:
                if not vals[ci]:
                    if not reason:
                        reason = f"{r} (context error: {errs[ci]})" if errs[ci] else r
                    break
            ok.append(not reason)
            reasons.append(reason)
        return achieved, ok, reasons

    def step(
        self,
        weighted: Mapping[str, float],
        env: Mapping[str, Any],
        prev: Mapping[str, Any] | None,
        changed: set[str] | None = None,
    ) -> tuple[list[GoalStatus], Selection]:
        act, drv = self.propagate(weighted)
        achieved, ok, reasons = self.evaluate(env, prev, changed)
        statuses: list[GoalStatus] = []
        for i, gid in enumerate(self.ids):
            reason = reasons[i]
            if not reason and achieved[i]:
                reason = "already achieved (its predicate holds)"
            d = int(drv[i])
            statuses.append(
                GoalStatus(
                    id=gid,
                    activation=float(act[i]),
                    drive=self.drive_names[d] if d >= 0 else "",
                    achieved=achieved[i],
                    context_ok=ok[i],
                    reason=reason,
                )
            )
        sel = self.select(statuses, act, weighted)
        self.prev_status = {s.id: s for s in statuses}
        return statuses, sel

    def ranking(self, act: np.ndarray) -> np.ndarray:
        """Goal indices by activation (descending), ties by id (ids are sorted)."""
        return np.lexsort((np.arange(len(act)), -act))

    def select(
        self, statuses: list[GoalStatus], act: np.ndarray, weighted: Mapping[str, float]
    ) -> Selection:
        skipped: list[GoalStatus] = []
        for i in self.ranking(act):
            s = statuses[int(i)]
            if s.activation <= self.min_activation:
                break
            if s.available:
                path = self.path_of(s.id, s.drive)
                why = (
                    f"{s.id} ({self.goals[s.id].goal.name}) is the most activated available goal:"
                    f" {s.activation:.4g} from {s.drive} ({float(weighted.get(s.drive, 0)):.4g})"
                    f" via {' > '.join(path)}"
                )
                if skipped:
                    why += "; above it but unavailable: " + "; ".join(
                        f"{k.id} {k.activation:.4g} ({k.reason})" for k in skipped[:4]
                    )
                    if len(skipped) > 4:
                        why += f"; and {len(skipped) - 4} more"
                return Selection(s.id, s.drive, s.activation, why, path)
            skipped.append(s)
        strongest = max(weighted.items(), key=lambda kv: kv[1], default=("", 0.0))
        why = "no available goal with activation above zero"
        if strongest[0]:
            why += f"; strongest drive {strongest[0]} ({strongest[1]:.4g})"
        if skipped:
            why += "; unavailable: " + "; ".join(f"{k.id} ({k.reason})" for k in skipped[:4])
        return Selection("", "", 0.0, why, [])

    def path_of(self, gid: str, drive: str) -> list[str]:
        """The activation path drive > ... > gid that gives gid its activation."""
        if drive not in self.drive_index:
            return [gid]
        d = self.drive_index[drive]
        at = self._at
        path = [gid]
        cur = gid
        for _ in range(len(self.ids) + 1):
            i = self.index[cur]
            target = at[i, d]
            best = None
            for kind, src, w in self.parents[i]:
                if kind == "drive":
                    if src == drive and abs(w * self._weighted[src] - target) <= 1e-12 * max(
                        1.0, target
                    ):
                        path.append(drive)
                        return path[::-1]
                elif src in self.index:
                    v = at[self.index[src], d] * w * self.decay
                    if abs(v - target) <= 1e-12 * max(1.0, target) and (
                        best is None or src < best
                    ):
                        best = src
            if best is None:
                break
            path.append(best)
            cur = best
        path.append(drive)
        return path[::-1]


def context(expr: str, reason: str) -> ContextCondition:
    return ContextCondition(expr=expr, reason=reason)
