"""The far end of the bus benchmarks, run as its own process by bench_bus.py.

    python bench/_peer.py pong-raw|pong-bus|sink-raw|sink-bus --connect E --ns NS --robot R

``pong-*`` echoes every ping (cmd/joints/right) back on cmd/joints/left; ``sink-*`` counts the
camera stream (sensors/camera/head/image) and its one-way latency. ``*-raw`` uses plain
zenoh-python on the same keys and QoS, ``*-bus`` the Motive Bus (typed, validated). Every
peer declares a liveliness token ``health/<mode>`` once ready, runs until SIGTERM, prints one
``RESULT {json}`` line, closes its session and exits.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import zenoh  # noqa: E402

from motive import keys as K  # noqa: E402
from motive.bus import Bus, BusConfig, zenoh_config  # noqa: E402


def reliable(session: zenoh.Session, key: str) -> zenoh.Publisher:
    return session.declare_publisher(
        key, congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["pong-raw", "pong-codec", "pong-bus", "sink-raw", "sink-bus"])
    ap.add_argument("--name", help="liveliness token name (default: the mode)")
    ap.add_argument("--connect", required=True)
    ap.add_argument("--ns", required=True)
    ap.add_argument("--robot", required=True)
    ap.add_argument("--zmode", choices=["client", "peer"], default="client")
    args = ap.parse_args()
    cfg = BusConfig(mode=args.zmode, connect=[args.connect], ns=args.ns, robot=args.robot,
                    listen=["tcp/127.0.0.1:0"] if args.zmode == "peer" else [])
    stop = threading.Event()

    def on_signal(*_: object) -> None:
        stop.set()
        # zenoh's session close can hang when the router goes away at the same moment
        # (reproduced with raw zenoh-python too): never outlive that by more than 10 s
        guard = threading.Timer(10.0, os._exit, args=(3,))
        guard.daemon = True
        guard.start()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    result: dict[str, object] = {"mode": args.mode}
    count = [0, 0]  # messages, bytes
    lat: list[float] = []

    if args.mode.endswith(("-raw", "-codec")):
        with zenoh.open(zenoh_config(cfg)) as session:
            keys = K.KeySpace(cfg.ns, cfg.robot)
            if args.mode == "pong-raw":
                pub = reliable(session, keys.key(K.CMD_JOINTS, limb="left"))
                sub = session.declare_subscriber(
                    keys.key(K.CMD_JOINTS, limb="right"), lambda s: pub.put(s.payload)
                )
            elif args.mode == "pong-codec":  # raw zenoh + the msgspec codec, no Motive layer
                import msgspec

                from motive.messages import JointCommand

                dec, enc = msgspec.msgpack.Decoder(JointCommand), msgspec.msgpack.Encoder()
                pub = reliable(session, keys.key(K.CMD_JOINTS, limb="left"))
                sub = session.declare_subscriber(
                    keys.key(K.CMD_JOINTS, limb="right"),
                    lambda s: pub.put(enc.encode(dec.decode(s.payload.to_bytes()))),
                )
            else:

                def on_frame(s: zenoh.Sample) -> None:
                    now = time.monotonic()
                    data = s.payload.to_bytes()
                    lat.append(now - struct.unpack_from("<d", data)[0])
                    count[0] += 1
                    count[1] += len(data)

                sub = session.declare_subscriber(keys.key(K.CAMERA_IMAGE, camera="head"), on_frame)
            token = session.liveliness().declare_token(keys.key(K.HEALTH, service=args.name or args.mode))
            stop.wait()
            token.undeclare()
            sub.undeclare()
    else:
        with Bus(cfg, args.mode) as bus:
            if args.mode == "pong-bus":
                pub = bus.publisher(K.CMD_JOINTS, limb="left")
                bus.subscribe(K.CMD_JOINTS, lambda r: pub.put(r.msg), limb="right")
            else:

                def on_image(r: object) -> None:
                    now = time.monotonic()
                    msg = r.msg  # type: ignore[attr-defined]
                    lat.append(now - msg.stamp)
                    count[0] += 1
                    count[1] += len(msg.data)

                bus.subscribe(K.CAMERA_IMAGE, on_image, camera="head")
            bus.declare_health(args.name or args.mode)
            stop.wait()
            result["rejected"] = sum(c.rejected for c in bus.counters.values())
    result.update(received=count[0], bytes=count[1], latency=lat)
    print("RESULT " + json.dumps(result), flush=True)
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
