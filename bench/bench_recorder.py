"""Recorder benchmark: write rate and dropped messages of ``motive record``, side by side.

    python bench/bench_recorder.py [--seconds 5] [--flood-seconds 3]

1. Writer capacity without the bus: samples handed straight to the MCAP writer thread
   (decode, wire channel, JSON view, zstd chunks): small messages, and camera frames with a
   JPEG view, a PNG view and no view.
2. A robot-like mix through a real router into a ``motive record`` process: joint states
   100 Hz, two grippers 100 Hz, two 320x240 RGB cameras 30 Hz (the ceiling one with depth),
   percept 30 Hz. Per image view (jpeg / png / none): messages sent and written, dropped,
   write rate, file size, the recorder's backlog (seconds it kept writing after the publisher
   stopped) and the time it took to close the file after SIGTERM.
3. A flood of small reliable messages as fast as one Python publisher can send, with a
   small (1000) and the default (10000) queue: the drops are counted, not silent.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from motive import keys as K  # noqa: E402
from motive.bus import Bus  # noqa: E402
from motive.messages import ClockAck, GripperState, Image, JointState, Percept, encode  # noqa: E402
from motive.recorder import Recorder, read_info  # noqa: E402
from motive.testing import Stack, running_stack  # noqa: E402

MOTIVE = [sys.executable, "-m", "motive.cli.main"]
NAMES = [f"{s}_{j}" for s in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
NAMES += ["head_pan", "l_gripper_l_finger_joint", "l_gripper_r_finger_joint",
          "r_gripper_l_finger_joint", "r_gripper_r_finger_joint"]


def machine() -> str:
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), "?")
    return f"nproc {os.cpu_count()}, {cpu}, load avg {os.getloadavg()[0]:.2f}"


def camera_frame(camera: str, tick: int, depth: bool) -> Image:
    rng = np.random.default_rng(tick)
    rgb = np.full((240, 320, 3), (190, 190, 185), np.uint8)  # table grey with bricks and noise
    for k in range(6):
        y, x = rng.integers(0, 200), rng.integers(0, 280)
        rgb[y:y + 30, x:x + 40] = (30, 160, 60) if k % 2 else (240, 130, 20)
    rgb = np.clip(rgb.astype(np.int16) + rng.integers(-6, 7, rgb.shape), 0, 255).astype(np.uint8)
    d = np.full((240, 320), 1.1, np.float32) if depth else None
    return Image(tick=tick, stamp=tick / 30, camera=camera, width=320, height=240, encoding="rgb8",
                 data=rgb.tobytes(), depth_encoding="32FC1" if depth else "",
                 depth=d.tobytes() if d is not None else b"")


def streams(tick0: int = 0) -> list[tuple[float, K.KeyDef, dict[str, str], object]]:
    """(rate Hz, key, params, message factory(tick)) of the robot-like mix."""
    frames = {c: [camera_frame(c, i, c == "ceiling") for i in range(4)] for c in ("head", "ceiling")}
    return [
        (100.0, K.JOINTS, {}, lambda t: JointState(tick=t, stamp=t / 100, names=NAMES,
                                                   position=[0.01 * t] * len(NAMES),
                                                   velocity=[0.0] * len(NAMES),
                                                   effort=[0.1] * len(NAMES))),
        (100.0, K.GRIPPER, {"side": "left"}, lambda t: GripperState(
            tick=t, stamp=t / 100, side="left", holding=False, opening=1.0, force=0.0)),
        (100.0, K.GRIPPER, {"side": "right"}, lambda t: GripperState(
            tick=t, stamp=t / 100, side="right", holding=t % 2 == 0, opening=0.4, force=5.0)),
        (30.0, K.CAMERA_IMAGE, {"camera": "head"}, lambda t: frames["head"][t % 4]),
        (30.0, K.CAMERA_IMAGE, {"camera": "ceiling"}, lambda t: frames["ceiling"][t % 4]),
        (30.0, K.PERCEPT, {}, lambda t: Percept(tick=t, stamp=t / 30,
                                                scalars={f"s{i}": 0.5 for i in range(24)},
                                                objects=[], humans=[])),
    ]


# --- 1. writer capacity -----------------------------------------------------------


def capacity(stack: Stack, tmp: Path) -> list[tuple[str, float, float]]:
    """(case, messages/s, MB/s) of the writer thread alone."""
    out = []
    small = encode(JointState(tick=1, stamp=0.1, names=NAMES, position=[0.1] * len(NAMES),
                              velocity=[0.0] * len(NAMES), effort=[0.0] * len(NAMES)))
    img = encode(camera_frame("ceiling", 1, True))
    with stack.bus("bench-cap") as bus:
        jkey, ikey = bus.key(K.JOINTS), bus.key(K.CAMERA_IMAGE, camera="ceiling")
        for case, key, payload, n, fmt in (
            ("JointState (21 joints), JSON view", jkey, small, 20000, "jpeg"),
            ("Image rgb8+depth, JPEG view", ikey, img, 300, "jpeg"),
            ("Image rgb8+depth, PNG view", ikey, img, 300, "png"),
            ("Image rgb8+depth, no view", ikey, img, 300, "none"),
        ):
            rec = Recorder(bus, tmp / f"cap-{fmt}-{n}.mcap", [f"{bus.keys.prefix}/nothing"],
                           image_format=fmt, json_views=fmt != "none")
            rec.start()
            now = time.time_ns()
            t0 = time.perf_counter()
            for i in range(n):
                rec._write(key, payload, now + i, now + i)
            rec.close()
            dt = time.perf_counter() - t0
            out.append((case, n / dt, n * len(payload) / dt / 1e6))
    return out


# --- 2./3. through the bus into `motive record` -----------------------------------


def start_recorder(stack: Stack, name: str, path: Path, *extra: str) -> None:
    stack.start(name, [*MOTIVE, "record", "-o", str(path), "--name", name, "--report", "0.25", *extra])
    stack.wait_alive([name], timeout=30)


def wait_settled(stack: Stack, name: str, quiet: float = 1.0, timeout: float = 60.0) -> float:
    """Wait until the recorder's written count (its progress lines) stops growing.

    Returns the seconds from the call to the last growth: the recorder's backlog.
    """
    t0 = time.monotonic()
    last, since = -1, t0
    while time.monotonic() < t0 + timeout:
        counts = re.findall(r"record: received \d+, written (\d+)", stack.procs[name].log())
        n = int(counts[-1]) if counts else 0
        if n != last:
            last, since = n, time.monotonic()
        elif time.monotonic() - since >= quiet:
            break
        time.sleep(0.05)
    return max(0.0, since - t0 - 0.25)  # progress lines come every 0.25 s


def stop_recorder(stack: Stack, name: str) -> tuple[dict[str, float], float]:
    """SIGTERM the recorder; (its final counters, seconds it took to finish the file)."""
    t0 = time.monotonic()
    code = stack.stop(name, timeout=120)
    drain = time.monotonic() - t0
    log = stack.procs[name].log()
    m = re.search(r"record: done: received (\d+), written (\d+), dropped (\d+), rejected (\d+)", log)
    if code != 0 or not m:
        raise RuntimeError(f"recorder exited {code}:\n{log[-2000:]}")
    keys = ("received", "written", "dropped", "rejected")
    return dict(zip(keys, map(float, m.groups()), strict=True)), drain


def publish_mix(bus: Bus, seconds: float) -> tuple[int, float]:
    plan = streams()
    pubs = [(1.0 / rate, bus.publisher(kd, **params), make) for rate, kd, params, make in plan]
    due = [time.monotonic()] * len(pubs)
    ticks = [0] * len(pubs)
    sent = 0
    t_end = time.monotonic() + seconds
    t0 = time.monotonic()
    while True:
        i = min(range(len(due)), key=due.__getitem__)
        if due[i] >= t_end:
            break
        wait = due[i] - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        period, pub, make = pubs[i]
        pub.put(make(ticks[i]))
        ticks[i] += 1
        sent += 1
        due[i] += period
    return sent, time.monotonic() - t0


def flood(bus: Bus, seconds: float) -> tuple[int, float]:
    pub = bus.publisher(K.CLOCK_ACK, service="flood")
    msg = ClockAck(tick=1, service="flood")
    sent = 0
    t0 = time.monotonic()
    t_end = t0 + seconds
    while time.monotonic() < t_end:
        for _ in range(100):
            pub.put(msg)
        sent += 100
    return sent, time.monotonic() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="duration of each mix run")
    ap.add_argument("--flood-seconds", type=float, default=3.0)
    args = ap.parse_args()
    print(f"machine: {machine()}", flush=True)
    with tempfile.TemporaryDirectory(prefix="motive-bench-rec-") as tmpd, \
            running_stack(Path(tmpd) / "stack") as stack:
        tmp = Path(tmpd)
        cap = capacity(stack, tmp)
        mix_rows = []
        for fmt in ("jpeg", "png", "none"):
            path = tmp / f"mix-{fmt}.mcap"
            extra = ["--no-json"] if fmt == "none" else ["--image-format", fmt]
            start_recorder(stack, f"rec-{fmt}", path, *extra)
            with stack.bus("bench-mix") as bus:
                sent, dt = publish_mix(bus, args.seconds)
                backlog = wait_settled(stack, f"rec-{fmt}")
            st, drain = stop_recorder(stack, f"rec-{fmt}")
            info = read_info(path)
            wire = sum(c.count for c in info.channels if c.message_encoding == "msgpack")
            mix_rows.append((fmt, sent, dt, st, backlog, drain, wire, info.size))
            print(f"mix {fmt}: done", flush=True)
        flood_rows = []
        for q in (1000, 10000):
            path = tmp / f"flood-{q}.mcap"
            start_recorder(stack, f"flood-{q}", path, "--queue", str(q))
            with stack.bus("bench-flood") as bus:
                sent, dt = flood(bus, args.flood_seconds)
                backlog = wait_settled(stack, f"flood-{q}")
            st, drain = stop_recorder(stack, f"flood-{q}")
            flood_rows.append((q, sent, dt, st, backlog, drain))
            print(f"flood queue {q}: done", flush=True)

    print()
    print("1. Writer capacity (no bus: samples handed to the writer thread; decode + wire + view + zstd)")
    print(f"  {'case':<36} {'msg/s':>9} {'MB/s in':>8}")
    for case, rate, mbs in cap:
        print(f"  {case:<36} {rate:>9.0f} {mbs:>8.1f}")
    print()
    print(f"2. Robot-like mix for {args.seconds:.0f} s into `motive record` (joints 100 Hz, 2 grippers "
          "100 Hz, 2 cameras 320x240 30 Hz, percept 30 Hz)")
    print(f"  {'image view':<10} {'sent':>6} {'sent/s':>7} {'recv':>6} {'written':>7} {'dropped':>7} "
          f"{'in MCAP':>7} {'write/s':>8} {'file MB':>8} {'backlog':>7} {'close s':>7}")
    print("  (sent - recv: latest-QoS samples that Zenoh dropped on the way, never seen by the recorder)")
    for fmt, sent, dt, st, backlog, drain, wire, size in mix_rows:
        print(f"  {fmt:<10} {sent:>6} {sent / dt:>7.0f} {st['received']:>6.0f} {st['written']:>7.0f} "
              f"{st['dropped']:>7.0f} {wire:>7} {st['written'] / (dt + backlog):>8.0f} "
              f"{size / 1e6:>8.1f} {backlog:>7.2f} {drain:>7.2f}")
    print()
    print(f"3. Flood of ClockAck (reliable) for {args.flood_seconds:.0f} s, as fast as one publisher can")
    print(f"  {'queue':>6} {'sent':>7} {'sent/s':>7} {'recv':>7} {'written':>7} {'dropped':>7} "
          f"{'write/s':>8} {'backlog':>7} {'close s':>7}")
    for q, sent, dt, st, backlog, drain in flood_rows:
        print(f"  {q:>6} {sent:>7} {sent / dt:>7.0f} {st['received']:>7.0f} {st['written']:>7.0f} "
              f"{st['dropped']:>7.0f} {st['written'] / (dt + backlog):>8.0f} {backlog:>7.2f} {drain:>7.2f}")
    lost = [sent - st["received"] for _q, sent, _dt, st, _b, _d in flood_rows]
    print(f"  not received by the recorder at all (sent - recv): {', '.join(str(int(x)) for x in lost)}"
          f" (median {statistics.median(lost):.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
