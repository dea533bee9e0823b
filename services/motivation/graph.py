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
down. Ties go to virtual, then discovered, then innate goals (a goal the robot found is more
specific than the designer's generic one: a virtual goal beats G2 for effectance), then to
the goal with more context conditions (more specific to the situation: with the button on
the table the switch G4 beats asking a human G3 for light), then to the smaller goal id
(string order), so the result is deterministic.
Retired goals and learned edges with ``evidence < min_evidence`` take no part.

Context conditions, predicates and the dependency cache: each is a motive.expr expression,
compiled once. An expression is re-evaluated only when one of the scalars it reads changed
since the previous step (or it reads prev()/delta()), so a step costs O(changed) evaluations
plus the O(nodes + edges) propagation.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motive.expr import Expr, ExprError, Node, compile_expr
from motive.messages.ltm import ContextCondition, Edge, Goal


class GraphError(ValueError):
    """A goal or edge that cannot be added (bad expression, unknown node, a cycle)."""


def _walk_history(node: Node) -> bool:
    if node.kind == "call" and node.value in ("prev", "delta"):
        return True
    return any(_walk_history(a) for a in node.args)


_HISTORY: dict[str, bool] = {}


def _uses_history(e: Expr) -> bool:
    """Does ``e`` read prev()/delta() (so it must be evaluated every step)?"""
    h = _HISTORY.get(e.source)
    if h is None:
        h = _HISTORY[e.source] = _walk_history(e.ast)
    return h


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


class StepView:
    """The goals after a step, as arrays aligned with ``ids`` (sorted goal ids)."""

    def __init__(self, graph: DriveGoalGraph, act: np.ndarray, drive: np.ndarray) -> None:
        self.ids = graph.ids
        self.index = graph.index
        self.act = act
        self.drive = drive
        self.achieved = graph._achieved.copy()
        self.ok = graph._ok.copy()
        self._graph = graph
        self._origin_rank = graph._origin_rank
        self._values = graph.table.values.copy()
        self._errors = dict(graph.table.errors)
        self.known_prev = graph._known_prev
        self.prev_achieved = graph._prev_achieved
        self.prev_ok = graph._prev_ok
        self.prev_act = graph._prev_act
        self.drive_names = graph.drive_names

    @property
    def available(self) -> np.ndarray:
        return self.ok & ~self.achieved

    @property
    def values(self) -> np.ndarray:
        """Every predicate and context expression's value this step (``graph.table`` indices)."""
        return self._values

    def status(self, i: int) -> GoalStatus:
        reason = self._graph.reason(i, self._values, self._errors)
        if not reason and self.achieved[i]:
            reason = "already achieved (its predicate holds)"
        d = int(self.drive[i])
        return GoalStatus(
            id=self.ids[i], activation=float(self.act[i]),
            drive=self.drive_names[d] if d >= 0 else "", achieved=bool(self.achieved[i]),
            context_ok=bool(self.ok[i]), reason=reason,
        )

    def ranking(self) -> np.ndarray:
        """Goal indices of this step by activation (see DriveGoalGraph.ranking)."""
        return np.lexsort((np.arange(len(self.act)), self._origin_rank, -self.act))

    def statuses(self) -> list[GoalStatus]:
        return [self.status(i) for i in range(len(self.ids))]

    def rising(self) -> list[int]:
        """Goals whose predicate has just come to hold (known at the previous step)."""
        return np.flatnonzero(self.achieved & ~self.prev_achieved & self.known_prev).tolist()

    def unlocked(self) -> list[int]:
        """Goals whose context has just come to hold and that are not achieved."""
        return np.flatnonzero(self.ok & ~self.prev_ok & ~self.achieved & self.known_prev).tolist()


@dataclass
class Selection:
    goal: str  # "" if none
    drive: str
    activation: float
    reason: str
    path: list[str] = field(default_factory=list)  # drive, goal, ..., selected goal


_CMP_OPS = ("<", "<=", ">", ">=", "==", "!=")
_CMP_NP = (np.less, np.less_equal, np.greater, np.greater_equal, np.equal, np.not_equal)


def _simple(e: Expr) -> tuple[str, int, float] | None:
    """(name, op, constant) if ``e`` is ``name OP number`` (the common predicate form)."""
    a = e.ast
    if a.kind != "cmp" or len(a.value) != 1:
        return None
    left, right = a.args
    if left.kind == "name" and right.kind == "num":
        return left.value, _CMP_OPS.index(a.value[0]), float(right.value)
    if left.kind == "num" and right.kind == "name":  # 0.5 < x  ==  x > 0.5
        flip = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}
        return right.value, _CMP_OPS.index(flip[a.value[0]]), float(left.value)
    return None


