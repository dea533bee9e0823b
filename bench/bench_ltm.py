"""LTM latency over Zenoh as the episode log grows: graph read, acknowledged write, episodes.

    python bench/bench_ltm.py [--samples 300] [--levels 10,1000,100000]

Starts a router and the LTM service (seeded with experiments/operational/ltm.yaml, a fresh
database in a temporary folder), then for each episode count: fills the log to that count
(realistic episodes: the 24 percept scalars of contract section 4), and measures, from a
client process over Zenoh,

- ``graph``: ``ltm/graph`` (11 goals, 8 policies, 13 edges + what the bench adds),
- ``write``: an acknowledged ``ltm/write`` (RecordContext: one transaction, synchronous=FULL),
- ``episodes``: an acknowledged ``ltm/episodes`` batch of 50 episodes (synchronous=NORMAL),
- ``ep read``: ``ltm/episodes/read`` of the newest 100 episodes,
- ``graph local``: the same graph read on the store in this process (no Zenoh), for reference;
- a reference line: the cost of one write + fsync of 4 KiB on the same disk.

Prints p50/p99 in ms side by side, one row per episode count.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from motive import keys as K  # noqa: E402
from motive.ltm_client import LtmClient, new_request_id  # noqa: E402
from motive.messages.ltm import Episode, LtmEpisodeBatch  # noqa: E402
from motive.testing import REPO, running_stack  # noqa: E402
from services.ltm.store import LtmStore  # noqa: E402

SCALARS = (
    "light", "operating_time", "motor_effort", "human_present", "verifier_present",
    "collector_present", "thumbs_up", "holding", "gripper_free", "piece_in_gripper",
    "assembled_in_gripper", "assembled", "in_storage", "pieces_in_storage",
    "piece_in_assembly_area", "pieces_in_basket", "basket_present", "bricks_on_table",
    "button_present", "gripper_speed", "focus_distance", "focus_angle", "range",
    "object_between_pads",
)


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))] * 1000.0


def timed(fn, n: int) -> list[float]:  # noqa: ANN001
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def fsync_times(folder: Path, n: int) -> list[float]:
    """What one durable commit costs at least: write 4 KiB and fsync it."""
    out = []
    with tempfile.NamedTemporaryFile(dir=folder) as fh:
        for _ in range(n):
            t0 = time.perf_counter()
            fh.write(b"x" * 4096)
            fh.flush()
            os.fsync(fh.fileno())
            out.append(time.perf_counter() - t0)
    return out


def episodes(rng: random.Random, start: int, n: int) -> list[Episode]:
    return [
        Episode(
            tick=t, stamp=float(t), percept_digest=f"{rng.getrandbits(64):016x}",
            scalars={k: rng.random() for k in SCALARS}, goal=f"G{1 + t % 11}", drive="task",
            policy="grasp_object", result="running", rewards={"task": rng.random()},
        )
        for t in range(start, start + n)
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--levels", default="10,1000,100000")
    args = ap.parse_args()
    levels = [int(x) for x in args.levels.split(",")]
    rng = random.Random(1)
    seed = REPO / "experiments" / "operational" / "ltm.yaml"
    rows = []
    with tempfile.TemporaryDirectory() as tmp, running_stack(Path(tmp) / "stack") as stack:
        db = Path(tmp) / "bench.sqlite"
        stack.start_service("ltm", "--set", f"db_path={db}", "--set", f"seed={seed}", "--set", "log_stats_s=0")
        stack.wait_alive(["ltm"])
        local = LtmStore(db)  # a second reader on the same WAL database
        with stack.bus("bench") as bus:
            ltm = LtmClient(bus, retries=1, timeout=30)
            have = 0
            for level in levels:
                while have < level:  # fill the log over Zenoh, 10,000 per batch
                    n = min(10_000, level - have)
                    bus.query(K.LTM_EPISODES, LtmEpisodeBatch(episodes=episodes(rng, have, n)), timeout=60)
                    have += n
                for _ in range(20):  # warm up
                    ltm.get_graph()
                graph = timed(ltm.get_graph, args.samples)
                write = timed(
                    lambda: ltm.record_context("G8", "grasp_object", {"bricks_on_table": rng.randrange(4)},
                                               success=True),
                    args.samples,
                )
                batch_s = []
                for _ in range(max(10, args.samples // 10)):
                    batch = LtmEpisodeBatch(episodes=episodes(rng, have, 50), request_id=new_request_id("bench"))
                    t0 = time.perf_counter()
                    bus.query(K.LTM_EPISODES, batch, timeout=30)
                    batch_s.append(time.perf_counter() - t0)
                    have += 50
                ep_read = timed(lambda: ltm.episodes(limit=100, last=True), max(20, args.samples // 5))
                graph_local = timed(local.graph, args.samples)
                rows.append((level, graph, write, batch_s, ep_read, graph_local, local.db_bytes()))
        local.close()
        assert stack.stop("ltm") == 0

    cols = ("graph", "write", "episodes x50", "ep read 100", "graph local")
    print(f"LTM over Zenoh, p50 / p99 in ms ({args.samples} samples per cell; 2 shared cores)")
    print(f"{'episodes':>9} " + " ".join(f"{c:>17}" for c in cols) + f" {'db MB':>7}")
    for level, *series, size in rows:
        cells = " ".join(f"{pct(s, 0.5):7.2f} / {pct(s, 0.99):7.2f}" for s in series)
        print(f"{level:>9} {cells} {size / 1e6:7.1f}")
    fs = fsync_times(Path(tempfile.gettempdir()), 100)
    print(f"reference: write+fsync of 4 KiB on this disk {pct(fs, 0.5):.2f} / {pct(fs, 0.99):.2f} ms")
    g0, g1 = statistics.median(rows[0][1]), statistics.median(rows[-1][1])
    w0, w1 = statistics.median(rows[0][2]), statistics.median(rows[-1][2])
    print(f"median growth from {rows[0][0]} to {rows[-1][0]} episodes: graph x{g1 / g0:.2f}, write x{w1 / w0:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
