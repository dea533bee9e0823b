"""Bus benchmark: round trip and camera-stream throughput, Motive Bus vs raw zenoh vs dora-rs.

    python bench/bench_bus.py [--rounds 5] [--n 2000] [--camera-seconds 5] [--flood-seconds 3]

All figures come from one run, side by side:

1. Round trip (ping/pong) of a typed ``JointCommand`` (7 joints, reliable QoS) between two
   processes through a local router: the Motive Bus (encode, validate, decode, counters)
   against raw zenoh-python on the same keys, QoS and payload bytes, against two Python nodes
   of a dora-rs dataflow (``dora run``) exchanging the same number of bytes as an Arrow
   UInt8 array. Raw and Bus alternate in rounds so that load on the machine hits both alike.
2. A camera-sized stream (320x240 RGB, 230 kB, latest QoS: best effort, drop on congestion)
   at 30 Hz and as fast as possible: frames received per second, MB/s, one-way latency.

Every process it starts (router, peers, dora) closes its session and exits.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import zenoh  # noqa: E402

from motive import keys as K  # noqa: E402
from motive.bus import zenoh_config  # noqa: E402
from motive.messages import Image, JointCommand, encode  # noqa: E402
from motive.testing import Stack, running_stack  # noqa: E402

PEER = [sys.executable, str(REPO / "bench" / "_peer.py")]
DORA_DIR = REPO / "bench" / "dora"
JOINTS = [f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]


def ping_msg(i: int) -> JointCommand:
    return JointCommand(tick=i, limb="right", mode="position", names=JOINTS,
                        values=[0.1 * k + i * 1e-3 for k in range(7)], speed=0.5)


def pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))] if s else float("nan")


def machine() -> str:
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.node()}: nproc {os.cpu_count()}, {cpu}, Python {platform.python_version()}, "
            f"zenoh {zenoh.__version__ if hasattr(zenoh, '__version__') else '?'}, load avg {load:.2f}")


def peer(stack: Stack, mode: str) -> None:
    stack.start(mode, [*PEER, mode, "--connect", stack.endpoint, "--ns", stack.ns, "--robot", stack.robot])
    stack.wait_alive([mode], timeout=30)


def peer_result(stack: Stack, mode: str) -> dict:
    code = stack.stop(mode)
    log = stack.procs[mode].log()
    lines = [ln for ln in log.splitlines() if ln.startswith("RESULT ")]
    if code != 0 or not lines:
        raise RuntimeError(f"peer {mode} exited {code}:\n{log[-2000:]}")
    return json.loads(lines[-1][7:])


# --- round trip -----------------------------------------------------------------


def rtt_raw(stack: Stack, n: int, warmup: int) -> list[float]:
    got = threading.Event()
    keys = K.KeySpace(stack.ns, stack.robot)
    payload = encode(ping_msg(0))
    out: list[float] = []
    with zenoh.open(zenoh_config(stack.bus_config())) as session:
        pub = session.declare_publisher(
            keys.key(K.CMD_JOINTS, limb="right"),
            congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE,
        )
        sub = session.declare_subscriber(keys.key(K.CMD_JOINTS, limb="left"), lambda s: got.set())
        for i in range(n + warmup):
            got.clear()
            t0 = time.perf_counter()
            pub.put(payload)
            if not got.wait(2.0):
                raise TimeoutError("raw pong did not answer")
            if i >= warmup:
                out.append(time.perf_counter() - t0)
        sub.undeclare()
        pub.undeclare()
    return out


def rtt_bus(stack: Stack, n: int, warmup: int) -> list[float]:
    got = threading.Event()
    out: list[float] = []
    msgs = [ping_msg(i) for i in range(n + warmup)]
    with stack.bus("bench-ping") as bus:
        pub = bus.publisher(K.CMD_JOINTS, limb="right")
        bus.subscribe(K.CMD_JOINTS, lambda r: got.set(), limb="left")
        for i, msg in enumerate(msgs):
            got.clear()
            t0 = time.perf_counter()
            pub.put(msg)
            if not got.wait(2.0):
                raise TimeoutError("bus pong did not answer")
            if i >= warmup:
                out.append(time.perf_counter() - t0)
    return out


def dora_available() -> str:
    """'' if dora can run here, else why not."""
    if shutil.which("dora") is None:
        return "the `dora` CLI (PyPI dora-rs-cli) is not on PATH"
    try:
        import dora  # noqa: F401
    except ImportError as exc:
        return f"the dora Python API (PyPI dora-rs) does not import: {exc}"
    return ""


def dora_run(nodes: str, workdir: Path, timeout: float) -> None:
    df = workdir / "dataflow.yml"
    df.write_text(f"nodes:\n{nodes}")
    proc = subprocess.run(["dora", "run", str(df)], cwd=workdir, capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"dora run failed ({proc.returncode}):\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")


def rtt_dora(workdir: Path, n: int, warmup: int, size: int) -> list[float]:
    out = workdir / "dora_rtt.json"
    py = sys.executable
    nodes = f"""  - id: ping
    path: {py}
    args: {DORA_DIR / 'ping.py'}
    inputs:
      tick: dora/timer/millis/100
      pong: pong/pong
    outputs: [ping]
    env: {{BENCH_OUT: "{out}", BENCH_N: "{n}", BENCH_WARMUP: "{warmup}", BENCH_SIZE: "{size}"}}
  - id: pong
    path: {py}
    args: {DORA_DIR / 'pong.py'}
    inputs:
      ping: ping/ping
    outputs: [pong]
