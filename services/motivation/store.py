"""Where the drive-goal graph comes from and where what is learned goes.

* :class:`LtmSource` - the LTM service (``motive.ltm_client``): the graph is read at start
  (so everything learned before survives a restart), learned items are written in a
  background thread, and changes made by other writers arrive through the ordered change
  feed and are applied between steps. The service waits for a step's writes (``flush``)
  before it publishes that step's state, so that readers can follow the LTM up to it; a
  step that wrote nothing does not wait.
* :class:`FileSource` - a memory file (the LTM's ``motive-ltm`` YAML format, e.g.
  experiments/operational/ltm.yaml): read-only, for tests, benchmarks and runs without an
  LTM. What is learned is applied in memory and kept in ``written`` but not persisted.
"""

from __future__ import annotations

import logging
import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from motive.config import ConfigError, read_file
from motive.messages import DecodeError, from_builtins
from motive.messages.ltm import (
    DeleteEdge,
    DriveRef,
    Edge,
    Goal,
    LtmChange,
    PutDrive,
    PutEdge,
    PutGoal,
)

log = logging.getLogger("motivation.store")


@dataclass
class GraphData:
    drives: list[DriveRef] = field(default_factory=list)
    goals: list[Goal] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)
    seq: int = 0


def load_memory_file(path: str | Path) -> GraphData:
    """Drives, goals and edges of a ``motive-ltm`` memory file; errors name file and item."""
    src = str(path)
    data = read_file(path)
    fmt = data.get("format", "motive-ltm")
    if fmt != "motive-ltm":
        raise ConfigError(src, "$.format", f"expected 'motive-ltm', got {fmt!r}")
    out = GraphData()

    def items(section: str) -> list[Any]:
        v = data.get(section) or []
        if not isinstance(v, list):
            raise ConfigError(src, f"$.{section}", "must be a list")
        return v

    def conv(item: Any, tp: type, where: str) -> Any:
        try:
            return from_builtins(item, tp, where)
        except DecodeError as exc:
            raise ConfigError(src, f"{where}{exc.field[1:]}", exc.reason) from None

    for i, d in enumerate(items("drives")):
        out.drives.append(conv(d, DriveRef, f"$.drives[{i}]"))
    names = {d.name for d in out.drives}
    for i, g in enumerate(items("goals")):
        out.goals.append(conv(g, Goal, f"$.goals[{i}]"))
    for i, e in enumerate(items("edges")):
        if isinstance(e, dict) and "src_kind" not in e:
            e = {**e, "src_kind": "drive" if e.get("src") in names else "goal"}
        out.edges.append(conv(e, Edge, f"$.edges[{i}]"))
    return out


class FileSource:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.written: list[Any] = []

    def load(self) -> GraphData:
        return load_memory_file(self.path)

    def register_drives(self, drives: list[DriveRef]) -> None:
        self.written += [PutDrive(drive=d) for d in drives]

    def write(self, ops: list[Any]) -> None:
        self.written += ops

    def flush(self, timeout: float) -> int:
        """Nothing to commit: no LTM, no change seq."""
        return 0

    def changes(self) -> list[LtmChange]:
        return []

    def close(self) -> None:
        pass


class LtmSource:
    """The LTM over the bus; writes are queued and committed in order by one thread."""

    def __init__(self, bus: Any, writer: str, wait: float, stop: threading.Event) -> None:
        from motive.ltm_client import LtmClient

        self.bus = bus
        self.writer = writer
        self.client = LtmClient(bus, writer=writer)
        self.stop = stop
        self.wait = wait
        self._writes: queue.Queue[list[Any] | None] = queue.Queue()
        self._changes: queue.Queue[LtmChange] = queue.Queue()
        self.failed = 0
        self.committed = 0
        self.last_seq = 0  # the LTM's change seq after our last committed write
        self.flush_timeouts = 0
        self._pending = 0  # write batches queued and not yet answered
        self._done = threading.Condition()
        self._follower = None
        self._thread = threading.Thread(target=self._writer, name="ltm-writer", daemon=True)

    def load(self) -> GraphData:
        from motive.bus import QueryError

        missing = self.bus.wait_alive(["ltm"], self.wait)
        if missing:
            raise RuntimeError(f"the LTM service is not alive after {self.wait} s")
        last: Exception | None = None
        for _ in range(5):
            try:
                g = self.client.get_graph(include_retired=True)
                break
            except QueryError as exc:
                last = exc
                if self.stop.wait(0.5):
                    raise RuntimeError("stopped while loading the graph from LTM") from exc
        else:
            raise RuntimeError(f"could not read the graph from LTM: {last}")
        self._follower = self.client.follow_changes(self._on_change, since=g.seq)
        self.last_seq = g.seq
        self._thread.start()
        return GraphData(list(g.drives), list(g.goals), list(g.edges), g.seq)

    def _on_change(self, ch: LtmChange) -> None:
        if ch.writer != self.writer:  # our own writes are already applied
            self._changes.put(ch)

    def register_drives(self, drives: list[DriveRef]) -> None:
        self.write([PutDrive(drive=d) for d in drives])

    def write(self, ops: list[Any]) -> None:
        if ops:
            with self._done:
                self._pending += 1
            self._writes.put(list(ops))

    def flush(self, timeout: float) -> int:
        """Wait until every queued write is answered; the LTM's change seq after them.

        A write that failed (logged, counted) is not waited for again.
        """
        with self._done:
            if not self._done.wait_for(lambda: self._pending == 0, timeout):
                self.flush_timeouts += 1
                log.warning("LTM writes not committed within %.1f s: %d batch(es) pending", timeout,
                            self._pending)
            return self.last_seq

    def _writer(self) -> None:
        from motive.bus import QueryError

        while True:
            ops = self._writes.get()
            if ops is None:
                return
            try:
                reply = self.client.write(ops)
                self.committed += len(ops)
                with self._done:
                    self.last_seq = max(self.last_seq, reply.last_seq)
            except QueryError as exc:
                self.failed += len(ops)
                log.error("LTM write of %d op(s) failed: %s", len(ops), exc)
            finally:
                with self._done:
                    self._pending -= 1
                    self._done.notify_all()

    def changes(self) -> list[LtmChange]:
        out = []
        while True:
            try:
                out.append(self._changes.get_nowait())
            except queue.Empty:
                return out

    def close(self, timeout: float = 5.0) -> None:
        self._writes.put(None)
        if self._thread.is_alive():
            self._thread.join(timeout)
        if self._follower is not None:
            self._follower.close()


def ops_for(goal: Goal | None = None, edge: Edge | None = None, add_evidence: int = 0) -> list[Any]:
    """LTM write ops for a goal and/or an edge (``add_evidence`` > 0 grows an existing edge)."""
    ops: list[Any] = []
    if goal is not None:
        ops.append(PutGoal(goal=goal))
    if edge is not None:
        ops.append(PutEdge(edge=edge, add_evidence=add_evidence))
    return ops


__all__ = ["DeleteEdge", "FileSource", "GraphData", "LtmSource", "load_memory_file", "ops_for"]
