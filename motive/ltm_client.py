"""Client of the long-term memory service (``ltm/**``, docs/contract.md section 7).

Example::

    with Bus(cfg, "motivation") as bus:
        ltm = LtmClient(bus)
        graph = ltm.get_graph()                      # drives, goals, policies, edges
        ltm.put_edge("G3", "G8", origin="learned", add_evidence=1)
        ltm.record_context("G8", "grasp_object", {"bricks_on_table": 1}, success=True, tick=42)
        follower = ltm.follow_changes(on_change, since=graph.seq)   # ordered, gap-free
        ...
        follower.close()

Every write is one transaction on the LTM and returns only after commit. Writes carry a
``request_id``: a write retried after a timeout (the LTM restarted, say) is applied exactly
once. Episodes are buffered here and sent in batches (``episode_batch`` episodes or
``episode_flush_s`` seconds, whichever comes first, and on ``flush_episodes``/``close``):
episodes still in this buffer are lost if this process dies.
"""

from __future__ import annotations

import hashlib
import logging
import queue
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from motive import keys as K
from motive.bus import Bus, QueryError
from motive.messages.ltm import (
    ContextCondition,
    ContextStat,
    DeleteEdge,
    DriveRef,
    Edge,
    Episode,
    Goal,
    LtmChange,
    LtmChangeList,
    LtmChangesRequest,
    LtmEpisodeAck,
    LtmEpisodeBatch,
    LtmEpisodesRequest,
    LtmGetRequest,
    LtmGoalDetail,
    LtmGraph,
    LtmGraphRequest,
    LtmListRequest,
    LtmStats,
    LtmStatsRequest,
    LtmWrite,
    LtmWriteReply,
    Model,
    Policy,
    PutDrive,
    PutEdge,
    PutGoal,
    PutModel,
    PutPolicy,
    RecordContext,
    WriteOp,
)

log = logging.getLogger("motive.ltm_client")

# error codes of ltm/** that retrying cannot fix (see docs/contract.md section 7)
PERMANENT_ERRORS = frozenset(
    {
        "bad_schema", "bad_request", "unknown_goal", "unknown_drive", "unknown_policy",
        "unknown_model", "bad_edge", "cycle", "bad_expr", "blob_too_large", "bad_id",
        "unknown_robot", "read_only",
    }
)


def context_digest(conditions: Mapping[str, float]) -> str:
    """Canonical text of a context: ``name=value`` sorted by name, ``*`` for any context.

    Values are rounded to 6 significant digits so that 1 and 1.0 give the same digest.
    """
    if not conditions:
        return "*"
    return ",".join(f"{k}={float(v):.6g}" for k, v in sorted(conditions.items()))


def percept_digest(scalars: Mapping[str, float]) -> str:
    """A 16-hex-digit hash of percept scalars (for the episode log)."""
    h = hashlib.sha256(context_digest(scalars).encode())
    return h.hexdigest()[:16]


def new_request_id(writer: str) -> str:
    return f"{writer}-{uuid.uuid4().hex}"


