"""The Motive bus: a Zenoh session bound to a deployment's key space, with typed helpers.

Every publish, subscribe, query and queryable goes through a :class:`~motive.keys.KeyDef`,
so the key string and its schema come from one place. Received payloads are decoded and
validated; a payload that does not fit is counted as rejected, logged with the key, the
schema and the field, and never reaches the callback.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, Literal, TypeVar

import msgspec
import zenoh

from motive.keys import HEALTH, KeyDef, KeySpace, QoS
from motive.messages import DecodeError, ErrorReply, Message, decode, encode
from motive.messages.base import _decoder, _encoder

_PUT = zenoh.SampleKind.PUT
_encode = _encoder.encode  # the same encoder as motive.messages.encode, one call less
_WILDCARDS = ("*", "$", "?", "#")

M = TypeVar("M", bound=Message)
log = logging.getLogger("motive.bus")


class BusConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """How a process joins the Zenoh network."""

    mode: Literal["client", "peer"] = "client"  # client: talk through the router
    connect: list[str] = msgspec.field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    listen: list[str] = msgspec.field(default_factory=list)  # endpoints to listen on (peer mode)
    ns: str = "motive"  # first key chunk: the deployment namespace
    robot: str = "baxter"  # second key chunk: the robot id
    query_timeout: float = 2.0  # s, default timeout of queries


def zenoh_config(cfg: BusConfig) -> zenoh.Config:
    """A zenoh.Config with multicast scouting off and explicit endpoints."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(cfg.mode))
    conf.insert_json5("connect/endpoints", json.dumps(cfg.connect))
    conf.insert_json5("listen/endpoints", json.dumps(cfg.listen))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false" if cfg.mode == "client" else "true")
    return conf


class QueryError(RuntimeError):
    """A query answered with an error reply (``code``, ``message``) or not answered at all."""

    def __init__(self, key: str, code: str, message: str) -> None:
        self.key, self.code, self.message = key, code, message
        super().__init__(f"query '{key}' failed: {code}: {message}")


class QueryRejected(Exception):
    """Raised by a queryable handler to answer with an ErrorReply."""

    def __init__(self, code: str, message: str) -> None:
        self.code, self.message = code, message
        super().__init__(f"{code}: {message}")


@dataclass
class KeyCounters:
    """Per-key traffic counters of one process."""

    received: int = 0
    rejected: int = 0
    published: int = 0
    last_error: str = ""
    first_at: float = 0.0
    last_at: float = 0.0


@dataclass(slots=True)
class Received(Generic[M]):
    """A decoded sample: the message, the concrete key and the local receive time."""

    msg: M
    key: str
    received_at: float


class Latest(Generic[M]):
    """Latest-value holder of a subscription (sensor streams): older samples are dropped."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._value: Received[M] | None = None
        self._seq = 0

    def _set(self, item: Received[M]) -> None:
        with self._cond:
            self._value = item
            self._seq += 1
            self._cond.notify_all()

    def get(self) -> M | None:
        """The newest message, or None if none arrived yet."""
        v = self._value
        return v.msg if v else None

    def sample(self) -> Received[M] | None:
        return self._value

    @property
    def seq(self) -> int:
        return self._seq

    def age(self) -> float:
        """Seconds since the newest sample arrived (inf if none)."""
        v = self._value
        return time.monotonic() - v.received_at if v else float("inf")

    def wait(self, timeout: float, after_seq: int | None = None) -> M | None:
        """Wait for a sample newer than ``after_seq`` (default: any sample)."""
        with self._cond:
            target = -1 if after_seq is None else after_seq
            self._cond.wait_for(lambda: self._seq > target and self._value is not None, timeout)
            v = self._value
            return v.msg if v and self._seq > target else None


class Inbox(Generic[M]):
    """A bounded FIFO of decoded samples, for processing in the service's own thread."""

    def __init__(self, maxsize: int) -> None:
        self._q: queue.Queue[Received[M]] = queue.Queue(maxsize)
        self.dropped = 0

    def _put(self, item: Received[M]) -> None:
        try:
            self._q.put_nowait(item)
        except queue.Full:
            self.dropped += 1
            try:
                self._q.get_nowait()
            except queue.Empty:
                pass
            self._q.put_nowait(item)

    def get(self, timeout: float | None = None) -> Received[M] | None:
        try:
            return self._q.get(timeout=timeout)
        except queue.Empty:
            return None

    def drain(self) -> list[Received[M]]:
        out = []
        while True:
            try:
                out.append(self._q.get_nowait())
            except queue.Empty:
                return out


