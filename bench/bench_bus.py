"""Bus benchmark: round trip and camera-stream throughput, Motive Bus vs raw zenoh vs dora-rs.

    python bench/bench_bus.py [--rounds 5] [--n 2000] [--camera-seconds 5] [--flood-seconds 3]

All figures come from one run, side by side:

1. Round trip (ping/pong) of a typed ``JointCommand`` (7 joints, 218 bytes, reliable QoS)
   between this process and a pong process: the Motive Bus (encode, validated decode,
   counters) against raw zenoh-python on the same keys, QoS and payload bytes, against raw
   zenoh-python plus the same msgspec codec without the Bus (how much is the codec), in two
   topologies (client -> router -> client, and peer-to-peer), and against two Python nodes of
   a dora-rs 1.1 dataflow (``dora run``) exchanging the same 218 bytes as an Arrow UInt8
   array. The zenoh variants alternate in blocks of 100 so that load on the shared machine
   hits them alike; the in-process cost of the Bus per hop is measured on its own too.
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
from motive.bus import Bus, BusConfig, zenoh_config  # noqa: E402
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


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "not installed"


def _dora_version() -> str:
    return _version("dora-rs")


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
            f"eclipse-zenoh {_version('eclipse-zenoh')}, dora-rs {_dora_version()}, load avg {load:.2f}")


def zconf(stack: Stack, zmode: str, robot: str) -> BusConfig:
    listen = ["tcp/127.0.0.1:0"] if zmode == "peer" else []
    return BusConfig(mode=zmode, connect=[stack.endpoint], listen=listen, ns=stack.ns, robot=robot)


def peer(stack: Stack, mode: str, zmode: str = "client", robot: str | None = None) -> str:
    """Start a peer process; its name (and liveliness token) is returned once it is ready."""
    name = f"{mode}-{zmode}"
    robot = robot or stack.robot
    stack.start(name, [*PEER, mode, "--name", name, "--zmode", zmode, "--connect", stack.endpoint,
                       "--ns", stack.ns, "--robot", robot])
    with Bus(BusConfig(connect=[stack.endpoint], ns=stack.ns, robot=robot), "bench-wait") as b:
        missing = b.wait_alive([name], 30)
    if missing:
        raise TimeoutError(f"{name} not alive:\n{stack.procs[name].log()[-2000:]}")
    return name


def peer_result(stack: Stack, name: str) -> dict:
    code = stack.stop(name)
    log = stack.procs[name].log()
    lines = [ln for ln in log.splitlines() if ln.startswith("RESULT ")]
    if code != 0 or not lines:
        raise RuntimeError(f"peer {name} exited {code}:\n{log[-2000:]}")
    return json.loads(lines[-1][7:])


# --- round trip -----------------------------------------------------------------


class RawPing:
    """Ping over plain zenoh-python: publish pre-encoded bytes, wait for the echo."""

    def __init__(self, cfg: BusConfig) -> None:
        keys = K.KeySpace(cfg.ns, cfg.robot)
        self.payload = encode(ping_msg(0))
        self.got = threading.Event()
        self.session = zenoh.open(zenoh_config(cfg))
        self.pub = self.session.declare_publisher(
            keys.key(K.CMD_JOINTS, limb="right"),
            congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE,
        )
        self.sub = self.session.declare_subscriber(keys.key(K.CMD_JOINTS, limb="left"),
                                                   lambda s: self.got.set())

    def once(self, i: int, timeout: float = 2.0) -> float:
        self.got.clear()
        t0 = time.perf_counter()
        self.pub.put(self.payload)
        if not self.got.wait(timeout):
            raise TimeoutError("raw pong did not answer")
        return time.perf_counter() - t0

    def close(self) -> None:
        self.sub.undeclare()
        self.pub.undeclare()
        self.session.close()


class CodecPing(RawPing):
    """Ping over plain zenoh-python plus the msgspec codec (encode, validated decode), no Bus."""

    def __init__(self, cfg: BusConfig, n: int) -> None:
        import msgspec

        super().__init__(cfg)
        self.msgs = [ping_msg(i) for i in range(n)]
        self.enc = msgspec.msgpack.Encoder()
        dec = msgspec.msgpack.Decoder(JointCommand)
        self.sub.undeclare()
        keys = K.KeySpace(cfg.ns, cfg.robot)
        self.sub = self.session.declare_subscriber(
            keys.key(K.CMD_JOINTS, limb="left"),
            lambda s: (dec.decode(s.payload.to_bytes()), self.got.set()),
        )

    def once(self, i: int, timeout: float = 2.0) -> float:
        self.got.clear()
        t0 = time.perf_counter()
        self.pub.put(self.enc.encode(self.msgs[i % len(self.msgs)]))
        if not self.got.wait(timeout):
            raise TimeoutError("codec pong did not answer")
        return time.perf_counter() - t0


class BusPing:
    """Ping over the Motive Bus: a typed JointCommand, decoded and validated at both ends."""

    def __init__(self, cfg: BusConfig, n: int) -> None:
        self.msgs = [ping_msg(i) for i in range(n)]
        self.got = threading.Event()
        self.bus = Bus(cfg, "bench-ping")
        self.pub = self.bus.publisher(K.CMD_JOINTS, limb="right")
        self.bus.subscribe(K.CMD_JOINTS, lambda r: self.got.set(), limb="left")

    def once(self, i: int, timeout: float = 2.0) -> float:
        msg = self.msgs[i % len(self.msgs)]
        self.got.clear()
        t0 = time.perf_counter()
        self.pub.put(msg)
        if not self.got.wait(timeout):
            raise TimeoutError("bus pong did not answer")
        return time.perf_counter() - t0

    def close(self) -> None:
        self.bus.close()


def rtt_interleaved(
    stack: Stack, zmode: str, n: int, warmup: int, block: int
) -> tuple[list[float], list[float], list[float]]:
    """Raw, raw+codec and Bus round trips in alternating blocks (machine load hits all alike).

    Each transport has its own robot id, so each ping is answered by its own pong only.
    """
    robots = {t: f"{stack.robot}-{t}" for t in ("raw", "codec", "bus")}
    names = [peer(stack, f"pong-{t}", zmode, r) for t, r in robots.items()]
    pings = {
        "raw": RawPing(zconf(stack, zmode, robots["raw"])),
        "codec": CodecPing(zconf(stack, zmode, robots["codec"]), block),
        "bus": BusPing(zconf(stack, zmode, robots["bus"]), block),
    }
    out: dict[str, list[float]] = {t: [] for t in pings}
    try:
        for p in pings.values():
            # until both directions have routes (peers learn each other's subscriptions
            # through the router's gossip, so the very first samples may go nowhere)
            for attempt in range(50):
                try:
                    p.once(0, timeout=0.2)
                    break
                except TimeoutError:
                    if attempt == 49:
                        raise
            for i in range(warmup):
                p.once(i)
        for b in range(max(1, n // block)):
            order = ("raw", "codec", "bus") if b % 2 == 0 else ("bus", "codec", "raw")
            for name in order:
                p = pings[name]
                out[name] += [p.once(i) for i in range(block)]
    finally:
        for p in pings.values():
            p.close()
        for name in names:
            peer_result(stack, name)
    return out["raw"], out["codec"], out["bus"]


def layer_cost(n: int = 20000, reps: int = 7) -> tuple[float, float]:
    """Per-message cost (us) of put + delivery to a callback inside one process: raw vs Bus.

    No network, no second process: what the Bus adds per hop (encode, decode + validation,
    counters, Received), measured without the noise of the round trip. Median of ``reps``.
    """
    cfg = BusConfig(mode="peer", connect=[], listen=[], ns="bench", robot="layer")
    raw_t, bus_t = [], []
    with Bus(cfg, "bench-layer") as bus:
        raw_key = K.KeySpace("bench", "layer-raw").key(K.CMD_JOINTS, limb="right")
        got = [0]

        def count(_x: object) -> None:
            got[0] += 1

        bus.session.declare_subscriber(raw_key, count)
        zpub = bus.session.declare_publisher(
            raw_key, congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        bus.subscribe(K.CMD_JOINTS, count, limb="right")
        tpub = bus.publisher(K.CMD_JOINTS, limb="right")
        msg = ping_msg(1)
        payload = encode(msg)
        for _ in range(reps):
            t0 = time.perf_counter()
            for _ in range(n):
                zpub.put(payload)
            raw_t.append((time.perf_counter() - t0) / n * 1e6)
            t0 = time.perf_counter()
            for _ in range(n):
                tpub.put(msg)
            bus_t.append((time.perf_counter() - t0) / n * 1e6)
        deadline = time.monotonic() + 10
        while got[0] < 2 * n * reps and time.monotonic() < deadline:
            time.sleep(0.01)
    return statistics.median(raw_t), statistics.median(bus_t)


def dora_cli() -> str | None:
    """The dora CLI: next to this interpreter (a venv's bin/), else on PATH."""
    beside = Path(sys.executable).parent / "dora"
    return str(beside) if beside.exists() else shutil.which("dora")


def dora_available() -> str:
    """'' if dora can run here, else why not."""
    if dora_cli() is None:
        return ("the `dora` CLI is not installed (pip install '.[bench]' installs dora-rs and "
                "dora-rs-cli 1.1.0)")
    try:
        import dora  # noqa: F401
    except ImportError as exc:
        return f"the dora Python API (PyPI dora-rs) does not import: {exc}"
    return ""


def dora_run(nodes: str, workdir: Path, timeout: float) -> None:
    df = workdir / "dataflow.yml"
    df.write_text(f"nodes:\n{nodes}")
    proc = subprocess.run([dora_cli() or "dora", "run", str(df)], cwd=workdir, capture_output=True,
                          text=True, timeout=timeout)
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
    name = peer(stack, "sink-raw")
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
    r = peer_result(stack, name)
    r["sent"], r["seconds"] = sent, seconds
    return r


def stream_bus(stack: Stack, seconds: float, rate: float) -> dict:
    name = peer(stack, "sink-bus")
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
    r = peer_result(stack, name)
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
    return f"  {name:<28} {len(xs):>6} {p50:>9.1f} {p99:>9.1f} {statistics.mean(xs) * 1e6:>9.1f}  {ratio}"


def stream_row(name: str, r: dict) -> str:
    lat = r.get("latency") or [float("nan")]
    return (f"  {name:<22} {r['sent'] / r['seconds']:>9.1f} {r['received'] / r['seconds']:>9.1f} "
            f"{r['bytes'] / r['seconds'] / 1e6:>8.1f} {100 * (1 - r['received'] / max(1, r['sent'])):>6.1f} "
            f"{pct(lat, 0.5) * 1e3:>8.2f} {pct(lat, 0.99) * 1e3:>8.2f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="rounds of (client, peer, dora)")
    ap.add_argument("--n", type=int, default=2000, help="round trips per round and transport")
    ap.add_argument("--block", type=int, default=100, help="raw/bus alternate every this many")
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--camera-seconds", type=float, default=5.0)
    ap.add_argument("--flood-seconds", type=float, default=3.0)
    ap.add_argument("--no-dora", action="store_true")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args()

    print(f"machine: {machine()}", flush=True)
    why_no_dora = "disabled with --no-dora" if args.no_dora else dora_available()
    size = len(encode(ping_msg(0)))
    rtt: dict[str, list[float]] = {
        f"{t} {z}": [] for z in ("client", "peer") for t in ("raw", "codec", "bus")
    } | {"dora": []}
    streams: dict[str, dict] = {}
    layer_raw, layer_bus = layer_cost()
    print(f"layer cost per message, in-process: raw {layer_raw:.2f} us, Bus {layer_bus:.2f} us", flush=True)
    with tempfile.TemporaryDirectory(prefix="motive-bench-") as tmp, running_stack(Path(tmp) / "stack") as stack:
        work = Path(tmp)
        for r in range(args.rounds):
            line = [f"round {r + 1}/{args.rounds}:"]
            for zmode in ("client", "peer"):
                raw, codec, bus = rtt_interleaved(stack, zmode, args.n, args.warmup, args.block)
                rtt[f"raw {zmode}"] += raw
                rtt[f"codec {zmode}"] += codec
                rtt[f"bus {zmode}"] += bus
                line.append(f"{zmode} raw {pct(raw, .5) * 1e6:.0f} bus {pct(bus, .5) * 1e6:.0f} us "
                            f"({pct(bus, .5) / pct(raw, .5):.3f});")
            if not why_no_dora:
                try:
                    d = rtt_dora(work, args.n, args.warmup, size)
                    rtt["dora"] += d
                    line.append(f"dora {pct(d, .5) * 1e6:.0f} us")
                except Exception as exc:  # noqa: BLE001 - say why and go on
                    why_no_dora = f"dora run failed: {exc}"
            print(" ".join(line), flush=True)

        for label, seconds, rate in (("30 Hz", args.camera_seconds, 30.0), ("max", args.flood_seconds, 0.0)):
            streams[f"raw {label}"] = stream_raw(stack, seconds, rate)
            streams[f"bus {label}"] = stream_bus(stack, seconds, rate)
            if not why_no_dora:
                try:
                    streams[f"dora {label}"] = stream_dora(work, seconds, rate)
                except Exception as exc:  # noqa: BLE001
                    print(f"dora stream failed: {exc}")

    print()
    print(f"Round trip of a {size}-byte typed JointCommand between two processes, "
          f"{args.rounds} rounds x {args.n} per transport (raw, raw+codec and Bus "
          f"alternating every {args.block}), after {args.warmup} warm-up")
    print("  client: client -> router -> client (the default deployment); peer: peer-to-peer "
          "(both peers also connected to the router)")
    print("  raw zenoh + msgspec: plain zenoh-python plus the same msgspec encode / validated decode "
          "at both ends, without the Bus")
    print(f"  {'':<28} {'n':>6} {'p50 us':>9} {'p99 us':>9} {'mean us':>9}  p50 ratio")
    for zmode in ("client", "peer"):
        raw, bus = rtt[f"raw {zmode}"], rtt[f"bus {zmode}"]
        print(rtt_row(f"raw zenoh-python, {zmode}", raw, None))
        print(rtt_row(f"raw zenoh + msgspec, {zmode}", rtt[f"codec {zmode}"], raw) + "  (to raw zenoh)")
        print(rtt_row(f"motive Bus, {zmode}", bus, raw) + "  (to raw zenoh)")
    dora = rtt["dora"]
    if dora:
        print(rtt_row("dora-rs 1.1.0, 2 py nodes", dora, None))
    else:
        print(f"  dora-rs: not measured: {why_no_dora}")
    print()
    verdict = {}
    for zmode in ("client", "peer"):
        raw, bus = rtt[f"raw {zmode}"], rtt[f"bus {zmode}"]
        ratio = pct(bus, 0.5) / pct(raw, 0.5)
        verdict[f"bus/raw {zmode}"] = ratio
        print(f"  Bus / raw zenoh p50, {zmode:<6}: {ratio:.3f}  (target <= 1.15: "
              f"{'met' if ratio <= 1.15 else 'NOT met'})")
    if dora:
        for zmode in ("client", "peer"):
            dr = pct(rtt[f"bus {zmode}"], 0.5) / pct(dora, 0.5)
            verdict[f"bus/dora {zmode}"] = dr
            print(f"  Bus / dora-rs p50,  {zmode:<6}: {dr:.3f}  (target <= 0.667: "
                  f"{'met' if dr <= 2 / 3 else 'NOT met'})")
    print(f"  Layer cost per message (put + callback in one process, no network): raw zenoh "
          f"{layer_raw:.2f} us, Bus {layer_bus:.2f} us: the Bus adds {layer_bus - layer_raw:.2f} us "
          f"per hop, {2 * (layer_bus - layer_raw):.1f} us per round trip (2 hops)")
    print()
    print("Camera stream, 320x240 RGB (230400 B + header), latest QoS (best effort, drop), client mode")
    print(f"  {'':<22} {'sent/s':>9} {'recv/s':>9} {'MB/s':>8} {'drop%':>6} {'p50 ms':>8} {'p99 ms':>8}")
    for name, r in streams.items():
        print(stream_row(name, r))
    if args.json:
        summary = {
            "machine": machine(),
            "rtt_us": {k: {"p50": pct(v, .5) * 1e6, "p99": pct(v, .99) * 1e6, "n": len(v)}
                       for k, v in rtt.items() if v},
            "ratios": verdict,
            "layer_us": {"raw": layer_raw, "bus": layer_bus},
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