class LtmClient:
    """Typed, retrying access to the LTM over a :class:`~motive.bus.Bus`.

    Reads and writes raise :class:`~motive.bus.QueryError` (``.code`` as in the contract) on
    an error reply, or with code ``timeout`` when the LTM did not answer after ``retries``
    attempts. Thread-safe.
    """

    def __init__(
        self,
        bus: Bus,
        writer: str | None = None,
        timeout: float = 5.0,
        retries: int = 3,
        retry_wait: float = 0.5,
        episode_batch: int = 50,
        episode_flush_s: float = 2.0,
    ) -> None:
        self.bus = bus
        self.writer = writer or bus.service
        self.timeout = timeout
        self.retries = max(1, retries)
        self.retry_wait = retry_wait
        self.episode_batch = max(1, episode_batch)
        self.episode_flush_s = episode_flush_s
        self._ep_lock = threading.Lock()
        self._episodes: list[Episode] = []
        self._ep_first_at = 0.0
        self._followers: list[ChangeFollower] = []
        self._drives: frozenset[str] = frozenset()

    # --- plumbing ---------------------------------------------------------------
    def _query(self, kd: K.KeyDef, req: Any, timeout: float | None = None) -> Any:
        last: QueryError | None = None
        for attempt in range(self.retries):
            try:
                return self.bus.query(kd, req, timeout=timeout or self.timeout)
            except QueryError as exc:
                if exc.code in PERMANENT_ERRORS:
                    raise
                last = exc
                log.warning("ltm %s attempt %d/%d: %s", kd.template, attempt + 1, self.retries, exc)
                if attempt + 1 < self.retries:
                    time.sleep(self.retry_wait)
        assert last is not None
        raise last

    # --- reads ----------------------------------------------------------------------
    def get_graph(self, include_retired: bool = False) -> LtmGraph:
        return self._query(K.LTM_GRAPH, LtmGraphRequest(include_retired=include_retired))

    def get_goal(self, goal_id: str) -> LtmGoalDetail:
        return self._query(K.LTM_GOAL, LtmGetRequest(id=goal_id))

    def list_goals(self, include_retired: bool = True) -> list[Goal]:
        return self._query(K.LTM_GOALS, LtmListRequest(include_retired=include_retired)).goals

    def list_policies(self) -> list[Policy]:
        return self._query(K.LTM_POLICIES, LtmListRequest()).policies

    def list_models(self, kind: str = "", goal: str = "", policy: str = "") -> list[Model]:
        """Models without their weights."""
        return self._query(K.LTM_MODELS, LtmListRequest(kind=kind, goal=goal, policy=policy)).models

    def get_model(self, model_id: str) -> Model:
        """A model with its weights."""
        return self._query(K.LTM_MODEL, LtmGetRequest(id=model_id)).model

    def get_contexts(self, goal: str = "", policy: str = "") -> list[ContextStat]:
        return self._query(K.LTM_CONTEXTS, LtmListRequest(goal=goal, policy=policy)).contexts

    def stats(self) -> LtmStats:
        return self._query(K.LTM_STATS, LtmStatsRequest())

    def changes_since(self, seq: int, limit: int = 1000) -> list[LtmChange]:
        """Every committed change with a sequence number above ``seq``, oldest first (pages)."""
        out: list[LtmChange] = []
        while True:
            page: LtmChangeList = self._query(
                K.LTM_CHANGES_SINCE, LtmChangesRequest(since=seq, limit=limit)
            )
            out.extend(page.changes)
            if not page.more or not page.changes:
                return out
            seq = page.changes[-1].seq

    def last_seq(self) -> int:
        return self._query(K.LTM_CHANGES_SINCE, LtmChangesRequest(since=2**62, limit=1)).last_seq

    def episodes(self, since_tick: int = -1, limit: int = 1000, last: bool = False) -> list[Episode]:
        return self._query(
            K.LTM_EPISODES_READ, LtmEpisodesRequest(since_tick=since_tick, limit=limit, last=last)
        ).episodes

    # --- writes -----------------------------------------------------------------------
    def write(self, ops: Iterable[WriteOp], request_id: str | None = None) -> LtmWriteReply:
        """Apply ``ops`` in one transaction (all or nothing); returns after commit."""
        req = LtmWrite(
            ops=list(ops), writer=self.writer, request_id=request_id or new_request_id(self.writer)
        )
        return self._query(K.LTM_WRITE, req)

    def _drive_names(self, name: str) -> frozenset[str]:
        """The drive names of the memory (cached; refreshed when ``name`` is not in the cache)."""
        if name not in self._drives:
            self._drives = frozenset(d.name for d in self.get_graph().drives)
        return self._drives

    def put_drive(
        self, name: str, kind: str = "operational", spec_hash: str = "", source: str = ""
    ) -> LtmWriteReply:
        return self.write(
            [PutDrive(drive=DriveRef(name=name, kind=kind, spec_hash=spec_hash, source=source))]
        )

    def put_goal(
        self,
        goal: Goal | None = None,
        *,
        id: str = "",  # noqa: A002 - the wire field name
        name: str = "",
        predicate: str = "",
        origin: str = "discovered",
        contexts: Iterable[ContextCondition | tuple[str, str]] = (),
        target: Mapping[str, str] | None = None,
        retired: bool = False,
        created_tick: int = -1,
    ) -> LtmWriteReply:
        """Insert or replace a goal; pass a :class:`Goal` or its fields."""
        if goal is None:
            ctx = [
                c if isinstance(c, ContextCondition) else ContextCondition(expr=c[0], reason=c[1])
                for c in contexts
            ]
            goal = Goal(
                id=id, name=name or id, predicate=predicate, origin=origin, contexts=ctx,
                target=dict(target or {}), retired=retired, created_tick=created_tick,
            )
        return self.write([PutGoal(goal=goal)])

    def put_policy(self, policy: Policy) -> LtmWriteReply:
        return self.write([PutPolicy(policy=policy)])

    def put_edge(
        self,
        src: str,
        dst: str,
        src_kind: str | None = None,
        origin: str = "learned",
        evidence: int = 1,
        add_evidence: int = 0,
        weight: float = 1.0,
    ) -> LtmWriteReply:
        """Insert or replace ``src -> dst``; ``add_evidence`` > 0 grows an existing edge's count.

        ``src_kind`` None: ``drive`` if ``src`` names a drive of the memory, else ``goal``.
        """
        if src_kind is None:
            src_kind = "drive" if src in self._drive_names(src) else "goal"
        edge = Edge(
            src=src, dst=dst, src_kind=src_kind, origin=origin, evidence=evidence, weight=weight
        )
        return self.write([PutEdge(edge=edge, add_evidence=add_evidence)])

    def delete_edge(self, src: str, dst: str) -> LtmWriteReply:
        return self.write([DeleteEdge(src=src, dst=dst)])

    def put_model(self, model: Model) -> LtmWriteReply:
        return self.write([PutModel(model=model)])

    def record_context(
        self,
        goal: str,
        policy: str,
        context: Mapping[str, float] | None,
        success: bool,
        tick: int = -1,
        count: int = 1,
    ) -> LtmWriteReply:
        """Count a success (or failure) of ``policy`` for ``goal`` in ``context`` (None/{}: any)."""
        return self.write(
            [
                RecordContext(
                    goal=goal, policy=policy, conditions=dict(context or {}), success=success,
                    count=count, tick=tick,
                )
            ]
        )

    # --- the episode log ------------------------------------------------------------------
    def append_episode(
        self,
        tick: int,
        goal: str = "",
        policy: str = "",
        rewards: Mapping[str, float] | None = None,
        scalars: Mapping[str, float] | None = None,
        drive: str = "",
        result: str = "",
        stamp: float = 0.0,
        keep_scalars: bool = True,
    ) -> LtmEpisodeAck | None:
        """Buffer one episode; sends the batch when it is full or old. Returns the ack if sent."""
        ep = Episode(
            tick=tick, stamp=stamp, percept_digest=percept_digest(scalars or {}),
            scalars=dict(scalars or {}) if keep_scalars else {}, goal=goal, drive=drive,
            policy=policy, result=result, rewards=dict(rewards or {}),
        )
        with self._ep_lock:
            if not self._episodes:
                self._ep_first_at = time.monotonic()
            self._episodes.append(ep)
            due = len(self._episodes) >= self.episode_batch or (
                time.monotonic() - self._ep_first_at >= self.episode_flush_s
            )
        return self.flush_episodes() if due else None

    def flush_episodes(self) -> LtmEpisodeAck | None:
        """Send the buffered episodes now (one transaction); None if the buffer was empty.

        On failure the episodes stay buffered (in order) for the next flush.
        """
        with self._ep_lock:
            batch, self._episodes = self._episodes, []
        if not batch:
            return None
        req = LtmEpisodeBatch(
            episodes=batch, writer=self.writer, request_id=new_request_id(self.writer)
        )
        try:
            return self._query(K.LTM_EPISODES, req)
        except QueryError:
            with self._ep_lock:
                self._episodes = batch + self._episodes
            raise

    # --- the change feed ------------------------------------------------------------------
    def follow_changes(
        self,
        callback: Callable[[LtmChange], None],
        since: int | None = None,
        poll_s: float = 2.0,
    ) -> ChangeFollower:
        """Call ``callback`` with every committed change after ``since``, in order, exactly once.

        ``since`` None starts from the LTM's current sequence number. The follower fills gaps
        (a missed sample, an LTM restart) from ``ltm/changes/since`` and polls every ``poll_s``
        seconds when the feed is quiet. Changes already committed after ``since`` are delivered
        before this returns (in the caller's thread); later ones in the follower's own thread.
        """
        f = ChangeFollower(self, callback, since, poll_s)
        self._followers.append(f)
        return f

    def close(self) -> None:
        """Flush the episode buffer (best effort) and stop followers."""
        for f in self._followers:
            f.close()
        try:
            self.flush_episodes()
        except QueryError as exc:
            log.warning("episodes lost at close: %s", exc)


