"""The durable store of one robot's long-term memory (SQLite, WAL).

Every knowledge write (:meth:`LtmStore.write`) is one ``BEGIN IMMEDIATE .. COMMIT``
transaction with ``synchronous=FULL``: when it returns, the write and its change records
are on disk. A write that breaks a rule raises :class:`StoreError` before anything is
committed (the transaction is rolled back), so a rejected write changes nothing. Episode
batches are appended in one transaction each with ``synchronous=<episode_sync>``
(NORMAL by default: they survive a crash of this process, not necessarily of the OS).

The store is thread-safe: one connection, one lock.
"""

from __future__ import annotations

import hashlib
import re
import sqlite3
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import msgspec

from motive.ltm_client import context_digest
from motive.messages import decode, encode
from motive.messages.ltm import (
    ContextStat,
    DeleteEdge,
    DriveRef,
    Edge,
    Episode,
    Goal,
    LtmChange,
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
from services.ltm import schema

_ID_RE = re.compile(r"^[A-Za-z0-9_.\-]{1,64}$")
MAX_COUNT = 1_000_000


class StoreError(Exception):
    """A write or read the memory refuses; ``code`` is the ErrorReply code of the contract."""

    def __init__(self, code: str, message: str) -> None:
        self.code, self.message = code, message
        super().__init__(f"{code}: {message}")


def _check_id(what: str, value: str, where: str) -> None:
    if not _ID_RE.match(value):
        raise StoreError(
            "bad_id",
            f"{where}: {what} {value!r} must be 1-64 characters of letters, digits, '_', '.', '-'",
        )


def _validator(allowed_names: Iterable[str] | None) -> Callable[[str, str], None]:
    """Expression check: parse with motive.expr (if present), names limited to ``allowed_names``."""
    allowed = set(allowed_names) if allowed_names else None
    try:
        from motive.expr import ExprError, compile_expr
    except ImportError:  # pragma: no cover - motive.expr ships with the library
        def check(source: str, where: str) -> None:
            if not source.strip():
                raise StoreError("bad_expr", f"{where}: empty expression")

        return check

    def check(source: str, where: str) -> None:
        if not source.strip():
            raise StoreError("bad_expr", f"{where}: empty expression")
        try:
            compile_expr(source, allowed)
        except ExprError as exc:
            raise StoreError("bad_expr", f"{where}: {exc}") from None

    return check


class LtmStore:
    """One robot's memory in one SQLite file."""

    def __init__(
        self,
        path: str | Path,
        max_blob_bytes: int = 8 * 1024 * 1024,
        episode_sync: str = "NORMAL",
        allowed_names: Iterable[str] | None = None,
        keep_requests: int = 100_000,
        max_episode_batch: int = 10_000,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.max_blob_bytes = max_blob_bytes
        self.episode_sync = episode_sync.upper()
        if self.episode_sync not in ("OFF", "NORMAL", "FULL"):
            raise ValueError(f"episode_sync must be OFF, NORMAL or FULL, not {episode_sync!r}")
        self.keep_requests = keep_requests
        self.max_episode_batch = max_episode_batch
        self.rejected: Counter[str] = Counter()
        self._pending: list[LtmChange] = []  # changes of the transaction being applied
        self._check_expr = _validator(allowed_names)
        self._lock = threading.RLock()
        self._conn = sqlite3.connect(
            str(self.path), isolation_level=None, check_same_thread=False, timeout=30.0
        )
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        self._conn.execute("PRAGMA foreign_keys=ON")
        self.found_version = schema.migrate(self._conn)
        self._req_n = self._scalar("SELECT COALESCE(MAX(n), 0) FROM requests")

    # --- plumbing ---------------------------------------------------------------
    def close(self) -> None:
        with self._lock:
            self._conn.close()

    def _scalar(self, sql: str, args: tuple[Any, ...] = ()) -> Any:
        row = self._conn.execute(sql, args).fetchone()
        return row[0] if row else None

    def _exists(self, table: str, col: str, value: str) -> bool:
        return self._conn.execute(f"SELECT 1 FROM {table} WHERE {col} = ?", (value,)).fetchone() is not None

    def _txn(self, fn: Callable[[], Any], sync: str = "FULL") -> Any:
        """Run ``fn`` in one immediate transaction; roll back on any exception."""
        with self._lock:
            if sync != "FULL":
                self._conn.execute(f"PRAGMA synchronous={sync}")
            try:
                self._conn.execute("BEGIN IMMEDIATE")
                try:
                    out = fn()
                except BaseException:
                    self._conn.execute("ROLLBACK")
                    raise
                self._conn.execute("COMMIT")
                return out
            finally:
                if sync != "FULL":
                    self._conn.execute("PRAGMA synchronous=FULL")

    def _read(self, fn: Callable[[], Any]) -> Any:
        """Run ``fn`` in one read transaction (a consistent snapshot)."""
        with self._lock:
            self._conn.execute("BEGIN")
            try:
                return fn()
            finally:
                self._conn.execute("COMMIT")

    def reject(self, code: str) -> None:
        with self._lock:
            self.rejected[code] += 1

    def last_seq(self) -> int:
        with self._lock:
            return int(self._scalar("SELECT seq FROM sqlite_sequence WHERE name = 'changes'") or 0)

    def _record_change(
        self, kind: str, op: str, item_id: str, item: Any, writer: str, request_id: str
    ) -> int:
        cur = self._conn.execute(
            "INSERT INTO changes (kind, op, id, data) VALUES (?, ?, ?, x'')", (kind, op, item_id)
        )
        seq = int(cur.lastrowid)
        ch = LtmChange(
            seq=seq, kind=kind, op=op, id=item_id, item=item, writer=writer,
            request_id=request_id, stamp=time.time(),
        )
        self._conn.execute("UPDATE changes SET data = ? WHERE seq = ?", (encode(ch), seq))
        self._pending.append(ch)
        return seq

    # --- knowledge writes --------------------------------------------------------
    def write(
        self, ops: list[WriteOp], writer: str = "", request_id: str = "", restore: bool = False
    ) -> tuple[list[int], list[LtmChange], bool]:
        """Apply ``ops`` in one transaction: (seqs, committed changes, duplicate).

        ``restore`` (import and seeding only) stores models and contexts exactly as given
        (version, counts) instead of incrementing them.
        A ``request_id`` that was committed before returns its original seqs, no changes,
        and ``duplicate`` True. Raises StoreError (nothing committed) on a bad op.
        """
        if not ops:
            raise StoreError("bad_request", "a write needs at least one op")

        def apply() -> tuple[list[int], list[LtmChange], bool]:
            if request_id:
                row = self._conn.execute(
                    "SELECT reply FROM requests WHERE request_id = ?", (request_id,)
                ).fetchone()
                if row:
                    return list(msgspec.msgpack.decode(row[0])), [], True
            self._pending = []
            seqs = []
            for i, op in enumerate(ops):
                seqs.append(self._apply(op, f"ops[{i}]", writer, request_id, restore))
            if request_id:
                self._remember(request_id, msgspec.msgpack.encode(seqs))
            return seqs, self._pending, False

        try:
            return self._txn(apply)
        except StoreError as exc:
            self.reject(exc.code)
            raise

    def _remember(self, request_id: str, reply: bytes) -> None:
        self._req_n += 1
        self._conn.execute(
            "INSERT INTO requests (request_id, n, reply) VALUES (?, ?, ?)",
            (request_id, self._req_n, reply),
        )
        if self._req_n % 1000 == 0 and self.keep_requests > 0:
            self._conn.execute("DELETE FROM requests WHERE n <= ?", (self._req_n - self.keep_requests,))

    def _apply(self, op: WriteOp, where: str, writer: str, rid: str, restore: bool) -> int:
        if isinstance(op, PutDrive):
            d = op.drive
            _check_id("drive name", d.name, f"{where}.drive.name")
            self._conn.execute(
                "INSERT OR REPLACE INTO drives (name, data) VALUES (?, ?)", (d.name, encode(d))
            )
            return self._record_change("drive", "put", d.name, d, writer, rid)
        if isinstance(op, PutGoal):
            g = op.goal
            _check_id("goal id", g.id, f"{where}.goal.id")
            if not g.name:
                raise StoreError("bad_request", f"{where}.goal.name: empty")
            self._check_expr(g.predicate, f"{where}.goal.predicate of {g.id}")
            for j, c in enumerate(g.contexts):
                self._check_expr(c.expr, f"{where}.goal.contexts[{j}].expr of {g.id}")
                if not c.reason.strip():
                    raise StoreError("bad_request", f"{where}.goal.contexts[{j}].reason of {g.id}: empty")
            self._conn.execute(
                "INSERT OR REPLACE INTO goals (id, origin, retired, data) VALUES (?, ?, ?, ?)",
                (g.id, g.origin, int(g.retired), encode(g)),
            )
            return self._record_change("goal", "put", g.id, g, writer, rid)
        if isinstance(op, PutPolicy):
            p = op.policy
            _check_id("policy id", p.id, f"{where}.policy.id")
            if p.model_id and not self._exists("models", "id", p.model_id):
                raise StoreError(
                    "unknown_model", f"{where}.policy.model_id: no model {p.model_id!r} (put it first)"
                )
            self._conn.execute(
                "INSERT OR REPLACE INTO policies (id, data) VALUES (?, ?)", (p.id, encode(p))
            )
            return self._record_change("policy", "put", p.id, p, writer, rid)
        if isinstance(op, PutEdge):
            return self._put_edge(op, where, writer, rid)
        if isinstance(op, DeleteEdge):
            row = self._conn.execute(
                "SELECT data FROM edges WHERE src = ? AND dst = ?", (op.src, op.dst)
            ).fetchone()
            if row is None:
                raise StoreError("bad_edge", f"{where}: no edge {op.src}->{op.dst} to delete")
            self._conn.execute("DELETE FROM edges WHERE src = ? AND dst = ?", (op.src, op.dst))
            return self._record_change(
                "edge", "delete", f"{op.src}->{op.dst}", decode(row[0], Edge), writer, rid
            )
        if isinstance(op, PutModel):
            return self._put_model(op.model, where, writer, rid, restore)
        if isinstance(op, RecordContext):
            return self._record_context(op, where, writer, rid)
        if isinstance(op, ContextStat):  # restore of a context (import and seeding only)
            return self._restore_context(op, where, writer, rid)
        raise StoreError("bad_request", f"{where}: unsupported op {type(op).__name__}")

    def _put_edge(self, op: PutEdge, where: str, writer: str, rid: str) -> int:
        e = op.edge
        eid = f"{e.src}->{e.dst}"
        if e.src == e.dst:
            raise StoreError("bad_edge", f"{where}: self-loop {eid}")
        if not self._exists("goals", "id", e.dst):
            raise StoreError("unknown_goal", f"{where}.edge.dst: no goal {e.dst!r} (edge {eid})")
        if e.src_kind == "drive":
            if not self._exists("drives", "name", e.src):
                raise StoreError("unknown_drive", f"{where}.edge.src: no drive {e.src!r} (edge {eid})")
        else:
            if not self._exists("goals", "id", e.src):
                raise StoreError("unknown_goal", f"{where}.edge.src: no goal {e.src!r} (edge {eid})")
            path = self._goal_path(e.dst, e.src)
            if path:
                raise StoreError(
                    "cycle", f"{where}: edge {eid} closes the cycle {' -> '.join([e.src, *path])}"
                )
        if e.evidence < 0 or op.add_evidence < 0 or op.add_evidence > MAX_COUNT:
            raise StoreError("bad_request", f"{where}: negative or huge evidence on {eid}")
        row = self._conn.execute(
            "SELECT data FROM edges WHERE src = ? AND dst = ?", (e.src, e.dst)
        ).fetchone()
        if row is not None:
            old = decode(row[0], Edge)
            if old.src_kind != e.src_kind:
                raise StoreError("bad_edge", f"{where}: {eid} exists with src_kind {old.src_kind}")
            if op.add_evidence:
                e = msgspec.structs.replace(e, evidence=old.evidence + op.add_evidence)
        elif op.add_evidence:
            e = msgspec.structs.replace(e, evidence=op.add_evidence)
        self._conn.execute(
            "INSERT OR REPLACE INTO edges (src, dst, src_kind, data) VALUES (?, ?, ?, ?)",
            (e.src, e.dst, e.src_kind, encode(e)),
        )
        return self._record_change("edge", "put", eid, e, writer, rid)

    def _goal_path(self, start: str, target: str) -> list[str]:
        """A goal->goal path from ``start`` to ``target`` (inclusive), or [] if none."""
        parent: dict[str, str] = {start: ""}
        frontier = [start]
        while frontier:
            nxt = []
            for node in frontier:
                if node == target:
                    path = [node]
                    while parent[path[-1]]:
                        path.append(parent[path[-1]])
                    return path[::-1]
                for (child,) in self._conn.execute(
                    "SELECT dst FROM edges WHERE src = ? AND src_kind = 'goal'", (node,)
                ):
                    if child not in parent:
                        parent[child] = node
                        nxt.append(child)
            frontier = nxt
        return []

    def _put_model(self, m: Model, where: str, writer: str, rid: str, restore: bool) -> int:
        _check_id("model id", m.id, f"{where}.model.id")
        if len(m.weights) > self.max_blob_bytes:
            raise StoreError(
                "blob_too_large",
                f"{where}.model.weights of {m.id}: {len(m.weights)} bytes > limit {self.max_blob_bytes}",
            )
        if m.goal and not self._exists("goals", "id", m.goal):
            raise StoreError("unknown_goal", f"{where}.model.goal of {m.id}: no goal {m.goal!r}")
        old_version = self._scalar("SELECT info FROM models WHERE id = ?", (m.id,))
        version = m.version
        if not restore:
            version = (decode(old_version, Model).version if old_version else 0) + 1
        info = msgspec.structs.replace(
            m, weights=b"", version=version, blob_size=len(m.weights),
            blob_sha256=hashlib.sha256(m.weights).hexdigest(),
        )
        self._conn.execute(
            "INSERT OR REPLACE INTO models (id, kind, goal, policy, info, weights) "
            "VALUES (?, ?, ?, ?, ?, ?)",
            (m.id, m.kind, m.goal, m.policy, encode(info), m.weights),
        )
        return self._record_change("model", "put", m.id, info, writer, rid)

    def _context_refs(self, goal: str, policy: str, where: str) -> None:
        if not self._exists("goals", "id", goal):
            raise StoreError("unknown_goal", f"{where}.goal: no goal {goal!r}")
        if not self._exists("policies", "id", policy):
            raise StoreError("unknown_policy", f"{where}.policy: no policy {policy!r}")

    def _record_context(self, op: RecordContext, where: str, writer: str, rid: str) -> int:
        self._context_refs(op.goal, op.policy, where)
        if not 1 <= op.count <= MAX_COUNT:
            raise StoreError("bad_request", f"{where}.count: {op.count} not in 1..{MAX_COUNT}")
        digest = context_digest(op.conditions)
        row = self._conn.execute(
            "SELECT data FROM contexts WHERE goal = ? AND policy = ? AND context = ?",
            (op.goal, op.policy, digest),
        ).fetchone()
        cs = decode(row[0], ContextStat) if row else ContextStat(
            goal=op.goal, policy=op.policy, context=digest, conditions=dict(op.conditions)
        )
        cs = msgspec.structs.replace(
            cs,
            successes=cs.successes + (op.count if op.success else 0),
            failures=cs.failures + (0 if op.success else op.count),
            last_tick=max(cs.last_tick, op.tick),
        )
        return self._store_context(cs, writer, rid)

    def _restore_context(self, cs: ContextStat, where: str, writer: str, rid: str) -> int:
        self._context_refs(cs.goal, cs.policy, where)
        digest = context_digest(cs.conditions)
        if cs.context and cs.context != digest:
            raise StoreError(
                "bad_request", f"{where}.context: {cs.context!r} is not the digest {digest!r} of its conditions"
            )
        if cs.successes < 0 or cs.failures < 0:
            raise StoreError("bad_request", f"{where}: negative counts")
        return self._store_context(msgspec.structs.replace(cs, context=digest), writer, rid)

    def _store_context(self, cs: ContextStat, writer: str, rid: str) -> int:
        self._conn.execute(
            "INSERT OR REPLACE INTO contexts (goal, policy, context, data) VALUES (?, ?, ?, ?)",
            (cs.goal, cs.policy, cs.context, encode(cs)),
        )
        return self._record_change(
            "context", "put", f"{cs.goal}|{cs.policy}|{cs.context}", cs, writer, rid
        )

    # --- episodes ----------------------------------------------------------------------
    def append_episodes(self, episodes: list[Episode], request_id: str = "") -> tuple[int, int, bool]:
        """Append in one transaction: (appended, total, duplicate)."""
        if len(episodes) > self.max_episode_batch:
            self.reject("bad_request")
            raise StoreError(
                "bad_request", f"batch of {len(episodes)} episodes > limit {self.max_episode_batch}"
            )

        def apply() -> tuple[int, int, bool]:
            if request_id and self._conn.execute(
                "SELECT 1 FROM requests WHERE request_id = ?", (request_id,)
            ).fetchone():
                return 0, self._episode_count(), True
            self._conn.executemany(
                "INSERT INTO episodes (tick, data) VALUES (?, ?)",
                [(e.tick, encode(e)) for e in episodes],
            )
            if request_id:
                self._remember(request_id, b"\x90")
            return len(episodes), self._episode_count(), False

        return self._txn(apply, sync=self.episode_sync)

    def _episode_count(self) -> int:
        return int(self._scalar("SELECT COALESCE(MAX(n), 0) FROM episodes"))

    def episodes(self, since_tick: int = -1, limit: int = 1000, last: bool = False) -> tuple[list[Episode], int]:
        limit = max(0, min(limit, 10_000))

        def read() -> tuple[list[Episode], int]:
            if last:
                rows = self._conn.execute(
                    "SELECT data FROM (SELECT n, data FROM episodes WHERE tick > ? "
                    "ORDER BY n DESC LIMIT ?) ORDER BY n",
                    (since_tick, limit),
                ).fetchall()
            else:
                rows = self._conn.execute(
                    "SELECT data FROM episodes WHERE tick > ? ORDER BY n LIMIT ?", (since_tick, limit)
                ).fetchall()
            return [decode(r[0], Episode) for r in rows], self._episode_count()

        return self._read(read)

    # --- reads ---------------------------------------------------------------------------
    def _all(self, sql: str, tp: type, args: tuple[Any, ...] = ()) -> list[Any]:
        return [decode(r[0], tp) for r in self._conn.execute(sql, args)]

    def graph(self, include_retired: bool = False) -> tuple[int, list[DriveRef], list[Goal], list[Policy], list[Edge]]:
        def read() -> Any:
            goals_sql = "SELECT data FROM goals" + ("" if include_retired else " WHERE retired = 0")
            goals = self._all(goals_sql + " ORDER BY id", Goal)
            ids = {g.id for g in goals}
            edges = [
                e for e in self._all("SELECT data FROM edges ORDER BY src, dst", Edge)
                if e.dst in ids and (e.src_kind == "drive" or e.src in ids)
            ]
            return (
                self.last_seq(),
                self._all("SELECT data FROM drives ORDER BY name", DriveRef),
                goals,
                self._all("SELECT data FROM policies ORDER BY id", Policy),
                edges,
            )

        return self._read(read)

    def goal(self, goal_id: str) -> tuple[int, Goal, list[Edge], list[Edge], list[ContextStat]]:
        def read() -> Any:
            row = self._conn.execute("SELECT data FROM goals WHERE id = ?", (goal_id,)).fetchone()
            if row is None:
                raise StoreError("unknown_goal", f"no goal {goal_id!r}")
            return (
                self.last_seq(),
                decode(row[0], Goal),
                self._all("SELECT data FROM edges WHERE dst = ? ORDER BY src", Edge, (goal_id,)),
                self._all(
                    "SELECT data FROM edges WHERE src = ? AND src_kind = 'goal' ORDER BY dst", Edge, (goal_id,)
                ),
                self._all(
                    "SELECT data FROM contexts WHERE goal = ? ORDER BY policy, context", ContextStat, (goal_id,)
                ),
            )

        return self._read(read)

    def goals(self, include_retired: bool = True) -> tuple[int, list[Goal]]:
        sql = "SELECT data FROM goals" + ("" if include_retired else " WHERE retired = 0") + " ORDER BY id"
        return self._read(lambda: (self.last_seq(), self._all(sql, Goal)))

    def policies(self) -> tuple[int, list[Policy]]:
        return self._read(
            lambda: (self.last_seq(), self._all("SELECT data FROM policies ORDER BY id", Policy))
        )

    def models(self, kind: str = "", goal: str = "", policy: str = "") -> tuple[int, list[Model]]:
        sql = (
            "SELECT info FROM models WHERE (? = '' OR kind = ?) AND (? = '' OR goal = ?) "
            "AND (? = '' OR policy = ?) ORDER BY id"
        )
        args = (kind, kind, goal, goal, policy, policy)
        return self._read(lambda: (self.last_seq(), self._all(sql, Model, args)))

    def model(self, model_id: str) -> tuple[int, Model]:
        def read() -> Any:
            row = self._conn.execute(
                "SELECT info, weights FROM models WHERE id = ?", (model_id,)
            ).fetchone()
            if row is None:
                raise StoreError("unknown_model", f"no model {model_id!r}")
            return self.last_seq(), msgspec.structs.replace(decode(row[0], Model), weights=bytes(row[1]))

        return self._read(read)

    def contexts(self, goal: str = "", policy: str = "") -> tuple[int, list[ContextStat]]:
        sql = (
            "SELECT data FROM contexts WHERE (? = '' OR goal = ?) AND (? = '' OR policy = ?) "
            "ORDER BY goal, policy, context"
        )
        return self._read(
            lambda: (self.last_seq(), self._all(sql, ContextStat, (goal, goal, policy, policy)))
        )

    def changes_since(self, since: int, limit: int = 1000) -> tuple[list[LtmChange], int, bool]:
        limit = max(1, min(limit, 10_000))

        def read() -> Any:
            rows = self._conn.execute(
                "SELECT data FROM changes WHERE seq > ? ORDER BY seq LIMIT ?", (since, limit + 1)
            ).fetchall()
            changes = [decode(r[0], LtmChange) for r in rows[:limit]]
            return changes, self.last_seq(), len(rows) > limit

        return self._read(read)

    def counts(self) -> dict[str, int]:
        def read() -> dict[str, int]:
            out = {
                t: int(self._scalar(f"SELECT COUNT(*) FROM {t}"))
                for t in ("drives", "goals", "policies", "edges", "models", "contexts", "changes")
            }
            out["episodes"] = self._episode_count()
            return out

        return self._read(read)

    def db_bytes(self) -> int:
        total = 0
        for suffix in ("", "-wal", "-shm"):
            p = Path(str(self.path) + suffix)
            if p.exists():
                total += p.stat().st_size
        return total

    def is_empty(self) -> bool:
        c = self.counts()
        return not any(c[t] for t in ("drives", "goals", "policies", "edges", "models", "contexts"))
