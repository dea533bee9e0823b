"""dora-rs camera source: 320x240 RGB frames (first 8 bytes: CLOCK_MONOTONIC send time).

BENCH_RATE > 0: one frame per timer tick (the dataflow sets the timer); BENCH_RATE = 0: as
fast as possible for BENCH_SECONDS.
"""

from __future__ import annotations

import json
import os
import struct
import time

import numpy as np
import pyarrow as pa
from dora import Node

SECONDS = float(os.environ.get("BENCH_SECONDS", "3"))
RATE = float(os.environ.get("BENCH_RATE", "0"))
OUT = os.environ["BENCH_OUT"]
FRAME = np.frombuffer(os.urandom(320 * 240 * 3), np.uint8).copy()


def send(node: Node) -> None:
    struct.pack_into("<d", FRAME, 0, time.monotonic())
    node.send_output("image", pa.array(FRAME))


def main() -> None:
    node = Node()
    sent = 0
    end = None
    for event in node:
        if event["type"] == "STOP":
            break
        if event["type"] != "INPUT" or event["id"] != "tick":
            continue
        if end is None:
            end = time.monotonic() + SECONDS
        if RATE > 0:
            send(node)
            sent += 1
            if time.monotonic() >= end:
                break
        else:
            while time.monotonic() < end:
                send(node)
                sent += 1
            break
    with open(OUT, "w") as f:
        json.dump({"sent": sent}, f)


if __name__ == "__main__":
    main()
