"""The motivation process: Percept in (in order), motivation/state and motivation/events out.

Subscribes ``percept`` (a queue, processed in arrival order) and ``policies/world_model``
(prediction errors for effectance), serves ``motivation/novelty`` (the executive scores its
candidate actions' predicted states), loads the drive-goal graph from the LTM (or a memory
file), and writes what it learns to the LTM. See core.py for one step.
"""

from __future__ import annotations

import gc
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

from motive import keys as K
from motive.bus import Inbox, QueryRejected
from motive.config import ConfigError
from motive.messages import NoveltyReply, NoveltyRequest, WorldModelError
from motive.service import Service
from motive.stack import REPO
from services.motivation.config import MotivationConfig
from services.motivation.core import Motivation
from services.motivation.novelty import NoveltyError
from services.motivation.spec import load_drives
from services.motivation.store import FileSource, LtmSource


def resolve(path: str) -> Path:
    """A config path: absolute, or relative to the working directory, else to the repo."""
    p = Path(path)
    if p.is_absolute() or p.exists():
        return p
    return REPO / p


class MotivationService(Service[MotivationConfig]):
    """Motivation: drives, the drive-goal graph, goal selection and learning."""

    name = "motivation"
    Config = MotivationConfig
    declares_health_in_run = True  # once the graph is loaded and the percepts are subscribed

    def run(self, stop: threading.Event) -> None:
        cfg = self.config
        drives_path = resolve(cfg.drives)
        try:
            spec = load_drives(drives_path)
        except ConfigError as exc:
            raise RuntimeError(f"bad drives spec: {exc}") from None
        if cfg.graph == "ltm":
            self.source: Any = LtmSource(self.bus, self.name, cfg.ltm_wait, stop)
        else:
            self.source = FileSource(resolve(cfg.graph_file))
        data = self.source.load()
        self.core = Motivation(cfg, spec, data)
        self.source.register_drives(self.core.drive_refs(str(cfg.drives)))
        g = self.core.graph
        self.log.info(
            "drives %s; graph: %d goals, %d edges (%s)", list(spec.drives), len(g.goals),
            len(g.edges), cfg.graph,
        )
        # the graph and the compiled expressions live for the whole run: keep them out of
        # the cyclic GC's generations so that collections stay short (p99 latency)
        gc.collect()
        gc.freeze()
        pub_state = self.bus.publisher(K.MOTIVATION_STATE)
        pub_events = self.bus.publisher(K.MOTIVATION_EVENTS)
        inbox = self.bus.inbox(K.PERCEPT, cfg.inbox)
        errors = self.bus.inbox(K.WORLD_MODEL, cfg.inbox)
        self.bus.queryable(K.MOTIVATION_NOVELTY, self._on_novelty)
        self.bus.declare_health()
        self.steps = 0
        self.failed = 0
        self.rejected_errors = 0
        times: deque[float] = deque(maxlen=10000)
        step_times: deque[float] = deque(maxlen=10000)
        while not stop.is_set():
            r = inbox.get(timeout=0.2)
            if r is None:
                continue
            for ch in self.source.changes():
                self.core.apply_change(ch)
            t0 = time.perf_counter()
            self._take_errors(errors, r.msg.tick - 1, cfg.input_timeout)
            try:
                res = self.core.step(r.msg)
            except Exception:  # a bad percept must not stop the service
                self.failed += 1
                self.log.exception("step failed on percept tick %d", r.msg.tick)
                continue
            t1 = time.perf_counter()
            # the state goes out once this step's LTM writes are committed, naming their change seq,
            # so that the executive acts on it with the goals it made or retired (the same under any load)
            if res.writes:
                self.source.write(res.writes)
            res.state.ltm_seq = self.source.flush(cfg.input_timeout)
            pub_state.put(res.state)
            for ev in res.events:
                pub_events.put(ev)
            self.steps += 1
            times.append(time.perf_counter() - t0)
            step_times.append(t1 - t0)
        if times:
            ts, ss = sorted(times), sorted(step_times)
            k50, k99 = len(ts) // 2, int(0.99 * (len(ts) - 1))
            self.log.info(
                "%d steps; step p50 %.3f ms p99 %.3f ms; step + publish p50 %.3f ms p99 %.3f ms"
                " (last %d); %d failed; %d went on without the last world-model error; %d LTM"
                " flushes timed out", self.steps, ss[k50] * 1e3, ss[k99] * 1e3,
                ts[k50] * 1e3, ts[k99] * 1e3, len(ts), self.failed, self.core.effectance.late,
                getattr(self.source, "flush_timeouts", 0),
            )
        if inbox.dropped:
            self.log.warning("%d percept(s) dropped: the inbox was full", inbox.dropped)

    def _take_errors(self, errors: Inbox[WorldModelError], tick: int, timeout: float) -> None:
        """Apply the world-model errors that came in, waiting (once any has been heard) for
        the one of ``tick``: the executive sends it before acknowledging ``tick``, so it is
        normally in; waiting makes the step the same under any load."""
        eff = self.core.effectance
        deadline = time.monotonic() + timeout
        pending = errors.drain()
        while True:
            for r in pending:
                try:
                    eff.on_error(r.msg)
                except ValueError as exc:
                    self.rejected_errors += 1
                    self.log.warning("bad world model error on %s (%d so far): %s", r.key, self.rejected_errors, exc)
            if eff.has_error(tick):
                return
            left = deadline - time.monotonic()
            first = errors.get(timeout=left) if left > 0 else None
            if first is None:
                eff.late += 1
                return
            pending = [first, *errors.drain()]

    def _on_novelty(self, req: NoveltyRequest | None, key: str) -> NoveltyReply:
        if req is None:
            raise QueryRejected("bad_request", "a NoveltyRequest is needed")
        try:
            return NoveltyReply(novelty=self.core.novelty.score(req.variables, req.candidates))
        except NoveltyError as exc:
            raise QueryRejected("bad_request", str(exc)) from None

    def close(self) -> None:
        src = getattr(self, "source", None)
        if src is not None:
            src.close()
