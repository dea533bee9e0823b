"""dora-rs ping node: sends the payload, waits for the echo, records round-trip times."""

from __future__ import annotations

import json
import os
import time

import pyarrow as pa
from dora import Node

N = int(os.environ.get("BENCH_N", "1000"))
WARMUP = int(os.environ.get("BENCH_WARMUP", "100"))
SIZE = int(os.environ.get("BENCH_SIZE", "600"))
OUT = os.environ["BENCH_OUT"]


def main() -> None:
    node = Node()
    payload = pa.array(bytearray(os.urandom(SIZE)), type=pa.uint8())
    rtts: list[float] = []
    sent_at = 0.0
    started = False
    for event in node:
        if event["type"] != "INPUT":
            if event["type"] == "STOP":
                break
            continue
        if event["id"] == "tick":
            if not started:  # kick off once every node runs
                started = True
                sent_at = time.perf_counter()
                node.send_output("ping", payload)
            continue
        if event["id"] == "pong":
            now = time.perf_counter()
            rtts.append(now - sent_at)
            if len(rtts) >= N + WARMUP:
                break
            sent_at = time.perf_counter()
            node.send_output("ping", payload)
    with open(OUT, "w") as f:
        json.dump({"rtt": rtts[WARMUP:]}, f)


if __name__ == "__main__":
    main()
