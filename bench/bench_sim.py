"""sim_baxter benchmark: real-time factor with both cameras at contract rates, cost of a
rendered frame (fast vs full), physics cost, where a tick's time goes.

    python bench/bench_sim.py [--ticks 20] [--scenario operational]

Runs the simulator in-process (services/sim_baxter/sim.py, no bus) exactly as the service
does per tick: 10 sensor periods of 24 physics steps with proprioception encoded, the
scenario logic, both cameras rendered and encoded, ground truth encoded. Figures of the
two render modes are measured side by side in one run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from motive.messages import encode  # noqa: E402
from services.sim_baxter.config import SimConfig  # noqa: E402
from services.sim_baxter.scenario import load_scenario, scenario_path  # noqa: E402
from services.sim_baxter.sim import Sim  # noqa: E402


def run_ticks(sim: Sim, ticks: int) -> dict[str, float]:
    """Wall seconds per tick split into physics, proprio, render, rest."""
    parts = {"physics": 0.0, "proprio": 0.0, "render": 0.0, "logic+truth": 0.0}
    t_start = time.perf_counter()
    for _ in range(ticks):
        sim.tick += 1
        for _ in range(sim.samples_per_tick):
            t0 = time.perf_counter()
            sim.sample()
            t1 = time.perf_counter()
            for _kind, msg, _ in sim.proprio(sim.tick):
                encode(msg)
            parts["physics"] += t1 - t0
            parts["proprio"] += time.perf_counter() - t1
        t0 = time.perf_counter()
        sim.end_tick()
        truth = encode(sim.truth(sim.tick))
        t1 = time.perf_counter()
        for info, img in sim.render(sim.tick):
            encode(info), encode(img)
        parts["render"] += time.perf_counter() - t1
        parts["logic+truth"] += t1 - t0
        del truth
    total = time.perf_counter() - t_start
    out = {k: v / ticks for k, v in parts.items()}
    out["tick"] = total / ticks
    return out


def frame_costs(sim: Sim, n: int) -> dict[str, float]:
    """Median ms per rendered frame of each camera."""
    sim.place_cameras()
    amb, dif = sim.light.coefficients()
    out = {}
    for name, cam in sim.cams.items():
        ts = []
        for _ in range(n):
            t0 = time.perf_counter()
            cam.render(sim.cid, amb, dif)
            ts.append(time.perf_counter() - t0)
        out[name] = statistics.median(ts) * 1000
    return out


def physics_cost(sim: Sim, seconds: float) -> float:
    """ms of wall time per second of robot time (physics steps with joint control only)."""
    steps = int(seconds * sim.cfg.physics_hz)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim._physics_step()
    return (time.perf_counter() - t0) / seconds * 1000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--scenario", default="operational")
    args = ap.parse_args()
    sc = load_scenario(scenario_path(args.scenario))
    print(f"# bench_sim: scenario {sc.name}, {args.ticks} ticks per mode, 320x240 cameras, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rows = {}
    for render in ("fast", "full"):
        t0 = time.perf_counter()
        sim = Sim(SimConfig(scenario=args.scenario, render=render), sc)
        load = time.perf_counter() - t0
        frames = frame_costs(sim, args.frames)
        phys = physics_cost(sim, 2.0)
        ticks = run_ticks(sim, args.ticks)
        rows[render] = (load, frames, phys, ticks)
        sim.close()
    print(f"{'':34s}{'fast':>10s}{'full':>10s}")
    f, u = rows["fast"], rows["full"]
    print(f"{'world build + URDF load (s)':34s}{f[0]:10.2f}{u[0]:10.2f}")
    for cam in ("ceiling", "head"):
        print(f"{'frame ' + cam + ' (ms, median)':34s}{f[1][cam]:10.1f}{u[1][cam]:10.1f}")
    print(f"{'physics per robot s (ms)':34s}{f[2]:10.1f}{u[2]:10.1f}")
    for k in ("physics", "proprio", "render", "logic+truth", "tick"):
        print(f"{'per tick: ' + k + ' (ms)':34s}{f[3][k] * 1000:10.1f}{u[3][k] * 1000:10.1f}")
    period = SimConfig().tick_period
    print(f"{'real-time factor (lockstep)':34s}{period / f[3]['tick']:10.2f}{period / u[3]['tick']:10.2f}")


if __name__ == "__main__":
    main()
