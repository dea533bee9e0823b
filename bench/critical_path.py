"""Where a lockstep tick's wall time goes, from a run's MCAP (the recorder's receive times).

    python bench/critical_path.py runs/operational-1/run.mcap [--from-tick 25]

Per tick k -> k+1, the median and mean of each leg of the chain: the policies' ack of k, the
first and last joint sample of k+1 (the physics between), the head and ceiling frames, the
clock, the percept, the motivation state and the next ack. Receive times are the recorder's,
so each leg includes the bus latency to the recorder.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from motive.recorder.ticks import wire_messages

# leg name -> key (relative to <ns>/<robot>/); the first sample of a tick counts
KEYS = {
    "clock": "clock",
    "head": "sensors/camera/head/image",
    "ceiling": "sensors/camera/ceiling/image",
    "percept": "percept",
    "state": "motivation/state",
    "ack": "clock/ack/policies",
    "joints": "sensors/joints",
}
NAMES = {key: name for name, key in KEYS.items()}


def tick_times(path: Path) -> dict[int, dict[str, float]]:
    """For each tick, the first receive time (s) of each key, and of the tick's last joint sample."""
    out: dict[int, dict[str, float]] = {}
    for key, log_time, data in wire_messages(path):
        name = NAMES.get(key)
        tick = data.get("tick") if name is not None and isinstance(data, dict) else None
        if tick is None:
            continue
        t = log_time / 1e9
        row = out.setdefault(int(tick), {})
        row.setdefault(name, t)
        if name == "joints":
            row["joints_last"] = t
    return out


def legs(times: dict[int, dict[str, float]], from_tick: int) -> dict[str, list[float]]:
    order = [("ack -> first joint sample", "ack", "joints", True),
             ("the tick's physics (joint samples)", "joints", "joints_last", False),
             ("last joint sample -> head frame", "joints_last", "head", False),
             ("head frame -> ceiling frame", "head", "ceiling", False),
             ("ceiling frame -> clock", "ceiling", "clock", False),
             ("clock -> percept", "clock", "percept", False),
             ("percept -> motivation state", "percept", "state", False),
             ("motivation state -> ack", "state", "ack", False),
             ("tick period", "clock", "clock", True)]
    out: dict[str, list[float]] = {name: [] for name, *_ in order}
    for k in sorted(times):
        if k < from_tick or k + 1 not in times:
            continue
        a, b = times[k], times[k + 1]
        for name, start, end, from_previous in order:
            t0 = (a if from_previous else b).get(start)
            t1 = b.get(end)
            if t0 is not None and t1 is not None:
                out[name].append(t1 - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mcap", type=Path)
    ap.add_argument("--from-tick", type=int, default=25)
    args = ap.parse_args()
    result = legs(tick_times(args.mcap), args.from_tick)
    for name, values in result.items():
        if values:
            ms = [1000 * v for v in values]
            print(f"{name:38s} median {statistics.median(ms):7.1f} ms  mean {statistics.mean(ms):7.1f} ms"
                  f"  ({len(ms)} ticks)")


if __name__ == "__main__":
    main()
