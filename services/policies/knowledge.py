"""The executive's view of the LTM: cached goals, policies and contexts; writes off the tick.

Reads never block a tick: the goals, policies and context statistics are loaded by a
background thread and kept current from the ``ltm/changes`` feed. Writes (context
records, models, skills) go through a queue to the same thread and are retried by
:class:`motive.ltm_client.LtmClient`; a write that still fails is logged and counted.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from motive.bus import Bus, QueryError
from motive.ltm_client import LtmClient
from motive.messages.ltm import ContextStat, Goal, LtmChange, Model, Policy

log = logging.getLogger("policies.knowledge")


def context_matches(conditions: dict[str, float], now: dict[str, float]) -> bool:
    """A context statistic applies when every one of its conditions holds now ({} = any)."""
    return all(abs(now.get(k, float("nan")) - v) < 1e-6 for k, v in conditions.items())


class Knowledge:
    def __init__(self, bus: Bus, timeout: float = 2.0, refresh_s: float = 5.0) -> None:
        self.client = LtmClient(bus, writer=bus.service, timeout=timeout, retries=3)
        self.goals: dict[str, Goal] = {}
        self.policies: dict[str, Policy] = {}
        self.contexts: dict[tuple[str, str, str], ContextStat] = {}
        self.loaded = threading.Event()
        self.write_failures = 0
        self.writes_done = 0
        self.late = 0  # ticks that went on before the change feed reached the motivation state's seq
        self._models: dict[str, Model] = {}  # models this executive wrote (the LTM may not have them yet)
        self._lock = threading.Lock()
        self._q: queue.Queue[Callable[[], Any] | None] = queue.Queue(1000)
        self._stop = threading.Event()
        self._refresh_s = refresh_s
        self._follower = None
        self._thread = threading.Thread(target=self._run, name="policies-ltm", daemon=True)
        self._thread.start()

    # --- reads (from the cache) --------------------------------------------------------
    def goal(self, goal_id: str) -> Goal | None:
        return self.goals.get(goal_id)

    def policy(self, policy_id: str) -> Policy | None:
        return self.policies.get(policy_id)

    def virtual_goals(self) -> list[Goal]:
        """The unretired virtual goals (section 4.2: each has a utility model to learn)."""
        with self._lock:
            return [g for g in self.goals.values() if g.origin == "virtual" and not g.retired]

    def retired_ids(self) -> set[str]:
        with self._lock:
            return {g.id for g in self.goals.values() if g.retired}

    def contexts_for(self, goal_id: str) -> list[ContextStat]:
        with self._lock:
            return [c for (g, _, _), c in self.contexts.items() if g == goal_id]

    # --- writes (queued) ---------------------------------------------------------------
    def record(self, goal: str, policy: str, conditions: dict[str, float], success: bool, tick: int) -> None:
        """Count a success/failure now in the cache and in the LTM (queued)."""
        from motive.ltm_client import context_digest

        key = (goal, policy, context_digest(conditions))
        with self._lock:
            c = self.contexts.get(key) or ContextStat(goal=goal, policy=policy, context=key[2],
                                                     conditions=dict(conditions))
            if success:
                c.successes += 1
            else:
                c.failures += 1
            c.last_tick = tick
            self.contexts[key] = c
        self._submit(lambda: self.client.record_context(goal, policy, conditions, success, tick=tick))

    def put_model(self, model: Model) -> None:
        self._models[model.id] = model
        self._submit(lambda: self.client.put_model(model))

    def model(self, model_id: str) -> Model:
        """A utility model: the one this executive wrote last, else the LTM's (a query)."""
        m = self._models.get(model_id)
        return m if m is not None else self.client.get_model(model_id)

    def caught_up(self, seq: int, timeout: float) -> bool:
        """Wait until the changes up to ``seq`` (a MotivationState's ``ltm_seq``) are applied."""
        if not self.loaded.wait(timeout):
            self.late += 1
            return False
        ok = self._follower is None or self._follower.wait_for(seq, timeout)
        if not ok:
            self.late += 1
        return ok

    def put_policy(self, policy: Policy) -> None:
        self.policies[policy.id] = policy
        self._submit(lambda: self.client.put_policy(policy))

    def _submit(self, fn: Callable[[], Any]) -> None:
        try:
            self._q.put_nowait(fn)
        except queue.Full:
            self.write_failures += 1
            log.error("LTM write queue full: a write was dropped")

    # --- the background thread -----------------------------------------------------------
    def _load(self) -> None:
        graph = self.client.get_graph(include_retired=True)
        ctxs = self.client.get_contexts()
        with self._lock:
            self.goals = {g.id: g for g in graph.goals}
            self.policies.update({p.id: p for p in graph.policies})
            for c in ctxs:
                self.contexts[(c.goal, c.policy, c.context)] = c
        if self._follower is None:
            self._follower = self.client.follow_changes(self._on_change, since=graph.seq)
        self.loaded.set()
        log.info("LTM loaded: %d goals, %d policies, %d contexts", len(self.goals), len(self.policies),
                 len(self.contexts))

    def _on_change(self, ch: LtmChange) -> None:
        if ch.writer == self.client.writer:  # our own writes: the cache has them already
            return
        item = ch.item
        with self._lock:
            if isinstance(item, Goal):
                self.goals[item.id] = item
            elif isinstance(item, Policy):
                self.policies[item.id] = item
            elif isinstance(item, ContextStat):
                self.contexts[(item.goal, item.policy, item.context)] = item

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self.loaded.is_set():
                try:
                    self._load()
                except (QueryError, Exception) as exc:  # noqa: BLE001 - LTM absent: retry later
                    log.debug("LTM not loaded yet: %s", exc)
                    if self._stop.wait(self._refresh_s if self._q.empty() else 0.5):
                        return
                    if not self.loaded.is_set():
                        continue
            try:
                fn = self._q.get(timeout=0.5)
            except queue.Empty:
                continue
            if fn is None:
                return
            try:
                fn()
                self.writes_done += 1
            except Exception as exc:  # noqa: BLE001 - never kill the thread
                self.write_failures += 1
                log.error("LTM write failed: %s", exc)

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until queued writes are done (tests, shutdown)."""
        done = threading.Event()
        self._submit(done.set)
        return done.wait(timeout)

    def close(self) -> None:
        self._stop.set()
        try:
            self._q.put_nowait(None)
        except queue.Full:
            pass
        self._thread.join(timeout=3)
        if self._follower is not None:
            self._follower.close()