class _ExprTable:
    """Every predicate/context expression of the graph, with a dependency-driven cache.

    ``name OP number`` expressions are evaluated together with numpy, one group per
    (name, op); the others one by one. Only what reads a changed scalar is re-evaluated.
    """

    def __init__(self) -> None:
        self.exprs: list[Expr] = []
        self.history: list[int] = []
        self.by_name: dict[str, list[int]] = {}  # complex expressions by the names they read
        self._simple: dict[str, dict[int, tuple[list[int], list[float]]]] = {}
        self.errors: dict[int, str] = {}  # sparse: index -> message
        self._err_names: set[str] = set()
        self.fresh = True

    def add(self, e: Expr) -> int:
        i = len(self.exprs)
        self.exprs.append(e)
        sim = _simple(e)
        if sim is not None:
            name, op, c = sim
            idx, consts = self._simple.setdefault(name, {}).setdefault(op, ([], []))
            idx.append(i)
            consts.append(c)
            return i
        if _uses_history(e):
            self.history.append(i)
        for n in e.names:
            self.by_name.setdefault(n, []).append(i)
        return i

    def finish(self) -> None:
        self.values = np.zeros(len(self.exprs), dtype=bool)
        self.groups: dict[str, list[tuple[np.ufunc, np.ndarray, np.ndarray]]] = {
            name: [(_CMP_NP[op], np.array(ix, dtype=np.int64), np.array(cs)) for op, (ix, cs)
                   in sorted(ops.items())]
            for name, ops in self._simple.items()
        }
        self.group_idx = {
            name: np.concatenate([g[1] for g in gs]) for name, gs in self.groups.items()
        }
        self.complex = [i for i in range(len(self.exprs)) if _simple(self.exprs[i]) is None]

    def _eval(self, i: int, env: Mapping[str, Any], prev: Mapping[str, Any] | None) -> None:
        try:
            self.values[i] = bool(self.exprs[i](env, prev))
            self.errors.pop(i, None)
        except ExprError as exc:
            self.values[i] = False
            self.errors[i] = exc.msg

    def _eval_group(self, name: str, env: Mapping[str, Any]) -> None:
        x = env.get(name)
        if isinstance(x, bool | int | float):
            for fn, ix, cs in self.groups[name]:
                self.values[ix] = fn(x, cs)
            if name in self._err_names:
                self._err_names.discard(name)
                for i in self.group_idx[name].tolist():
                    self.errors.pop(i, None)
            return
        self.values[self.group_idx[name]] = False
        if x is None:
            close = difflib.get_close_matches(name, list(env), n=3)
            msg = f"unknown name {name!r}" + (f"; did you mean {', '.join(close)}?" if close else "")
        else:
            msg = f"{name!r} is {type(x).__name__}, not a number"
        self._err_names.add(name)
        for i in self.group_idx[name].tolist():
            self.errors[i] = msg

    def evaluate(
        self, env: Mapping[str, Any], prev: Mapping[str, Any] | None, changed: set[str] | None
    ) -> np.ndarray | None:
        """Re-evaluate what ``changed`` names affect; returns those indices (None: all were)."""
        if changed is None or self.fresh:
            for name in self.groups:
                self._eval_group(name, env)
            for i in self.complex:
                self._eval(i, env, prev)
            self.fresh = False
            return None
        dirty: set[int] = set(self.history)
        parts = []
        for n in changed:
            if n in self.groups:
                self._eval_group(n, env)
                parts.append(self.group_idx[n])
            dirty.update(self.by_name.get(n, ()))
        for i in dirty:
            self._eval(i, env, prev)
        if dirty:
            parts.append(np.fromiter(dirty, dtype=np.int64, count=len(dirty)))
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