"""
    dora_run(nodes, workdir, timeout=120)
    return json.loads(out.read_text())["rtt"]


# --- camera stream --------------------------------------------------------------


def frame() -> bytearray:
    return bytearray(os.urandom(320 * 240 * 3))


def stream_raw(stack: Stack, seconds: float, rate: float) -> dict:
    peer(stack, "sink-raw")
    keys = K.KeySpace(stack.ns, stack.robot)
    data = frame()
    sent = 0
    with zenoh.open(zenoh_config(stack.bus_config())) as session:
        pub = session.declare_publisher(
            keys.key(K.CAMERA_IMAGE, camera="head"), congestion_control=zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.BEST_EFFORT, express=True,
        )
        t_end = time.monotonic() + seconds
        next_t = time.monotonic()
        while time.monotonic() < t_end:
            struct.pack_into("<d", data, 0, time.monotonic())
            pub.put(bytes(data))
            sent += 1
            if rate:
                next_t += 1.0 / rate
                time.sleep(max(0.0, next_t - time.monotonic()))
        time.sleep(0.5)
        pub.undeclare()
    r = peer_result(stack, "sink-raw")
    r["sent"], r["seconds"] = sent, seconds
    return r


def stream_bus(stack: Stack, seconds: float, rate: float) -> dict:
    peer(stack, "sink-bus")
    data = bytes(frame())
    sent = 0
    with stack.bus("bench-camera") as bus:
        pub = bus.publisher(K.CAMERA_IMAGE, camera="head")
        t_end = time.monotonic() + seconds
        next_t = time.monotonic()
        while time.monotonic() < t_end:
            pub.put(Image(tick=sent, stamp=time.monotonic(), camera="head", width=320, height=240,
                          encoding="rgb8", data=data))
            sent += 1
            if rate:
                next_t += 1.0 / rate
                time.sleep(max(0.0, next_t - time.monotonic()))
        time.sleep(0.5)
    r = peer_result(stack, "sink-bus")
    r["sent"], r["seconds"] = sent, seconds
    return r


def stream_dora(workdir: Path, seconds: float, rate: float) -> dict:
    src_out, sink_out = workdir / "dora_src.json", workdir / "dora_sink.json"
    py = sys.executable
    tick = f"dora/timer/millis/{int(round(1000 / rate))}" if rate else "dora/timer/millis/200"
    nodes = f"""  - id: source
    path: {py}
    args: {DORA_DIR / 'source.py'}
    inputs:
      tick: {tick}
    outputs: [image]
    env: {{BENCH_OUT: "{src_out}", BENCH_SECONDS: "{seconds}", BENCH_RATE: "{rate}"}}
  - id: sink
    path: {py}
    args: {DORA_DIR / 'sink.py'}
    inputs:
      image: source/image
    env: {{BENCH_OUT: "{sink_out}"}}
