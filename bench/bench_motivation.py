"""Decision latency of the motivation: percept in -> motivation/state out, over the bus.

Graphs: the Fig. 8 graph (experiments/operational/ltm.yaml) and synthetic drive-goal graphs
of 1,000 and 10,000 goals (each goal: a predicate and a context over the percept scalars;
chains and trees of sub-goals under the five drives). For each graph, side by side in one
run: the in-process cost of one step (services.motivation.core) and the end-to-end latency
through a real Zenoh router and the real motivation process (the benchmark publishes a
percept, waits for the state of that tick, and publishes the next one).

    python bench/bench_motivation.py [--quick]

Prints a table; docs/performance.md (## Motivation) holds the figures of one run.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import msgspec  # noqa: E402
import yaml  # noqa: E402

from motive import keys as K  # noqa: E402
from motive.messages import PerceivedObject, Percept, encode  # noqa: E402
from motive.testing import running_stack  # noqa: E402

OP_DRIVES = REPO / "experiments/operational/drives.yaml"
OP_LTM = REPO / "experiments/operational/ltm.yaml"
DRIVES = ["task", "human", "energy", "novelty", "effectance"]

BASE = dict(
    light=1.0, operating_time=0.0, motor_effort=0.1, human_present=0.0, verifier_present=0.0,
    collector_present=0.0, thumbs_up=0.0, holding=0.0, gripper_free=1.0, piece_in_gripper=0.0,
    assembled_in_gripper=0.0, assembled=0.0, in_storage=0.0, pieces_in_storage=0.0,
    piece_in_assembly_area=0.0, pieces_in_basket=0.0, basket_present=0.0, bricks_on_table=4.0, brick_to_assemble=1.0,
    button_present=1.0, gripper_speed=0.0, focus_distance=0.5, focus_angle=0.0, range=0.3,
    object_between_pads=0.0, piece_shown_to_human=0.0,
)


def percepts(n: int) -> list[Percept]:
    """A Fig. 10-like run: light decays and comes back, operators come and go, the arm moves."""
    out = []
    sc = dict(BASE)
    for t in range(n):
        sc = dict(sc)
        sc["operating_time"] = float(t)
        sc["light"] = max(0.0, 1.0 - 0.02 * (t % 45))
        present = 85 <= t % 250 < 150 or 200 <= t % 250 < 225
        sc["human_present"] = float(present)
        sc["verifier_present"] = float(85 <= t % 250 < 150)
        sc["collector_present"] = float(200 <= t % 250 < 225)
        sc["thumbs_up"] = float(t % 250 in (149, 224))
        phase = t % 12
        sc["holding"] = float(phase in (2, 3, 4, 8, 9, 10))
        sc["gripper_free"] = 1.0 - sc["holding"]
        sc["piece_in_gripper"] = float(phase in (2, 3, 4))
        sc["assembled_in_gripper"] = float(phase in (8, 9, 10))
        sc["piece_in_assembly_area"] = float(5 <= phase <= 7)
        sc["assembled"] = float(phase == 7)
        sc["pieces_in_storage"] = float(t // 12 % 6)
        sc["in_storage"] = float(sc["pieces_in_storage"] > 0)
        sc["gripper_speed"] = 0.05 * ((t * 7) % 4) / 3
        sc["focus_distance"] = 0.05 + 0.4 * ((t * 5) % 9) / 8
        sc["focus_angle"] = -1.0 + 2.0 * ((t * 3) % 7) / 6
        sc["motor_effort"] = 0.1 + 0.3 * sc["holding"]
        obj = PerceivedObject(track_id=3, cls="green_brick", position=[0.6, 0.01 * (t % 5), 0.8],
                              size=[0.05, 0.05, 0.05], distance={"right": sc["focus_distance"]},
                              angle={"right": sc["focus_angle"]}, pixels=300)
        out.append(Percept(tick=t, stamp=float(t), scalars=sc, objects=[obj], humans=[], focus=3))
    return out


def synthetic_memory(n_goals: int, seed: int = 0) -> dict:
    """A motive-ltm memory: n goals, 10% hang off a drive, the rest are sub-goals of earlier
    goals (chains with branching), each with a predicate and a context over the scalars."""
    rng = random.Random(seed)
    names = [k for k in BASE if k != "operating_time"]
    goals, edges = [], []
    for i in range(n_goals):
        a, b = rng.sample(names, 2)
        goals.append({
            "id": f"S{i}", "name": f"synthetic_{i}",
            "predicate": f"{a} > {rng.uniform(0.2, 0.8):.3f}",
            "contexts": [{"expr": f"{b} < {rng.uniform(0.5, 4.0):.3f}", "reason": f"{b} too high"}],
        })
        if i % 10 == 0:
            edges.append({"src": rng.choice(DRIVES), "dst": f"S{i}", "src_kind": "drive",
                          "weight": round(rng.uniform(0.5, 1.0), 3)})
        else:
            parent = i - 1 - rng.randrange(min(i % 10, 3))
            edges.append({"src": f"S{parent}", "dst": f"S{i}", "src_kind": "goal"})
    return {"format": "motive-ltm", "version": 1,
            "drives": [{"name": d, "kind": "cognitive" if d in ("novelty", "effectance")
                        else "operational"} for d in DRIVES],
            "goals": goals, "edges": edges}


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def bench_inprocess(graph_file: Path, sets: dict, seq: list[Percept], warm: int) -> list[float]:
    from services.motivation.config import MotivationConfig
    from services.motivation.core import Motivation
    from services.motivation.spec import load_drives
    from services.motivation.store import load_memory_file

    cfg = msgspec.convert(sets, MotivationConfig)
    m = Motivation(cfg, load_drives(OP_DRIVES), load_memory_file(graph_file))
    out = []
    for i, p in enumerate(seq):
        t0 = time.perf_counter()
        res = m.step(p)
        encode(res.state)  # the service encodes the state too
        dt = time.perf_counter() - t0
        if i >= warm:
            out.append(dt)
    return out


# The bus floor: a process that does what the service does around a step (an inbox read by
# its main thread, one state published per percept) but computes nothing.
ECHO = """
import sys, threading
from motive import keys as K
from motive.bus import Bus
from motive.messages import MotivationState
from motive.service import bus_from_env
with Bus(bus_from_env(), "motivation") as bus:
    pub = bus.publisher(K.MOTIVATION_STATE)
    box = bus.inbox(K.PERCEPT, 1000)
    bus.declare_health()
    while True:
        r = box.get(timeout=1.0)
        if r is not None:
            pub.put(MotivationState(tick=r.msg.tick, drives=[], goals=[], selected_goal="",
                                    selected_drive="", reason="echo"))