class DriveGoalGraph:
    """Goals, edges and the per-step evaluation. Not thread-safe: one owner thread."""

    def __init__(
        self,
        drives: Iterable[str],
        decay: float = 0.95,
        min_activation: float = 1e-6,
        min_evidence: int = 1,
        selection: str = "activation",
        context_grace: int = 0,
    ) -> None:
        if selection not in ("activation", "drive_first"):
            raise GraphError(f"selection must be activation or drive_first, got {selection!r}")
        if context_grace < 0:
            raise GraphError(f"context_grace must be >= 0, got {context_grace}")
        self.selection = selection
        # the goal selected last step stays selectable this many steps after its context
        # went false (a one-step flicker of perception: an area hidden by the arm)
        self.context_grace = context_grace
        self._sel_prev = ""
        self._sel_blocked = 0
        if not 0.0 < decay < 1.0:
            raise GraphError(f"decay must be in (0, 1), got {decay}")
        self.drive_names = list(drives)
        self.decay = decay
        self.min_activation = min_activation
        self.min_evidence = min_evidence
        self.goals: dict[str, GoalNode] = {}
        self.edges: dict[tuple[str, str], Edge] = {}
        self._kids: dict[str, set[str]] = {}  # goal -> sub-goals (every goal edge)
        self._pars: dict[str, set[str]] = {}  # goal -> parent goals
        self._dirty = True
        self._last: dict[str, tuple[bool, bool, float]] = {}  # id -> achieved, ok, activation
        self.ids: list[str] = []

    def forget_steps(self) -> None:
        """Forget the previous step (a new run): no rising edges on the next step."""
        self._sel_prev, self._sel_blocked = "", 0
        self._last = {}
        self._dirty = True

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
            self._kids.setdefault(edge.src, set()).add(edge.dst)
            self._pars.setdefault(edge.dst, set()).add(edge.src)
        self.edges[key] = edge
        self._dirty = True
        return True

    def remove_edge(self, src: str, dst: str) -> bool:
        e = self.edges.pop((src, dst), None)
        if e is None:
            return False
        if e.src_kind == "goal":
            self._kids.get(src, set()).discard(dst)
            self._pars.get(dst, set()).discard(src)
        self._dirty = True
        return True

    def children(self, gid: str) -> list[str]:
        return sorted(self._kids.get(gid, ()))

    def descendants(self, a: str) -> set[str]:
        """Goals below ``a`` along goal -> sub-goal edges (not ``a`` itself)."""
        return self._closure(a, self._kids)

    def ancestors(self, a: str) -> set[str]:
        """Goals above ``a`` (not ``a`` itself)."""
        return self._closure(a, self._pars)

    @staticmethod
    def _closure(a: str, adj: dict[str, set[str]]) -> set[str]:
        seen: set[str] = set()
        todo = [a]
        while todo:
            for k in adj.get(todo.pop(), ()):
                if k not in seen:
                    seen.add(k)
                    todo.append(k)
        return seen

    def deepest(self, goals: Iterable[str]) -> list[str]:
        """The goals of ``goals`` none of whose descendants is in ``goals`` (O(edges))."""
        u = set(goals)
        memo: dict[str, bool] = {}

        def has_u_below(g: str) -> bool:
            stack = [(g, iter(sorted(self._kids.get(g, ()))))]
            path = {g}
            while stack:
                node, it = stack[-1]
                child = next(it, None)
                if child is None:
                    stack.pop()
                    path.discard(node)
                    memo.setdefault(node, False)
                    continue
                if child in u or memo.get(child):
                    for n, _ in stack:
                        memo[n] = True
                    return True
                if child not in memo and child not in path:
                    stack.append((child, iter(sorted(self._kids.get(child, ())))))
                    path.add(child)
            return memo.get(g, False)

        return [b for b in sorted(u) if not has_u_below(b)]

    def reaches(self, a: str, b: str) -> bool:
        """Is ``b`` reachable from goal ``a`` along goal->goal edges (a == b counts)?"""
        if a == b:
            return True
        seen = {a}
        todo = [a]
        while todo:
            for k in self._kids.get(todo.pop(), ()):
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
        self.ensure_compiled()
        j = self.drive_index.get(drive)
        if j is None:
            return set()
        cached = self._drive_goals.get(drive)
        if cached is None:
            cached = {self.ids[i] for i in np.flatnonzero(self._reach[:, j])}
            self._drive_goals[drive] = cached
        return cached

    def goal_drives(self, gid: str) -> set[str]:
        """Drives whose activation can reach goal ``gid`` (structurally)."""
        self.ensure_compiled()
        i = self.index.get(gid)
        if i is None:
            return set()
        return {self.drive_names[j] for j in np.flatnonzero(self._reach[i])}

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
        # goal edges grouped by the topological level of their source (Kahn's algorithm)
        level = np.zeros(n, dtype=np.int64)
        indeg = np.zeros(n, dtype=np.int64)
        kids: list[list[int]] = [[] for _ in range(n)]
        for s_, d_ in zip(gsrc, gdst, strict=True):
            indeg[d_] += 1
            kids[s_].append(d_)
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
        # which drives can reach which goal (structure only)
        nd = len(self.drive_names)
        reach = np.zeros((n, nd), dtype=np.float64)
        if len(self.d_src):
            np.maximum.at(reach, (self.d_dst, self.d_src), 1.0)
        for src, dst, _ in self.levels:
            np.maximum.at(reach, dst, reach[src])
        self._reach = reach > 0
        self._drive_goals: dict[str, set[str]] = {}
        # expressions, and which goal each belongs to
        self.table = _ExprTable()
        self.pred_i: list[int] = []
        self.ctx_i: list[list[tuple[int, str]]] = []
        owner: list[int] = []
        for gi, gid in enumerate(ids):
            node = self.goals[gid]
            self.pred_i.append(self.table.add(node.predicate))
            owner.append(gi)
            row = []
            for e, r in node.contexts:
                row.append((self.table.add(e), r))
                owner.append(gi)
            self.ctx_i.append(row)
        self.table.finish()
        self._owner = np.array(owner, dtype=np.int64)
        self._pred_idx = np.array(self.pred_i, dtype=np.int64)
        # tie rank: virtual, then discovered, then innate goals; within each, goals with more
        # context conditions (more specific to the situation) first
        rank = {"virtual": 0, "discovered": 1}
        self._origin_rank = np.array(
            [rank.get(self.goals[g].goal.origin, 2) * 1000 - min(len(self.goals[g].contexts), 999)
             for g in ids], dtype=np.int64)
        ctx_idx = [ci for row in self.ctx_i for ci, _ in row]
        self._ctx_idx = np.array(ctx_idx, dtype=np.int64)
        self._ctx_owner = self._owner[self._ctx_idx] if ctx_idx else np.zeros(0, dtype=np.int64)
        self._achieved = np.zeros(n, dtype=bool)
        self._ok = np.zeros(n, dtype=bool)
        # the previous step, carried over by id
        last = self._last
        if isinstance(last, _LastView):
            old = np.array([last._index.get(g, -1) for g in ids], dtype=np.int64)
            known = old >= 0
            safe = np.where(known, old, 0)
            self._known_prev = known
            self._prev_achieved = np.where(known, last._a[safe] if len(last._a) else False, False)
            self._prev_ok = np.where(known, last._o[safe] if len(last._o) else False, False)
            self._prev_act = np.where(known, last._act[safe] if len(last._act) else 0.0, 0.0)
        else:
            self._known_prev = np.zeros(n, dtype=bool)
            self._prev_achieved = np.zeros(n, dtype=bool)
            self._prev_ok = np.zeros(n, dtype=bool)
            self._prev_act = np.zeros(n)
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
        self._at = at
        if nd == 0:
            return np.zeros(n), np.full(n, -1)
        drive = np.argmax(at, axis=1)
        act = at[np.arange(n), drive]
        drive = np.where(act > self.min_activation, drive, -1)
        return act, drive

    def evaluate(
        self, env: Mapping[str, Any], prev: Mapping[str, Any] | None, changed: set[str] | None
    ) -> None:
        """Update achieved / context_ok of every goal (numpy over the cached values)."""
        self.ensure_compiled()
        t = self.table
        dirty = t.evaluate(env, prev, changed)
        self.last_evaluated = len(t.exprs) if dirty is None else len(dirty)
        vals = t.values
        ok = np.ones(len(self.ids), dtype=bool)
        if len(self._ctx_idx):
            np.logical_and.at(ok, self._ctx_owner, vals[self._ctx_idx])
        # a predicate that cannot be evaluated counts as not reached (the goal stays available
        # if its context holds); the error is reported in the state and logged
        achieved = vals[self._pred_idx].copy()
        self._achieved = achieved
        self._ok = ok

    def reason(self, gi: int, values: np.ndarray, errors: Mapping[int, str]) -> str:
        """Why goal ``gi`` is not available ("" if its context holds and no error)."""
        for ci, r in self.ctx_i[gi]:
            if not values[ci]:
                return f"{r} (context error: {errors[ci]})" if ci in errors else r
        return ""

    def step(
        self,
        weighted: Mapping[str, float],
        env: Mapping[str, Any],
        prev: Mapping[str, Any] | None,
        changed: set[str] | None = None,
    ) -> tuple[StepView, Selection]:
        act, drv = self.propagate(weighted)
        self.evaluate(env, prev, changed)
        view = StepView(self, act, drv)
        sel = self.select(view, weighted)
        # this step becomes the previous one
        self._prev_achieved = view.achieved
        self._prev_ok = view.ok
        self._prev_act = act
        self._known_prev = np.ones(len(self.ids), dtype=bool)
        self._last = _LastView(self)
        return view, sel

    def ranking(self, act: np.ndarray) -> np.ndarray:
        """Goal indices by activation (descending); ties: virtual, then discovered, then
        innate goals, then more context conditions first, then by id."""
        return np.lexsort((np.arange(len(act)), self._origin_rank, -act))

    def _selectable(self, view: StepView) -> np.ndarray:
        """Available goals, plus the goal selected last step while it is within its
        ``context_grace`` (its context false for fewer steps than that, not achieved)."""
        avail = view.available
        g = self._sel_prev
        if self.context_grace > 0 and g in view.index:
            i = view.index[g]
            if not view.ok[i] and not view.achieved[i] and self._sel_blocked < self.context_grace:
                avail = avail.copy()
                avail[i] = True
        return avail

    def select(self, view: StepView, weighted: Mapping[str, float]) -> Selection:
        sel = self._select(view, weighted)
        i = view.index.get(sel.goal)
        if i is not None and sel.goal == self._sel_prev and not view.ok[i]:
            self._sel_blocked += 1
            sel = Selection(sel.goal, sel.drive, sel.activation,
                            sel.reason + f"; kept while its context is false ({self._sel_blocked} step(s):"
                            f" {view.status(i).reason})", sel.path)
        else:
            self._sel_blocked = 0
        self._sel_prev = sel.goal
        return sel

    def _select(self, view: StepView, weighted: Mapping[str, float]) -> Selection:
        if self.selection == "drive_first":
            return self._select_drive_first(view, weighted)
        act = view.act
        live = act > self.min_activation
        order = view.ranking()
        order = order[live[order]]
        avail = self._selectable(view)[order]
        first = int(np.argmax(avail)) if avail.any() else len(order)
        skipped = [view.status(int(i)) for i in order[: min(first, 5)]]
        n_skipped = first
        if first < len(order):
            s = view.status(int(order[first]))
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
                if n_skipped > 4:
                    why += f"; and {n_skipped - 4} more"
            return Selection(s.id, s.drive, s.activation, why, path)
        strongest = max(weighted.items(), key=lambda kv: kv[1], default=("", 0.0))
        why = "no available goal with activation above zero"
        if strongest[0]:
            why += f"; strongest drive {strongest[0]} ({strongest[1]:.4g})"
        if skipped:
            why += "; unavailable: " + "; ".join(f"{k.id} ({k.reason})" for k in skipped[:4])
        return Selection("", "", 0.0, why, [])

    def _select_drive_first(self, view: StepView, weighted: Mapping[str, float]) -> Selection:
        """The strongest drive that has an available goal takes control; among its goals the
        one it activates most (ties as in ``ranking``). A drive without an available goal
        passes control to the next one (4.3.4: the task drive without bricks -> novelty)."""
        at = self._at
        avail = self._selectable(view)
        passed: list[str] = []
        order = sorted(
            (d for d in self.drive_names if float(weighted.get(d, 0.0)) > self.min_activation),
            key=lambda d: (-float(weighted.get(d, 0.0)), d),
        )
        for d in order:
            col = at[:, self.drive_index[d]]
            live = (col > self.min_activation) & avail
            if not live.any():
                passed.append(d)
                continue
            gi = int(next(i for i in self.ranking(col) if live[i]))
            gid = self.ids[gi]
            path = self.path_of(gid, d)
            why = (
                f"{gid} ({self.goals[gid].goal.name}): drive {d} ({float(weighted[d]):.4g}) takes"
                f" control; its most activated available goal ({float(col[gi]):.4g})"
                f" via {' > '.join(path)}"
            )
            if passed:
                why += "; stronger drives without an available goal: " + ", ".join(passed)
            return Selection(gid, d, float(col[gi]), why, path)
        why = "no drive has an available goal"
        if passed:
            why += f"; strongest drive {passed[0]} ({float(weighted[passed[0]]):.4g})"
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


class _LastView(Mapping[str, tuple[bool, bool, float]]):
    """The previous step by goal id, read only when the graph is recompiled."""

    def __init__(self, g: DriveGoalGraph) -> None:
        self._index = g.index
        self._a, self._o, self._act = g._prev_achieved, g._prev_ok, g._prev_act

    def __getitem__(self, k: str) -> tuple[bool, bool, float]:
        i = self._index[k]
        return bool(self._a[i]), bool(self._o[i]), float(self._act[i])

    def __iter__(self):  # type: ignore[override]
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def get(self, k: str, default: Any = None) -> Any:  # noqa: D102
        return self[k] if k in self._index else default
