"""``motive topics``, ``echo``, ``hz``, ``pub``: look at the bus as a ROS 2 user would."""

from __future__ import annotations

import statistics
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

import msgpack

from motive.cli import common

# --- formatting ---------------------------------------------------------------


def _summarize(value: Any) -> Any:
    """Plain data for printing: bytes become ``<N bytes>``."""
    if isinstance(value, bytes | bytearray | memoryview):
        return f"<{len(value)} bytes>"
    if isinstance(value, dict):
        return {str(k): _summarize(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_summarize(v) for v in value]
    return value


def format_message(data: Any) -> str:
    """A decoded message as readable YAML (flow style for lists of scalars)."""
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    def represent_list(dumper: yaml.SafeDumper, seq: list[Any]) -> Any:
        flow = all(not isinstance(v, dict | list) for v in seq)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", seq, flow_style=flow)

    Dumper.add_representer(list, represent_list)
    return yaml.dump(_summarize(data), Dumper=Dumper, sort_keys=False, width=100).rstrip()


def decode_sample(key: str, payload: bytes) -> tuple[Any, str]:
    """(plain data, schema name) of a payload, validated against the key's schema if it has one.

    Raises ``motive.messages.DecodeError`` (naming key, schema, field) or ValueError.
    """
    from motive.messages import to_builtins
    from motive.messages.base import decode

    kd = common.keydef_of(key)
    if kd is not None and kd.schema is not None:
        return to_builtins(decode(payload, kd.schema, key)), kd.schema.SCHEMA
    try:
        data = msgpack.unpackb(payload, raw=False)
    except Exception as exc:  # noqa: BLE001
        raise ValueError(f"bad payload on '{key}' (no schema in the contract): not MessagePack: {exc}") from None
    schema = data.get("schema", "?") if isinstance(data, dict) else "?"
    return data, str(schema)


# --- topics -------------------------------------------------------------------


@dataclass
class _Seen:
    count: int = 0
    bytes: int = 0
    first: float = 0.0
    last: float = 0.0
    schema: str = ""


def topics(argv: list[str]) -> int:
    p = common.parser("topics", "List the keys seen on the bus: rate, schema, size.")
    p.add_argument("--duration", type=float, default=2.0, help="seconds to listen")
    p.add_argument("--all", action="store_true", help="also list contract keys not seen")
    args = p.parse_args(argv)
    stop = common.stop_event()
    seen: dict[str, _Seen] = {}
    lock = threading.Lock()

    def on_sample(sample: Any) -> None:
        now = time.monotonic()
        key = str(sample.key_expr)
        payload = sample.payload.to_bytes()
        with lock:
            s = seen.get(key)
            if s is None:
                kd = common.keydef_of(key)
                schema = kd.schema.SCHEMA if kd is not None and kd.schema is not None else ""
                if not schema:
                    try:
                        d = msgpack.unpackb(payload)
                        schema = str(d.get("schema", "?")) if isinstance(d, dict) else "?"
                    except Exception:  # noqa: BLE001
                        schema = "?"
                s = seen[key] = _Seen(first=now, schema=schema)
            s.count += 1
            s.bytes += len(payload)
            s.last = now

    with common.open_bus(args, "cli-topics") as bus:
        bus.subscribe_raw(bus.keys.all(), on_sample)
        started = time.monotonic()
        stop.wait(args.duration)
        elapsed = time.monotonic() - started
        with lock:
            rows = sorted(seen.items())
        if args.all:
            from motive.keys import ALL_KEYS, QoS

            names = {k for k, _ in rows}
            for kd in ALL_KEYS:
                if kd.qos in (QoS.LATEST, QoS.RELIABLE) and kd.schema is not None:
                    templ = f"{bus.keys.prefix}/{kd.template}"
                    if not any(common.keydef_of(n) is kd for n in names):
                        rows.append((templ, _Seen(schema=kd.schema.SCHEMA)))
        width = max([len(k) for k, _ in rows] + [3])
        print(f"{'key':<{width}}  {'schema':<24}  {'count':>6}  {'rate Hz':>8}  {'avg B':>8}  {'total B':>10}")
        for key, s in rows:
            rate = s.count / elapsed if elapsed > 0 else 0.0
            avg = s.bytes / s.count if s.count else 0
            print(f"{key:<{width}}  {s.schema:<24}  {s.count:>6}  {rate:>8.2f}  {avg:>8.0f}  {s.bytes:>10}")
        if not rows:
            print(f"(nothing on {bus.keys.all()} in {elapsed:.1f} s)", file=sys.stderr)
    return 0


# --- echo ---------------------------------------------------------------------


def echo(argv: list[str]) -> int:
    p = common.parser("echo", "Print the decoded messages of a key (relative to <ns>/<robot>).")
    p.add_argument("key", help="e.g. sensors/joints, sensors/gripper/*, or a full key")
    p.add_argument("--count", type=int, default=0, help="exit after N messages (0: until Ctrl-C)")
    p.add_argument("--duration", type=float, default=0.0, help="exit after this many seconds")
    p.add_argument("--no-key", action="store_true", help="do not print the key line")
    args = p.parse_args(argv)
    stop = common.stop_event()
    lock = threading.Lock()
    state = {"n": 0, "bad": 0}

    def on_sample(sample: Any) -> None:
        if stop.is_set():
            return
        key = str(sample.key_expr)
        try:
            data, schema = decode_sample(key, sample.payload.to_bytes())
        except ValueError as exc:  # DecodeError is a ValueError
            with lock:
                state["bad"] += 1
            print(f"echo: rejected ({state['bad']}): {exc}", file=sys.stderr, flush=True)
            return
        text = format_message(data)
        with lock:
            if stop.is_set():
                return
            state["n"] += 1
            head = "" if args.no_key else f"# {key} ({schema})\n"
            sys.stdout.write(f"{head}{text}\n---\n")
            sys.stdout.flush()
            if args.count and state["n"] >= args.count:
                stop.set()

    with common.open_bus(args, "cli-echo") as bus:
        expr = common.resolve_expr(bus.keys, args.key)
        bus.subscribe_raw(expr, on_sample)
        stop.wait(args.duration if args.duration > 0 else None)
    if state["bad"]:
        print(f"echo: {state['bad']} payload(s) rejected", file=sys.stderr)
    return 0


# --- hz -----------------------------------------------------------------------


def hz(argv: list[str]) -> int:
    p = common.parser("hz", "Print the rate of a key: average, min/max/std of the period.")
    p.add_argument("key")
    p.add_argument("--window", type=int, default=10000, help="periods kept for the statistics")
    p.add_argument("--duration", type=float, default=0.0, help="exit after this many seconds")
    p.add_argument("--period", type=float, default=1.0, help="seconds between reports")
    args = p.parse_args(argv)
    stop = common.stop_event()
    lock = threading.Lock()
    stamps: list[float] = []
    total = {"n": 0}

    def on_sample(_sample: Any) -> None:
        now = time.monotonic()
        with lock:
            stamps.append(now)
            total["n"] += 1
            if len(stamps) > args.window + 1:
                del stamps[: len(stamps) - args.window - 1]

    with common.open_bus(args, "cli-hz") as bus:
        expr = common.resolve_expr(bus.keys, args.key)
        bus.subscribe_raw(expr, on_sample)
        print(f"subscribed to [{expr}]", flush=True)
        deadline = time.monotonic() + args.duration if args.duration > 0 else None
        last_total = 0
        while not stop.is_set():
            wait = args.period
            if deadline is not None:
                wait = min(wait, deadline - time.monotonic())
            if wait <= 0 or stop.wait(wait):
                break
            with lock:
                ts = list(stamps)
                n = total["n"]
            if n == last_total or len(ts) < 2:
                print("no new messages", flush=True)
            else:
                print(hz_report(ts), flush=True)
            last_total = n
    return 0


def hz_report(stamps: list[float]) -> str:
    periods = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    mean = sum(periods) / len(periods)
    std = statistics.pstdev(periods) if len(periods) > 1 else 0.0
    return (
        f"average rate: {1.0 / mean if mean > 0 else float('inf'):.3f}\n"
        f"\tmin: {min(periods):.4f}s max: {max(periods):.4f}s std dev: {std:.5f}s "
        f"window: {len(periods) + 1}"
    )


# --- pub ----------------------------------------------------------------------


def pub(argv: list[str]) -> int:
    p = common.parser("pub", "Publish a message given as YAML (validated against the key's schema).")
    p.add_argument("key", help="a concrete key, e.g. cmd/gripper/right")
    p.add_argument("values", nargs="?", default="{}", help="the message fields as YAML")
    p.add_argument("--rate", type=float, default=0.0, help="Hz (0: as one burst of --count)")
    p.add_argument("--count", type=int, default=0,
                   help="messages to publish (default: 1 without --rate, unlimited with it)")
    p.add_argument("--wait-matching", type=float, default=1.0,
                   help="seconds to wait for a subscriber before the first publish")
    args = p.parse_args(argv)
    import yaml

    from motive.messages import DecodeError, from_builtins

    try:
        data = yaml.safe_load(args.values)
    except yaml.YAMLError as exc:
        print(f"motive pub: the values are not valid YAML: {exc}", file=sys.stderr)
        return 2
    count = args.count or (0 if args.rate > 0 else 1)
    stop = common.stop_event()
    with common.open_bus(args, "cli-pub") as bus:
        key = common.resolve_expr(bus.keys, args.key)
        kd = common.keydef_of(key)
        if kd is None or kd.schema is None or any(c in key for c in "*$?#"):
            print(f"motive pub: '{key}' is not a concrete key of the contract", file=sys.stderr)
            return 2
        try:
            msg = from_builtins(data if data is not None else {}, kd.schema, key)
        except DecodeError as exc:
            print(f"motive pub: {exc}", file=sys.stderr)
            return 2
        # a full key may name another <ns>/<robot>: this bus serves only this command
        bus.keys = _keyspace_of(key)
        params = bus.keys.params_of(kd, key)
        try:
            publisher = bus.publisher(kd, **params)
        except ValueError as exc:
            print(f"motive pub: {exc}", file=sys.stderr)
            return 2
        deadline = time.monotonic() + args.wait_matching
        while time.monotonic() < deadline and not publisher.matching():
            stop.wait(0.02)
        n = 0
        period = 1.0 / args.rate if args.rate > 0 else 0.0
        next_t = time.monotonic()
        while not stop.is_set() and (count == 0 or n < count):
            publisher.put(msg)
            n += 1
            print(f"publishing #{n}: {key}", flush=True)
            if period:
                next_t += period
                stop.wait(max(0.0, next_t - time.monotonic()))
        stop.wait(0.1)  # let the last sample leave before the session closes
    return 0


def _keyspace_of(key: str) -> Any:
    from motive.keys import KeySpace

    ns, robot, _ = key.split("/", 2)
    return KeySpace(ns, robot)

