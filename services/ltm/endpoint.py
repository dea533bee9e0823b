"""The ``ltm/**`` queryables and the change feed of one robot's memory."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from motive import keys as K
from motive.bus import Bus, QueryRejected
from motive.messages.ltm import (
    LtmChangeList,
    LtmChangesRequest,
    LtmContextList,
    LtmEpisodeAck,
    LtmEpisodeBatch,
    LtmEpisodeList,
    LtmEpisodesRequest,
    LtmGetRequest,
    LtmGoalDetail,
    LtmGoalList,
    LtmGraph,
    LtmGraphRequest,
    LtmListRequest,
    LtmModelList,
    LtmModelReply,
    LtmPolicyList,
    LtmStats,
    LtmWrite,
    LtmWriteReply,
)
from services.ltm.schema import SCHEMA_VERSION
from services.ltm.store import LtmStore, StoreError

LTM_KEYS = (
    K.LTM_GRAPH, K.LTM_GOAL, K.LTM_GOALS, K.LTM_POLICIES, K.LTM_MODELS, K.LTM_MODEL,
    K.LTM_CONTEXTS, K.LTM_WRITE, K.LTM_CHANGES_SINCE, K.LTM_EPISODES, K.LTM_EPISODES_READ,
    K.LTM_STATS,
)


class RobotEndpoint:
    """Serves one :class:`LtmStore` under ``<ns>/<robot>/ltm/**`` on ``bus``."""

    def __init__(self, bus: Bus, store: LtmStore, log: logging.Logger) -> None:
        self.bus = bus
        self.store = store
        self.log = log
        self.robot = bus.config.robot
        self.started_at = time.time()
        self._write_lock = threading.Lock()  # commit + publish in sequence order
        self._changes = bus.publisher(K.LTM_CHANGES)
        self.writes = 0
        self.episodes = 0

    def declare(self) -> None:
        b = self.bus
        b.queryable(K.LTM_GRAPH, self._guard(self.on_graph))
        b.queryable(K.LTM_GOAL, self._guard(self.on_goal))
        b.queryable(K.LTM_GOALS, self._guard(self.on_goals))
        b.queryable(K.LTM_POLICIES, self._guard(self.on_policies))
        b.queryable(K.LTM_MODELS, self._guard(self.on_models))
        b.queryable(K.LTM_MODEL, self._guard(self.on_model))
        b.queryable(K.LTM_CONTEXTS, self._guard(self.on_contexts))
        b.queryable(K.LTM_WRITE, self._guard(self.on_write))
        b.queryable(K.LTM_CHANGES_SINCE, self._guard(self.on_changes_since))
        b.queryable(K.LTM_EPISODES, self._guard(self.on_episodes))
        b.queryable(K.LTM_EPISODES_READ, self._guard(self.on_episodes_read))
        b.queryable(K.LTM_STATS, self._guard(self.on_stats))

    def _guard(self, fn: Any) -> Any:
        """StoreError -> QueryRejected (an ErrorReply), logged with the key."""

        def handler(req: Any, key: str) -> Any:
            try:
                return fn(req)
            except StoreError as exc:
                self.log.warning("rejected on '%s': %s", key, exc)
                raise QueryRejected(exc.code, exc.message) from None

        return handler

    # --- reads --------------------------------------------------------------------
    def on_graph(self, req: LtmGraphRequest | None) -> LtmGraph:
        req = req or LtmGraphRequest()
        seq, drives, goals, policies, edges = self.store.graph(req.include_retired)
        return LtmGraph(seq=seq, drives=drives, goals=goals, policies=policies, edges=edges)

    def on_goal(self, req: LtmGetRequest | None) -> LtmGoalDetail:
        if req is None:
            raise StoreError("bad_request", "ltm/goal needs an LtmGetRequest with the goal id")
        seq, goal, edges_in, edges_out, contexts = self.store.goal(req.id)
        return LtmGoalDetail(
            seq=seq, goal=goal, edges_in=edges_in, edges_out=edges_out, contexts=contexts
        )

    def on_goals(self, req: LtmListRequest | None) -> LtmGoalList:
        req = req or LtmListRequest()
        seq, goals = self.store.goals(req.include_retired)
        return LtmGoalList(seq=seq, goals=goals)

    def on_policies(self, req: LtmListRequest | None) -> LtmPolicyList:
        seq, policies = self.store.policies()
        return LtmPolicyList(seq=seq, policies=policies)

    def on_models(self, req: LtmListRequest | None) -> LtmModelList:
        req = req or LtmListRequest()
        seq, models = self.store.models(req.kind, req.goal, req.policy)
        return LtmModelList(seq=seq, models=models)

    def on_model(self, req: LtmGetRequest | None) -> LtmModelReply:
        if req is None:
            raise StoreError("bad_request", "ltm/model needs an LtmGetRequest with the model id")
        seq, model = self.store.model(req.id)
        return LtmModelReply(seq=seq, model=model)

    def on_contexts(self, req: LtmListRequest | None) -> LtmContextList:
        req = req or LtmListRequest()
        seq, contexts = self.store.contexts(req.goal, req.policy)
        return LtmContextList(seq=seq, contexts=contexts)

    def on_changes_since(self, req: LtmChangesRequest | None) -> LtmChangeList:
        req = req or LtmChangesRequest()
        changes, last, more = self.store.changes_since(req.since, req.limit)
        return LtmChangeList(changes=changes, last_seq=last, more=more)

    def on_episodes_read(self, req: LtmEpisodesRequest | None) -> LtmEpisodeList:
        req = req or LtmEpisodesRequest()
        episodes, total = self.store.episodes(req.since_tick, req.limit, req.last)
        return LtmEpisodeList(episodes=episodes, total=total)

    def on_stats(self, req: Any) -> LtmStats:
        return LtmStats(
            robot=self.robot,
            schema_version=SCHEMA_VERSION,
            seq=self.store.last_seq(),
            counts=self.store.counts(),
            rejected=self.rejected(),
            db_bytes=self.store.db_bytes(),
            started_at=self.started_at,
        )

    def rejected(self) -> dict[str, int]:
        out = dict(self.store.rejected)
        bad = sum(
            c.rejected for k, c in self.bus.counters.items()
            if k.startswith(self.bus.keys.prefix + "/ltm/")
        )
        if bad:
            out["bad_schema"] = out.get("bad_schema", 0) + bad
        return out

    # --- writes ------------------------------------------------------------------------
    def on_write(self, req: LtmWrite | None) -> LtmWriteReply:
        if req is None:
            self.store.reject("bad_request")
            raise StoreError("bad_request", "ltm/write needs an LtmWrite payload")
        with self._write_lock:
            seqs, changes, duplicate = self.store.write(req.ops, req.writer, req.request_id)
            for ch in changes:  # committed: announce in sequence order
                self._changes.put(ch)
        self.writes += 1
        return LtmWriteReply(
            request_id=req.request_id, seqs=seqs, last_seq=self.store.last_seq(), duplicate=duplicate
        )

    def on_episodes(self, req: LtmEpisodeBatch | None) -> LtmEpisodeAck:
        if req is None:
            self.store.reject("bad_request")
            raise StoreError("bad_request", "ltm/episodes needs an LtmEpisodeBatch payload")
        appended, total, duplicate = self.store.append_episodes(req.episodes, req.request_id)
        self.episodes += appended
        return LtmEpisodeAck(
            request_id=req.request_id, appended=appended, total=total, duplicate=duplicate
        )