"""
    dora_run(nodes, workdir, timeout=seconds + 60)
    r = json.loads(sink_out.read_text())
    r["sent"], r["seconds"] = json.loads(src_out.read_text())["sent"], seconds
    return r


# --- report -----------------------------------------------------------------------


def rtt_row(name: str, xs: list[float], ref: list[float] | None) -> str:
    p50, p99 = pct(xs, 0.5) * 1e6, pct(xs, 0.99) * 1e6
    ratio = f"{pct(xs, 0.5) / pct(ref, 0.5):6.3f}" if ref else "     -"
    return f"  {name:<22} {len(xs):>6} {p50:>9.1f} {p99:>9.1f} {statistics.mean(xs) * 1e6:>9.1f}  {ratio}"


def stream_row(name: str, r: dict) -> str:
    lat = r.get("latency") or [float("nan")]
    return (f"  {name:<22} {r['sent'] / r['seconds']:>9.1f} {r['received'] / r['seconds']:>9.1f} "
            f"{r['bytes'] / r['seconds'] / 1e6:>8.1f} {100 * (1 - r['received'] / max(1, r['sent'])):>6.1f} "
            f"{pct(lat, 0.5) * 1e3:>8.2f} {pct(lat, 0.99) * 1e3:>8.2f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--n", type=int, default=2000, help="round trips per round and transport")
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--camera-seconds", type=float, default=5.0)
    ap.add_argument("--flood-seconds", type=float, default=3.0)
    ap.add_argument("--no-dora", action="store_true")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args()

    print(f"machine: {machine()}")
    why_no_dora = "disabled with --no-dora" if args.no_dora else dora_available()
    size = len(encode(ping_msg(0)))
    raw: list[float] = []
    bus: list[float] = []
    dora: list[float] = []
    round_ratios: list[float] = []
    streams: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="motive-bench-") as tmp, running_stack(Path(tmp) / "stack") as stack:
        work = Path(tmp)
        peer(stack, "pong-raw")
        peer(stack, "pong-bus")
        for r in range(args.rounds):
            order = [("raw", rtt_raw), ("bus", rtt_bus)] if r % 2 == 0 else [("bus", rtt_bus), ("raw", rtt_raw)]
            got = {}
            for name, fn in order:
                got[name] = fn(stack, args.n, args.warmup)
            raw += got["raw"]
            bus += got["bus"]
            round_ratios.append(pct(got["bus"], 0.5) / pct(got["raw"], 0.5))
            if not why_no_dora:
                try:
                    dora += rtt_dora(work, args.n, args.warmup, size)
                except Exception as exc:  # noqa: BLE001 - say why and go on
                    why_no_dora = f"dora run failed: {exc}"
            print(f"round {r + 1}/{args.rounds}: p50 raw {pct(got['raw'], .5) * 1e6:.1f} us, "
                  f"bus {pct(got['bus'], .5) * 1e6:.1f} us, ratio {round_ratios[-1]:.3f}", flush=True)
        peer_result(stack, "pong-raw")
        peer_result(stack, "pong-bus")

        for label, seconds, rate in (("30 Hz", args.camera_seconds, 30.0), ("max", args.flood_seconds, 0.0)):
            streams[f"raw {label}"] = stream_raw(stack, seconds, rate)
            streams[f"bus {label}"] = stream_bus(stack, seconds, rate)
            if not why_no_dora:
                try:
                    streams[f"dora {label}"] = stream_dora(work, seconds, rate)
                except Exception as exc:  # noqa: BLE001
                    print(f"dora stream failed: {exc}")

    print()
    print(f"Round trip, {size}-byte typed JointCommand, client -> router -> client, "
          f"{args.rounds} rounds x {args.n} (after {args.warmup} warm-up)")
    print(f"  {'':<22} {'n':>6} {'p50 us':>9} {'p99 us':>9} {'mean us':>9}  p50 ratio to raw zenoh")
    print(rtt_row("raw zenoh-python", raw, None))
    print(rtt_row("motive Bus (typed)", bus, raw))
    if dora:
        print(rtt_row("dora-rs 1.1 (2 py nodes)", dora, raw))
    else:
        print(f"  dora-rs: not measured: {why_no_dora}")
    ratio = pct(bus, 0.5) / pct(raw, 0.5)
    print(f"  Bus / raw zenoh p50: {ratio:.3f} (per-round: {', '.join(f'{x:.3f}' for x in round_ratios)}; "
          f"median {statistics.median(round_ratios):.3f}); target <= 1.15: "
          f"{'met' if ratio <= 1.15 else 'NOT met'}")
    if dora:
        dr = pct(bus, 0.5) / pct(dora, 0.5)
        print(f"  Bus / dora-rs p50: {dr:.3f}; target <= 0.667: {'met' if dr <= 2 / 3 else 'NOT met'}")
    print()
    print("Camera stream, 320x240 RGB (230400 B + header), latest QoS (best effort, drop)")
    print(f"  {'':<22} {'sent/s':>9} {'recv/s':>9} {'MB/s':>8} {'drop%':>6} {'p50 ms':>8} {'p99 ms':>8}")
    for name, r in streams.items():
        print(stream_row(name, r))
    if args.json:
        summary = {
            "machine": machine(),
            "rtt_us": {k: {"p50": pct(v, .5) * 1e6, "p99": pct(v, .99) * 1e6, "n": len(v)}
                       for k, v in (("raw", raw), ("bus", bus), ("dora", dora)) if v},
            "round_ratios": round_ratios,
            "dora": why_no_dora or "ok",
            "streams": {k: {kk: vv for kk, vv in v.items() if kk != "latency"} |
                        {"lat_p50_ms": pct(v.get("latency") or [], .5) * 1e3,
                         "lat_p99_ms": pct(v.get("latency") or [], .99) * 1e3}
                        for k, v in streams.items()},
        }
        Path(args.json).write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
