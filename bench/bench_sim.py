"""sim_baxter benchmark: real-time factor with both cameras at contract rates, cost of a
rendered frame (before the RTF work, fast, full), physics cost, where a tick's time goes.

    python bench/bench_sim.py [--blocks 5] [--ticks 4] [--scenario operational]

Runs the simulator in-process (services/sim_baxter/sim.py, no bus) exactly as the service
does per tick: 10 sensor periods of physics_hz / 10 physics steps with proprioception encoded, the
scenario logic, both cameras rendered and encoded, ground truth encoded. Figures of the
variants (``before``: 240 Hz physics, 50 solver iterations, the floor drawn in the ceiling frame; ``drawn``:
``fast`` with the table and the wall drawn instead of filled in (session 3's defaults); ``unmerged``: ``fast``
with the URDF's fixed links not merged (session 4's robot); ``fast`` and ``full``: the defaults in each
render mode; ``fast60``: ``fast`` at the operational run's 60 Hz) are measured side by side in one run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from motive.messages import JointCommand, encode  # noqa: E402
from services.sim_baxter.config import SimConfig  # noqa: E402
from services.sim_baxter.scenario import load_scenario, scenario_path  # noqa: E402
from services.sim_baxter.sim import Sim  # noqa: E402
from services.sim_baxter.world import FLOOR_RGBA  # noqa: E402

CLOCK = time.process_time  # CPU seconds of this process: the sim's own cost, robust to other load


def run_ticks(sim: Sim, ticks: int) -> dict[str, float]:
    """CPU seconds per tick split into physics, proprio, render, logic; plus wall per tick."""
    parts = {"physics": 0.0, "proprio": 0.0, "render": 0.0, "logic+truth": 0.0}
    w0, c0 = time.perf_counter(), CLOCK()
    for _ in range(ticks):
        sim.tick += 1
        for _ in range(sim.samples_per_tick):
            t0 = CLOCK()
            sim.sample()
            t1 = CLOCK()
            for _kind, msg, _ in sim.proprio(sim.tick):
                encode(msg)
            parts["physics"] += t1 - t0
            parts["proprio"] += CLOCK() - t1
        t0 = CLOCK()
        sim.end_tick()
        encode(sim.truth(sim.tick))
        t1 = CLOCK()
        for info, img in sim.render(sim.tick):
            encode(info), encode(img)
        parts["render"] += CLOCK() - t1
        parts["logic+truth"] += t1 - t0
    out = {k: v / ticks for k, v in parts.items()}
    out["tick"] = (CLOCK() - c0) / ticks
    out["wall"] = (time.perf_counter() - w0) / ticks
    return out


def frame_costs(sim: Sim, n: int) -> dict[str, float]:
    """CPU ms per rendered frame of each camera (median of n)."""
    sim.place_cameras()
    amb, dif = sim.light.coefficients()
    out = {}
    for name in sim.cams:
        ts = []
        for _ in range(n):
            t0 = CLOCK()
            sim.render_frame(name, amb, dif)
            ts.append(CLOCK() - t0)
        out[name] = statistics.median(ts) * 1000
    return out


def physics_cost(sim: Sim, seconds: float) -> float:
    """CPU ms per second of robot time (physics steps with joint control only)."""
    steps = int(seconds * sim.cfg.physics_hz)
    t0 = CLOCK()
    for _ in range(steps):
        sim._physics_step()
    return (CLOCK() - t0) / seconds * 1000


def moving_physics_cost(sim: Sim, ticks: int = 2) -> float:
    """CPU ms per robot second with the right arm moving (0.3 rad back and forth, half speed)."""
    names = sim.robot.limb_joints["right"]
    home = sim.robot.positions(names)
    t0 = CLOCK()
    for k in range(ticks):
        values = [q + (0.3 if k % 2 == 0 else -0.3) for q in home]
        sim.joint_command(JointCommand(tick=sim.tick, limb="right", mode="position", names=names,
                                       values=values, speed=0.5), "right")
        for _ in range(sim.samples_per_tick):
            sim.sample()
    sim.joint_command(JointCommand(tick=sim.tick, limb="right", mode="position", names=names, values=home,
                                   speed=1.0), "right")
    return (CLOCK() - t0) / (ticks * sim.cfg.tick_period) * 1000


def frame_split(sim: Sim, n: int) -> dict[str, dict[str, float]]:
    """Where a frame's CPU time goes (``fast`` world): per camera, the frame as rendered, with the
    collision floor drawn as well (session 2's world: TinyRenderer draws a body without a visual
    shape as its collision box), and without each big body (what drawing it costs)."""
    import pybullet as p

    c, w = sim.cid, sim.world
    bodies = {"table": w.table, "wall": w.wall, "robot": sim.robot.body}
    out: dict[str, dict[str, float]] = {}
    for cam in sim.cams:
        r = out.setdefault(cam, {})
        r["as rendered"] = frame_costs(sim, n)[cam]
        p.changeVisualShape(w.floor, -1, rgbaColor=[0.45, 0.45, 0.47, 1], physicsClientId=c)
        r["+ collision floor drawn"] = frame_costs(sim, n)[cam] - r["as rendered"]
        p.changeVisualShape(w.floor, -1, rgbaColor=[0, 0, 0, 0], physicsClientId=c)
        unseen = sim.unseen
        sim.unseen = {k: ((w.floor_visual, FLOOR_RGBA),) for k in sim.cams}  # render_frame hides it
        r["- floor look"] = frame_costs(sim, n)[cam] - r["as rendered"]
        sim.unseen = unseen
        for label, body in bodies.items():
            data = [(v[1], v[7]) for v in p.getVisualShapeData(body, physicsClientId=c)]
            for link, _ in data:
                p.changeVisualShape(body, link, rgbaColor=[0, 0, 0, 0], physicsClientId=c)
            r[f"- {label}"] = frame_costs(sim, n)[cam] - r["as rendered"]
            for link, rgba in data:
                p.changeVisualShape(body, link, rgbaColor=rgba, physicsClientId=c)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=5, help="interleaved measurement blocks per mode")
    ap.add_argument("--ticks", type=int, default=4, help="ticks per block")
    ap.add_argument("--frames", type=int, default=5, help="frames per camera per block")
    ap.add_argument("--scenario", default="operational")
    args = ap.parse_args()
    sc = load_scenario(scenario_path(args.scenario))
    print(f"# bench_sim: scenario {sc.name}, 320x240 cameras, {args.blocks} interleaved blocks per mode "
          f"({args.ticks} ticks, {args.frames} frames each); CPU ms of this process (wall for the RTF); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    variants = {  # label -> config; "before": the simulator's settings before the RTF work
        "before": SimConfig(scenario=args.scenario, render="fast", physics_hz=240, solver_iterations=50,
                            cull_unseen=False, fill_backdrops=False),
        # session 3's defaults: the table and the wall drawn (not filled in as backdrops)
        "drawn": SimConfig(scenario=args.scenario, render="fast", fill_backdrops=False),
        # session 4's robot: the URDF's 56 links, fixed ones not merged
        "unmerged": SimConfig(scenario=args.scenario, render="fast", merge_fixed_links=False),
        "fast": SimConfig(scenario=args.scenario, render="fast"),
        "fast60": SimConfig(scenario=args.scenario, render="fast", physics_hz=60),  # the operational run's
        "full": SimConfig(scenario=args.scenario, render="full"),
    }
    sims, load = {}, {}
    for label, cfg in variants.items():
        t0 = time.perf_counter()
        sims[label] = Sim(cfg, sc)
        load[label] = time.perf_counter() - t0
    for label, cfg in variants.items():
        print(f"#   {label}: render {cfg.render}, physics {cfg.physics_hz} Hz, {cfg.solver_iterations} solver "
              f"iterations, cull_unseen {cfg.cull_unseen}, fill_backdrops {cfg.fill_backdrops}, "
              f"merge_fixed_links {cfg.merge_fixed_links}")
    res: dict[str, dict[str, list[float]]] = {m: {} for m in sims}
    for _ in range(args.blocks):
        for render, sim in sims.items():
            r = res[render]
            for cam, ms in frame_costs(sim, args.frames).items():
                r.setdefault(f"frame {cam} (ms)", []).append(ms)
            r.setdefault("physics per robot s (ms)", []).append(physics_cost(sim, 0.5))
            r.setdefault("physics per robot s, arm moving (ms)", []).append(moving_physics_cost(sim))
            for k, v in run_ticks(sim, args.ticks).items():
                r.setdefault(f"per tick: {k} (ms)", []).append(v * 1000)
    med = {m: {k: statistics.median(v) for k, v in r.items()} for m, r in res.items()}
    labels = list(sims)
    print(f"{'':40s}" + "".join(f"{n:>10s}" for n in labels) + f"{'fast/before':>12s}{'fast/drawn':>12s}"
          f"{'fast/unmerged':>14s}")
    print(f"{'world build + URDF load (s, wall)':40s}" + "".join(f"{load[n]:10.2f}" for n in labels))
    for k in med["fast"]:
        b, f, d, u = med["before"][k], med["fast"][k], med["drawn"][k], med["unmerged"][k]
        print(f"{k:40s}" + "".join(f"{med[n][k]:10.1f}" for n in labels) + f"{f / b if b else 0:12.2f}"
              f"{f / d if d else 0:12.2f}{f / u if u else 0:14.2f}")
    period = SimConfig().tick_period
    for label, key in (("real-time factor, CPU", "per tick: tick (ms)"), ("real-time factor, wall", "per tick: wall (ms)")):
        print(f"{label:40s}" + "".join(f"{period * 1000 / med[n][key]:10.2f}" for n in labels))
    print("where a frame's CPU goes (fast with the backdrops drawn; ms, median of 3 blocks; + drawn / - left out)")
    splits = [frame_split(sims["drawn"], args.frames) for _ in range(3)]
    for cam in splits[0]:
        print(f"  {cam}: " + ", ".join(f"{k} {statistics.median(s[cam][k] for s in splits):+.1f}"
                                       if k != "as rendered" else f"{k} {statistics.median(s[cam][k] for s in splits):.1f}"
                                       for k in splits[0][cam]))
    for sim in sims.values():
        sim.close()


if __name__ == "__main__":
    main()