class TypedPublisher(Generic[M]):
    """A declared publisher bound to one concrete key and its schema."""

    def __init__(self, bus: Bus, kd: KeyDef, key: str, pub: zenoh.Publisher) -> None:
        self._bus, self._kd, self.key, self._pub = bus, kd, key, pub
        # hot path: bound methods and the counters looked up once (see docs/performance.md)
        self._schema = kd.schema
        self._counters = bus._count(key)
        self._zput = pub.put

    def put(self, msg: M) -> None:
        schema = self._schema
        if schema is not None and type(msg) is not schema and not isinstance(msg, schema):
            raise TypeError(f"'{self.key}' carries {schema.SCHEMA}, not {type(msg).__name__}")
        self._zput(_encode(msg))
        self._counters.published += 1

    def matching(self) -> bool:
        """Whether a subscriber matching this key is known (Zenoh matching status)."""
        return bool(self._pub.matching_status.matching)


@dataclass
class _Handles:
    items: list[Any] = field(default_factory=list)


class Bus:
    """A Zenoh session of one service, bound to ``<ns>/<robot>``.

    Use as a context manager; closing undeclares everything and closes the session.
    """

    def __init__(self, config: BusConfig, service: str) -> None:
        self.config = config
        self.service = service
        self.keys = KeySpace(config.ns, config.robot)
        self.counters: dict[str, KeyCounters] = {}
        self._lock = threading.Lock()
        self._handles = _Handles()
        self._publishers: dict[str, TypedPublisher[Any]] = {}
        self._session: zenoh.Session | None = zenoh.open(zenoh_config(config))
        self._closed = False

    # --- lifecycle ------------------------------------------------------------
    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise RuntimeError(f"bus of '{self.service}' is closed")
        return self._session

    def close(self) -> None:
        """Undeclare every entity and close the session. Idempotent."""
        if self._closed:
            return
        self._closed = True
        for h in reversed(self._handles.items):
            try:
                h.undeclare()
            except Exception:  # noqa: BLE001 - best effort during shutdown
                pass
        self._handles.items.clear()
        if self._session is not None:
            try:
                self._session.close()
            finally:
                self._session = None

    # --- counters -------------------------------------------------------------
    def _count(self, key: str) -> KeyCounters:
        c = self.counters.get(key)
        if c is None:
            with self._lock:
                c = self.counters.setdefault(key, KeyCounters())
        return c

    def _decode(self, kd: KeyDef, key: str, payload: bytes) -> Message | None:
        c = self._count(key)
        now = time.monotonic()
        if not c.first_at:
            c.first_at = now
        c.last_at = now
        assert kd.schema is not None
        try:
            msg = decode(payload, kd.schema, key)
        except DecodeError as exc:
            c.rejected += 1
            c.last_error = str(exc)
            log.warning("rejected: %s", exc)
            return None
        c.received += 1
        return msg

    # --- pub/sub --------------------------------------------------------------
    def key(self, kd: KeyDef, **params: str) -> str:
        return self.keys.key(kd, **params)

    def publisher(self, kd: KeyDef, lossless: bool = False, **params: str) -> TypedPublisher[Any]:
        """A (cached) publisher for ``kd`` with its QoS.

        ``lossless`` publishes a latest key reliably, blocking on congestion: a lockstep robot
        side does so, since a sample dropped there changes what the run perceives.
        """
        key = self.key(kd, **params)
        pub = self._publishers.get(key)
        if pub is None:
            if kd.qos is QoS.LATEST and not lossless:
                zp = self.session.declare_publisher(
                    key,
                    congestion_control=zenoh.CongestionControl.DROP,
                    reliability=zenoh.Reliability.BEST_EFFORT,
                    express=True,
                )
            elif kd.qos in (QoS.RELIABLE, QoS.LATEST):
                zp = self.session.declare_publisher(
                    key,
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    reliability=zenoh.Reliability.RELIABLE,
                )
            else:
                raise ValueError(f"'{kd.template}' is a {kd.qos.value} key, not a topic")
            self._handles.items.append(zp)
            pub = TypedPublisher(self, kd, key, zp)
            self._publishers[key] = pub
        return pub

    def publish(self, kd: KeyDef, msg: Message, lossless: bool = False, **params: str) -> None:
        self.publisher(kd, lossless, **params).put(msg)

    def publish_raw(self, key: str, payload: bytes) -> None:
        """Publish bytes on a concrete key (recorder replay and tests of bad input only)."""
        self.session.put(key, payload)

    def subscribe(
        self, kd: KeyDef, callback: Callable[[Received[Any]], None], *, ordered: bool = False,
        **params: str,
    ) -> None:
        """Call ``callback`` (in a Zenoh thread) with every valid sample on ``kd``.

        By default zenoh-python runs each subscription's callback in a Python thread of its own,
        so samples of *different* subscriptions may be handled out of their arrival order.
        ``ordered=True`` runs the callback in the Zenoh network thread instead: the callbacks
        of every ordered subscription of this bus then run one after the other in the order
        the samples arrived (zenoh keeps a session's samples of one priority in order). Only for
        short callbacks that never block (a queue put, a condition notify).
        """
        expr = self.key(kd, **params)
        assert kd.schema is not None
        schema = kd.schema
        fast = _decoder(schema).decode  # the checks of motive.messages.decode, inlined
        version = schema.VERSION
        # a subscription without wildcards always sees one key: skip str(key_expr) per sample
        fixed_key = None if any(c in expr for c in _WILDCARDS) else expr
        fixed_counters = self._count(expr) if fixed_key else None
        monotonic = time.monotonic

        def on_sample(sample: zenoh.Sample) -> None:
            payload = sample.payload.to_bytes()
            # a DELETE has no payload; checking the kind only then saves a slow enum compare
            if not payload and sample.kind != _PUT:
                return
            key = fixed_key or str(sample.key_expr)
            c = fixed_counters or self._count(key)
            now = monotonic()
            if not c.first_at:
                c.first_at = now
            c.last_at = now
            try:
                msg = fast(payload)
                if msg.v > version:
                    raise ValueError("newer version")
            except (msgspec.DecodeError, ValueError):  # ValidationError is a DecodeError
                try:
                    decode(payload, schema, key)  # raises the DecodeError naming the field
                except DecodeError as exc:
                    c.rejected += 1
                    c.last_error = str(exc)
                    log.warning("rejected: %s", exc)
                return
            c.received += 1
            try:
                callback(Received(msg, key, now))
            except Exception:  # a bad callback must not kill the Zenoh thread
                log.exception("callback for '%s' failed", key)

        handler = zenoh.handlers.Callback(on_sample, indirect=False) if ordered else on_sample
        self._handles.items.append(self.session.declare_subscriber(expr, handler))

    def latest(self, kd: KeyDef, **params: str) -> Latest[Any]:
        """A latest-value subscription."""
        holder: Latest[Any] = Latest()
        self.subscribe(kd, holder._set, **params)
        return holder

    def inbox(self, kd: KeyDef, maxsize: int = 1000, *, ordered: bool = False, **params: str) -> Inbox[Any]:
        """A queued subscription (the oldest sample is dropped when full, and counted);
        ``ordered``: see :meth:`subscribe`."""
        box: Inbox[Any] = Inbox(maxsize)
        self.subscribe(kd, box._put, ordered=ordered, **params)
        return box

    def subscribe_raw(self, expr: str, callback: Callable[[zenoh.Sample], None]) -> None:
        """Undecoded samples on any key expression (recorder, introspection)."""
        self._handles.items.append(self.session.declare_subscriber(expr, callback))

    # --- queries --------------------------------------------------------------
    def queryable(
        self, kd: KeyDef, handler: Callable[[Message | None, str], Message], **params: str
    ) -> None:
        """Serve ``kd``: ``handler(request_or_None, key)`` returns the reply message.

        A request that does not fit the schema, or a handler raising QueryRejected,
        gets an ErrorReply; a handler crash gets an ``internal`` ErrorReply and is logged.
        """
        expr = self.key(kd, **params)

        def on_query(query: zenoh.Query) -> None:
            key = str(query.key_expr)
            req: Message | None = None
            if query.payload is not None and kd.schema is not None:
                req = self._decode(kd, key, query.payload.to_bytes())
                if req is None:
                    err = self._count(key).last_error
                    query.reply_err(encode(ErrorReply(code="bad_schema", message=err)))
                    return
            else:
                self._count(key).received += 1
            try:
                reply = handler(req, key)
            except QueryRejected as exc:
                query.reply_err(encode(ErrorReply(code=exc.code, message=exc.message)))
                return
            except Exception as exc:  # noqa: BLE001
                log.exception("queryable '%s' failed", key)
                query.reply_err(encode(ErrorReply(code="internal", message=repr(exc))))
                return
            query.reply(key, encode(reply))

        self._handles.items.append(self.session.declare_queryable(expr, on_query))

    def query(
        self,
        kd: KeyDef,
        request: Message | None = None,
        timeout: float | None = None,
        **params: str,
    ) -> Any:
        """Send a query and return the decoded reply; raise QueryError on error or no reply."""
        key = self.key(kd, **params)
        timeout = self.config.query_timeout if timeout is None else timeout
        payload = encode(request) if request is not None else None
        replies = self.session.get(key, payload=payload, timeout=timeout)
        for reply in replies:
            if reply.ok is not None:
                assert kd.reply is not None
                try:
                    return decode(reply.ok.payload.to_bytes(), kd.reply, key)
                except DecodeError as exc:
                    raise QueryError(key, "bad_reply", str(exc)) from None
            try:
                err = decode(reply.err.payload.to_bytes(), ErrorReply, key)
                raise QueryError(key, err.code, err.message)
            except DecodeError:
                raise QueryError(key, "error", reply.err.payload.to_string()) from None
        raise QueryError(key, "timeout", f"no reply within {timeout:.1f} s")

    # --- liveliness -----------------------------------------------------------
    def declare_health(self, service: str | None = None) -> None:
        """Declare this service's liveliness token ``health/<service>``."""
        token = self.session.liveliness().declare_token(
            self.key(HEALTH, service=service or self.service)
        )
        self._handles.items.append(token)

    def alive_services(self, timeout: float = 1.0) -> set[str]:
        """Names of the services whose liveliness token is currently declared."""
        replies = self.session.liveliness().get(self.key(HEALTH, service="*"), timeout=timeout)
        names = set()
        for reply in replies:
            if reply.ok is not None:
                names.add(str(reply.ok.key_expr).rsplit("/", 1)[-1])
        return names

    def wait_alive(self, services: set[str] | list[str], timeout: float) -> set[str]:
        """Wait until every named service is alive; return those still missing."""
        deadline = time.monotonic() + timeout
        missing = set(services)
        while missing and time.monotonic() < deadline:
            missing -= self.alive_services(timeout=min(1.0, max(0.1, deadline - time.monotonic())))
            if missing:
                time.sleep(0.1)
        return missing

    def stats(self) -> dict[str, dict[str, Any]]:
        """Counters as plain data."""
        return {k: vars(c).copy() for k, c in sorted(self.counters.items())}
