"""Policies benchmark: skill durations (ticks and wall) on the live sim, and the executive's
step latency (in-process and per tick over the bus), measured side by side in one run.

    python bench/bench_policies.py [--seeds 5]

Starts a router, sim_baxter and perception per scene (bootstrap: grasp, push;
operational: put, press, and the assembly cycle green -> assembly area, orange -> on the
green, assembled piece -> storage as three put_object_in with grasp), runs each skill from the test process as ``policies`` (the same
RobotIO + Executive the service runs), and prints a table.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motive.testing import running_stack  # noqa: E402
from services.policies.executive import Executive, ExecutiveConfig  # noqa: E402
from services.policies.kinematics import ArmKinematics  # noqa: E402
from tests.policies.kinworld import KinWorld, Obj  # noqa: E402
from tests.policies.simrun import SimRunner, start_world  # noqa: E402

SKILLS = {
    "bootstrap": [("grasp_object", {"object": "green_brick"}),
                  ("push_object", {"object": "orange_brick", "direction": [0, -1], "distance": 0.10})],
    "operational": [("put_object_in", {"object": "green_brick", "place": "assembly_area"}),
                    ("press_object", {"object": "button"})],
}

# one assembly cycle of the operational run, as the Table 2 skills run it (no motivation)
CYCLE = [("put_object_in", {"object": "green_brick", "place": "assembly_area"}),
         ("put_object_in", {"object": "orange_brick", "place": "green_brick"}),
         ("put_object_in", {"object": "assembled_piece", "place": "storage_area"})]


class Session2IK(ArmKinematics):
    """The IK as it was before session 3 (each joint set by its own resetJointState, the
    Jacobian's joint vector read back joint by joint): the same solutions, side by side."""

    def _set(self, q: np.ndarray) -> None:
        import pybullet as pb

        for i, v in zip(self._jidx, q, strict=True):
            pb.resetJointState(self._body, i, float(v), physicsClientId=self._cid)

    def _joint_vector(self) -> list[float]:
        import pybullet as pb

        return [pb.getJointState(self._body, j, physicsClientId=self._cid)[0] for j in self._movable]


def ik_side_by_side(n: int = 60, blocks: int = 5) -> tuple[dict[str, list[float]], bool]:
    """CPU ms per IK solve, now, session 3's (the whole robot's model) and session 2's, interleaved
    blocks on the same targets; and whether all give the same joint angles (bit for bit)."""
    kins = {"IK": ArmKinematics("right"), "IK, whole robot model (session 3)": ArmKinematics("right", chain_only=False),
            "IK, session 2's code": Session2IK("right", chain_only=False)}
    rng = np.random.default_rng(0)
    targets = [(rng.uniform(0.45, 0.8), rng.uniform(-0.5, 0.1), rng.uniform(-0.17, 0.1)) for _ in range(n)]
    out: dict[str, list[float]] = {k: [] for k in kins}
    sols: dict[str, list] = {k: [] for k in kins}
    for _ in range(blocks):
        for name, kin in kins.items():
            for t in targets:
                t0 = time.process_time()
                try:
                    q = kin.ik(t, seed=kin.ready).q.tolist()
                except ValueError:
                    q = None
                out[name].append((time.process_time() - t0) * 1000)
                sols[name].append(q)
    for kin in kins.values():
        kin.close()
    first, *others = sols.values()
    return out, all(o == first for o in others)


def pct(xs: list[float], p: float) -> float:
    return float(np.percentile(xs, p)) if xs else float("nan")


def in_process(kin: ArmKinematics, n: int = 60) -> dict[str, list[float]]:
    """Executive.step on the kinematic world: exploration (25 candidates) and a skill tick; IK."""
    out: dict[str, list[float]] = {"ik": [], "explore step": [], "skill step": []}
    rng = np.random.default_rng(0)
    for _ in range(n):
        p = (rng.uniform(0.55, 0.8), rng.uniform(-0.45, 0.05), rng.uniform(-0.15, 0.0))
        t0 = time.perf_counter()
        try:
            kin.ik(p, seed=kin.ready)
        except ValueError:
            pass
        out["ik"].append((time.perf_counter() - t0) * 1000)
    ex = Executive(ExecutiveConfig(exploration_goals=["G1"]), kin, None, None)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    obs = w.observe()
    for _ in range(n):
        o = ex.step(obs, "G1")
        out["explore step"].append(o.step_ms)
        obs = w.advance(o.action)
    for _ in range(n // 10):
        w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
        ex = Executive(ExecutiveConfig(), kin, None, None)
        obs = w.observe()
        ex.start_skill("t", "grasp_object", "grasp_object", {"object": "green_brick"}, obs)
        for _ in range(20):
            o = ex.step(obs, "t")
            out["skill step"].append(o.step_ms)
            obs = w.advance(o.action)
            if o.statuses and o.statuses[-1].result != "running":
                break
    return out


def phase_ticks(statuses) -> dict[str, int]:
    """Ticks per phase of one skill run (the phase each tick's status reports)."""
    out: dict[str, int] = {}
    for st in statuses:
        if st.policy and st.result in ("running", "success", "failure"):
            out[st.phase] = out.get(st.phase, 0) + 1
    return out


def on_sim(seeds: int) -> tuple[dict[str, dict[str, list[float]]], list[float], list[float]]:
    res: dict[str, dict[str, list[float]]] = {}
    step_ms: list[float] = []
    tick_wall: list[float] = []
    for scene, skills in SKILLS.items():
        with tempfile.TemporaryDirectory() as d, running_stack(Path(d)) as st:
            start_world(st, scene)
            with st.bus("policies") as bus:
                r = SimRunner(bus)
                time.sleep(0.3)
                r.next_tick()
                for name, params in skills:
                    rr = res.setdefault(name, {"ticks": [], "wall": [], "ok": [], "phases": []})
                    for seed in range(seeds):
                        r.reset(seed)
                        ep = r.skill(name, dict(params), max_ticks=50)
                        rr["ticks"].append(ep.ticks)
                        rr["wall"].append(ep.wall)
                        rr["ok"].append(1.0 if ep.result == "success" else 0.0)
                        rr["phases"].append(phase_ticks(ep.statuses))
                        step_ms += ep.step_ms
                        tick_wall.append(ep.wall / max(1, ep.ticks + 1))
                if scene == "operational":
                    cyc = res.setdefault("assembly cycle", {"ticks": [], "wall": [], "ok": [], "phases": []})
                    for seed in range(seeds):
                        r.reset(seed)
                        ticks, wall, ok = 0, 0.0, True
                        for name, params in CYCLE:
                            ep = r.skill(name, dict(params), max_ticks=50)
                            ticks, wall = ticks + ep.ticks, wall + ep.wall
                            if ep.result != "success":
                                ok = False
                                break
                        cyc["ticks"].append(ticks)
                        cyc["wall"].append(wall)
                        cyc["ok"].append(1.0 if ok else 0.0)
                r.kin.close()
    return res, step_ms, tick_wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--in-process-only", action="store_true", help="skip the skills on the live sim")
    args = ap.parse_args()
    ik, same = ik_side_by_side()
    print("IK side by side, CPU ms per solve (60 targets x 5 interleaved blocks)   p50     p90   mean")
    for k, v in ik.items():
        print(f"  {k:<66} {pct(v, 50):7.2f} {pct(v, 90):7.2f} {statistics.mean(v):6.2f}")
    print(f"  same joint angles: {same}")
    kin = ArmKinematics("right")
    ip = in_process(kin)
    print("in-process (ms)            p50     p90     p99")
    for k, v in ip.items():
        print(f"  {k:<22} {pct(v, 50):7.2f} {pct(v, 90):7.2f} {pct(v, 99):7.2f}")
    if args.in_process_only:
        kin.close()
        return
    res, step_ms, tick_wall = on_sim(args.seeds)
    print(f"\nskills on the sim ({args.seeds} seeds each; 1 tick = 1 s robot time)")
    print("  skill            success  ticks med [min-max]   wall s med  wall s/tick")
    for name, rr in res.items():
        t = rr["ticks"]
        print(f"  {name:<16} {statistics.mean(rr['ok']):6.2f}   {statistics.median(t):5.1f} [{min(t)}-{max(t)}]"
              f"         {statistics.median(rr['wall']):6.2f}      {statistics.median(rr['wall']) / statistics.median(t):5.2f}")
    print("\nticks per phase (mean over the seeds; a phase's tick is the one that commands its motion)")
    for name, rr in res.items():
        if not rr["phases"]:
            continue
        names: list[str] = []
        for ph in rr["phases"]:
            names += [k for k in ph if k not in names]
        cells = [f"{k} {statistics.mean(ph.get(k, 0) for ph in rr['phases']):.1f}" for k in names]
        print(f"  {name:<16} " + ", ".join(cells))
    print(f"\nexecutive step on the sim (ms): p50 {pct(step_ms, 50):.2f}  p90 {pct(step_ms, 90):.2f}  "
          f"p99 {pct(step_ms, 99):.2f}  (n={len(step_ms)})")
    print(f"whole lockstep tick, wall (s): median {statistics.median(tick_wall):.3f}")
    kin.close()


if __name__ == "__main__":
    main()
