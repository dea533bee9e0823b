"""dora-rs camera sink: counts frames and their one-way latency."""

from __future__ import annotations

import json
import os
import struct
import time

from dora import Node

OUT = os.environ["BENCH_OUT"]


def main() -> None:
    node = Node()
    lat: list[float] = []
    nbytes = 0
    for event in node:
        if event["type"] == "INPUT" and event["id"] == "image":
            now = time.monotonic()
            arr = event["value"]
            buf = arr.buffers()[1]
            lat.append(now - struct.unpack_from("<d", buf)[0])
            nbytes += len(arr)
        elif event["type"] == "STOP":
            break
    with open(OUT, "w") as f:
        json.dump({"received": len(lat), "bytes": nbytes, "latency": lat}, f)


if __name__ == "__main__":
    main()