"""


def bench_bus(stack, graph_file: Path | None, sets: list[str], seq: list[Percept], warm: int,
              name: str) -> tuple[list[float], int]:
    if graph_file is None:
        stack.start(name, [sys.executable, "-c", ECHO])
    else:
        args = ["--set", "graph=file", "--set", f"graph_file={graph_file}"]
        for s in sets:
            args += ["--set", s]
        stack.start_service("motivation", *args, name=name)
    stack.wait_alive(["motivation"], timeout=120)
    got: dict[int, float] = {}
    cond = threading.Condition()
    size = [0]

    with stack.bus("bench") as bus:
        def on_state(r) -> None:
            with cond:
                got[r.msg.tick] = time.perf_counter()
                cond.notify_all()

        bus.subscribe(K.MOTIVATION_STATE, on_state)
        pub = bus.publisher(K.PERCEPT)
        deadline = time.monotonic() + 60
        while not pub.matching():
            if time.monotonic() > deadline:
                raise TimeoutError("the motivation did not subscribe")
            time.sleep(0.05)
        time.sleep(0.5)
        lat = []
        for i, p in enumerate(seq):
            t0 = time.perf_counter()
            pub.put(p)
            with cond:
                if not cond.wait_for(lambda p=p: p.tick in got, timeout=30):
                    raise TimeoutError(f"no state for tick {p.tick}")
            if i >= warm:
                lat.append(got[p.tick] - t0)
        size[0] = len(encode(p))
    stack.stop(name)
    return lat, size[0]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples")
    args = ap.parse_args()
    q = 0.3 if args.quick else 1.0
    work = Path(tempfile.mkdtemp(prefix="bench_motivation_"))
    cases = []
    cases.append(("Fig. 8", 11, OP_LTM, {}, int(600 * q)))
    for n, samples in ((1000, 300), (10000, 120)):
        f = work / f"synthetic_{n}.yaml"
        f.write_text(yaml.safe_dump(synthetic_memory(n), sort_keys=False))
        # learning off: random synthetic goals would keep learning edges every step
        cases.append((f"synthetic {n}", n, f,
                      {"learning": {"subgoals": False, "goals": False}}, int(samples * q)))
    warm = 10
    rows = []
    print(f"motivation decision latency; {os.cpu_count()} CPUs; samples after {warm} warm-up steps",
          flush=True)
    with running_stack(work / "stack") as stack:
        seq = percepts(int(600 * q) + warm)
        floor, _ = bench_bus(stack, None, [], seq, warm, name="echo")
        print(f"  {'bus floor (echo)':<16} {'':>40} | over the bus p50 {pct(floor, .5) * 1e3:7.3f} ms"
              f" p99 {pct(floor, .99) * 1e3:7.3f} ms  ({len(floor)} samples)", flush=True)
        for label, n, f, sets, samples in cases:
            seq = percepts(samples + warm)
            inproc = bench_inprocess(f, sets, seq, warm)
            flat = []
            if sets.get("learning"):
                flat = ["learning.subgoals=false", "learning.goals=false"]
            bus, _ = bench_bus(stack, f, flat, seq, warm, name=f"motivation_{n}")
            rows.append((label, n, inproc, bus))
            print(f"  {label:<16} in-process p50 {pct(inproc, .5) * 1e3:7.3f} ms p99 "
                  f"{pct(inproc, .99) * 1e3:7.3f} ms | over the bus p50 {pct(bus, .5) * 1e3:7.3f} ms"
                  f" p99 {pct(bus, .99) * 1e3:7.3f} ms  ({len(bus)} samples)", flush=True)
    print()
    print("| graph | goals | in-process p50 | in-process p99 | bus p50 | bus p99 | bus mean |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    print(f"| bus floor (echo, no work) | - | - | - | {pct(floor, .5) * 1e3:.3f} ms | "
          f"{pct(floor, .99) * 1e3:.3f} ms | {statistics.mean(floor) * 1e3:.3f} ms |")
    for label, n, a, b in rows:
        print(f"| {label} | {n} | {pct(a, .5) * 1e3:.3f} ms | {pct(a, .99) * 1e3:.3f} ms | "
              f"{pct(b, .5) * 1e3:.3f} ms | {pct(b, .99) * 1e3:.3f} ms | "
              f"{statistics.mean(b) * 1e3:.3f} ms |")
    p1k, p10k = pct(rows[1][3], .5), pct(rows[2][3], .5)
    print(f"\ngrowth 1,000 -> 10,000 goals (bus p50): x{p10k / p1k:.1f} for x10 goals")
    fig8_ok = pct(rows[0][3], .99) <= 2e-3
    print(f"Fig. 8 p99 <= 2 ms: {'yes' if fig8_ok else 'NO'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