class ChangeFollower:
    """Ordered, gap-free delivery of ``ltm/changes`` (see :meth:`LtmClient.follow_changes`)."""

    def __init__(
        self,
        client: LtmClient,
        callback: Callable[[LtmChange], None],
        since: int | None,
        poll_s: float,
    ) -> None:
        self._client = client
        self._callback = callback
        self._poll_s = poll_s
        self._q: queue.Queue[LtmChange | None] = queue.Queue()
        self._stop = threading.Event()
        self._caught_up = threading.Condition()
        self._lock = threading.RLock()  # one delivery at a time, in seq order
        self.delivered = 0
        self.filled = 0  # changes fetched from ltm/changes/since rather than the feed
        client.bus.subscribe(K.LTM_CHANGES, self._on_sample)
        self.last_seq = client.last_seq() if since is None else since
        self._fill()  # caught up before follow_changes returns
        self._thread = threading.Thread(target=self._run, name="ltm-follower", daemon=True)
        self._thread.start()

    def _on_sample(self, r: Any) -> None:
        if not self._stop.is_set():  # after close, samples are dropped
            self._q.put(r.msg)

    def _deliver(self, ch: LtmChange) -> None:
        with self._lock:
            if ch.seq <= self.last_seq:
                return
            self.last_seq = ch.seq
            self.delivered += 1
            try:
                self._callback(ch)
            except Exception:  # a bad callback must not stop the follower
                log.exception("ltm change callback failed on seq %d", ch.seq)
        with self._caught_up:
            self._caught_up.notify_all()

    def _fill(self) -> None:
        with self._lock:
            try:
                missing = self._client.changes_since(self.last_seq)
            except QueryError as exc:
                log.warning("ltm catch-up from %d failed: %s", self.last_seq, exc)
                return
            for ch in missing:
                if ch.seq > self.last_seq:
                    self.filled += 1
                self._deliver(ch)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                ch = self._q.get(timeout=self._poll_s)
            except queue.Empty:
                self._fill()
                continue
            if ch is None:
                break
            if ch.seq > self.last_seq + 1:
                self._fill()  # the feed skipped something: fetch it in order first
            self._deliver(ch)

    def wait_for(self, seq: int, timeout: float) -> bool:
        """Wait until every change up to ``seq`` has been delivered."""
        deadline = time.monotonic() + timeout
        with self._caught_up:
            while self.last_seq < seq:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._caught_up.wait(min(left, 0.2))
        return True

    def catch_up(self) -> None:
        """Fetch and deliver whatever is committed now (from the caller's thread)."""
        self._fill()

    def close(self) -> None:
        self._stop.set()
        self._q.put(None)
        self._thread.join(timeout=5)
