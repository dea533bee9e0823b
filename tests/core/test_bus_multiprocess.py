"""The bus between real processes: typed pub/sub, bad payloads, liveliness, clean exit."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import pytest

from motive import keys as K
from motive.bus import QueryError, QueryRejected
from motive.messages import ClockAck, SimResetReply, SimResetRequest
from motive.testing import REPO, Stack

pytestmark = pytest.mark.multiprocess
RELAY = [sys.executable, str(REPO / "tests" / "core" / "relay_service.py")]


def _stats(log: str) -> dict:
    line = next(line for line in log.splitlines() if line.startswith("STATS "))
    return json.loads(line[6:])


def test_typed_pubsub_across_processes_survives_bad_payloads(stack: Stack) -> None:
    relay = stack.start("relay", RELAY)
    stack.wait_alive(["relay"])
    got: list[int] = []
    done = threading.Event()
    with stack.bus() as bus:

        def on_ack(item: object) -> None:
            got.append(item.msg.tick)  # type: ignore[attr-defined]
            if len(got) == 50:
                done.set()

        bus.subscribe(K.CLOCK_ACK, on_ack, service="relay")
        src = bus.key(K.CLOCK_ACK, service="src")
        time.sleep(0.3)
        bus.publish_raw(src, b"\xc1 not msgpack")
        bus.publish_raw(src, b"\x81\xa6schema\xaemotive/Clock")  # another schema
        for i in range(50):
            bus.publish(K.CLOCK_ACK, ClockAck(tick=i, service="src"), service="src")
        assert done.wait(10), f"relayed only {len(got)}"
    assert got == list(range(50))
    assert relay.alive()
    assert stack.stop("relay") == 0
    stats = _stats(relay.log())
    counters = stats[f"{stack.ns}/{stack.robot}/clock/ack/src"]
    assert counters["rejected"] == 2 and counters["received"] == 50
    assert "bad payload on" in relay.log() and "motive/ClockAck" in relay.log()


def test_liveliness_goes_away_on_sigterm(stack: Stack) -> None:
    stack.start("relay", RELAY)
    stack.wait_alive(["relay"])
    t0 = time.monotonic()
    assert stack.stop("relay", timeout=5) == 0
    assert time.monotonic() - t0 < 5
    with stack.bus() as bus:
        assert "relay" not in bus.alive_services()


def test_bad_config_exits_with_a_named_field(stack: Stack, tmp_path) -> None:
    cfg = tmp_path / "relay.yaml"
    cfg.write_text("delay: soon\n")
    proc = stack.start("relay", [*RELAY, "--config", str(cfg)])
    assert proc.popen.wait(20) == 2
    assert "$.delay" in proc.log() and str(cfg) in proc.log()


def test_help_works_without_a_router() -> None:
    out = subprocess.run([*RELAY, "--help"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and "--config" in out.stdout and "--connect" in out.stdout


def test_query_replies_and_errors(stack: Stack) -> None:
    with stack.bus("server") as server, stack.bus("client") as client:

        def handler(req, key):
            if req.seed < 0:
                raise QueryRejected("bad_seed", "seed must be >= 0")
            return SimResetReply(ok=True, seed=req.seed)

        server.queryable(K.SIM_RESET, handler)
        time.sleep(0.3)
        assert client.query(K.SIM_RESET, SimResetRequest(seed=5)).seed == 5
        with pytest.raises(QueryError) as err:
            client.query(K.SIM_RESET, SimResetRequest(seed=-2))
        assert err.value.code == "bad_seed"
        with pytest.raises(QueryError) as err:
            client.query(K.SIM_RESET, ClockAck(tick=1, service="x"))  # wrong schema
        assert err.value.code == "bad_schema" and "$.schema" in err.value.message
    with stack.bus("client") as client, pytest.raises(QueryError) as err:
        client.query(K.SIM_RESET, SimResetRequest(seed=1), timeout=0.5)
    assert err.value.code == "timeout"
