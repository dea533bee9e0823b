"""Perception accuracy and speed, measured side by side in one run.

Accuracy (perception output scored against ground truth; this benchmark is an observer and
may read the simulator's truth, perception never does):

1. ``fixtures``: seeded scenes rendered by the tests' own pybullet world
   (tests/perception/scenes.py) at random light levels, with random humans; truth known
   by construction.
2. ``sim scenes``: seeded scenes built in sim_baxter's own world (in-process ``Sim``):
   bricks, assembled pieces (welded by the simulator), pieces in storage and in the
   basket, random light in a lit room (``LIT``..1), random operators with or without
   thumbs-up; truth = SimTruth.
   Then the right arm moves to a seeded pose over the table and the scene is scored again,
   at first sight (a fresh perception, so what the arm hides is missed: the truth is every
   object in the image bounds, occluded or not) and as the next frame of the perception
   that saw the scene before (objects hidden by the arm are kept).
3. ``sim humans``: the head camera alone, seeded random line-ups of the three operators
   (each in view or not, thumbs-up or not) at random light levels in [0, 1], scored apart
   for light >= ``LIT`` and below.
4. ``sim run``: the operational scenario's timeline tick by tick (light decays, operators
   arrive and leave), robot idle; perception vs SimTruth every tick, lit and dark ticks apart.
5. ``sight vs light``: seeded sim scenes, each rendered at 11 light levels with the
   simulator's camera noise (``camera_noise``), all operators in view, a fresh perception
   per frame: recall of bricks/pieces/button and of areas/basket, false positives, badges
   read, light error. ``--light-only`` runs just this, with the noise on and off.

Printed: object precision / recall (same class, within 5 cm in xy), median position error
(3D for objects, xy for regions), identity accuracy (per scene and role: that role's
presence decided right), gesture accuracy (per human in view: thumbs-up decided right),
light estimate vs true level (max and median |error|, monotonicity), scene-scalar
agreement.

Speed: CPU time per 320x240 frame on one core (process pinned, OpenCV single-threaded):
ceiling (the whole object pipeline) and head (ArUco humans); and the added latency from
publishing the frames of a tick to receiving its Percept, through a real router and the
perception service process.

Run: ``python bench/bench_perception.py [--quick] [--light-only]``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from motive.messages import Clock  # noqa: E402
from services.perception.config import Config  # noqa: E402
from services.perception.objects import CameraModel  # noqa: E402
from services.perception.percept import Inputs, PerceptionCore  # noqa: E402
from tests.perception.scenes import (  # noqa: E402
    CEILING,
    HEAD,
    Match,
    TruthObject,
    World,
    match,
    random_scene,
)

ROLES = ("verifier", "collector", "helper")
LIT = 0.3  # light level from which perception is expected to see (camera noise below)
LIGHT_LEVELS = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.5, 0.75, 1.0]
SMALL = ("green_brick", "orange_brick", "assembled_piece", "button")  # what darkness hides first


def clock(k: int, t: float = 0.0) -> Clock:
    return Clock(tick=k, sim_time=t or float(k), wall_time=time.time(), mode="lockstep", tick_period=1.0)


class Score:
    def __init__(self, name: str) -> None:
        self.name = name
        self.m = Match()
        self.id_ok = self.id_n = 0
        self.g_ok = self.g_n = 0
        self.light: list[tuple[float, float]] = []  # (true, estimated)
        self.scalars: dict[str, list[bool]] = defaultdict(list)
        self.frames = 0

    def humans(self, truth: dict[str, bool], pc) -> None:
        seen = {h.role: h.thumbs_up for h in pc.humans}
        for r in ROLES:
            self.id_n += 1
            self.id_ok += (r in truth) == (r in seen)
        for r, th in truth.items():
            self.g_n += 1
            self.g_ok += seen.get(r) == th
        self.scalars["thumbs_up"].append(pc.scalars["thumbs_up"] == float(any(truth.values())))
        self.scalars["human_present"].append(pc.scalars["human_present"] == float(bool(truth)))

    def report(self) -> str:
        bad = {k: f"{sum(not x for x in v)}/{len(v)}" for k, v in self.scalars.items() if not all(v)}
        return f"{self.name}: missed {self.m.misses[:8]} extra {self.m.extras[:8]} scalar misses {bad}"

    def row(self) -> dict[str, str]:
        e = np.asarray(self.m.errors) if self.m.errors else np.array([np.nan])
        lt = np.asarray(self.light) if self.light else np.zeros((0, 2))
        err = np.abs(lt[:, 0] - lt[:, 1]) if len(lt) else np.array([np.nan])
        mono = "-"
        if len(lt) > 2:
            order = np.argsort(lt[:, 0], kind="stable")
            t_, e_ = lt[order, 0], lt[order, 1]
            ok = all(e_[j] >= e_[i] - 1e-9 for i in range(len(t_)) for j in range(i + 1, len(t_))
                     if t_[j] > t_[i] + 0.02)
            mono = "yes" if ok else "no"
        sc = {k: np.mean(v) for k, v in self.scalars.items() if v}
        has = self.m.tp + self.m.fn + self.m.fp > 0
        return {
            "set": self.name,
            "frames": str(self.frames),
            "objects": str(self.m.tp + self.m.fn),
            "precision": f"{self.m.precision:.3f}" if has else "-",
            "recall": f"{self.m.recall:.3f}" if has else "-",
            "median err (cm)": f"{100 * float(np.median(e)):.2f}" if has else "-",
            "p95 err (cm)": f"{100 * float(np.percentile(e, 95)):.2f}" if has else "-",
            "identity": f"{self.id_ok / max(1, self.id_n):.3f}" if self.id_n else "-",
            "gesture": f"{self.g_ok / max(1, self.g_n):.3f} ({self.g_n})" if self.g_n else "-",
            "light max/med err": f"{float(np.max(err)):.3f}/{float(np.median(err)):.3f}" if len(lt) else "-",
            "light monotonic": mono,
            "scalars agree": f"{min(sc.values()):.3f} (min of {len(sc)})" if sc else "-",
        }


# --- 1. the tests' own rendered scenes -----------------------------------------------------
def bench_fixtures(n: int, tmp: Path) -> Score:
    s = Score("fixtures")
    rng = np.random.default_rng(1234)
    for seed in range(n):
        core = PerceptionCore(Config())
        level = float(rng.uniform(0.03, 1.0))
        with World(tmp) as w:
            random_scene(w, seed)
            truth_h: dict[str, bool] = {}
            for role, badge, y in (("verifier", 1, 0.42), ("collector", 2, -0.42), ("helper", 3, 0.0)):
                if rng.random() < 0.45:
                    th = bool(rng.random() < 0.5) and role != "helper"
                    w.human(role, badge, y, th)
                    truth_h[role] = th
            img, info = w.render(CEILING, level)
            himg, hinfo = w.render(HEAD, level)
            pc = core.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=himg, head_info=hinfo))
            s.m.add(match(pc.objects, w.truth))
            s.humans(truth_h, pc)
            s.light.append((level, pc.scalars["light"]))
            inside = [t.inside for t in w.truth if t.cls == "assembled_piece"]
            s.scalars["pieces_in_storage"].append(pc.scalars["pieces_in_storage"] == inside.count("storage_area"))
            s.scalars["pieces_in_basket"].append(pc.scalars["pieces_in_basket"] == inside.count("basket"))
            s.frames += 1
    return s


# --- 2./3. sim_baxter's world ---------------------------------------------------------------
def sim_truth_objects(truth, cam: CameraModel, table_top: float) -> list[TruthObject]:
    """Perception-comparable truth: assembled pieces from orange-on-green, tops, in view."""
    objs = [o for o in truth.objects if o.position[2] > table_top - 0.05]
    greens = [o for o in objs if o.cls == "green_brick"]
    out, used = [], set()
    for o in objs:
        if o.cls != "orange_brick":
            continue
        for g in greens:
            if g.name in used:
                continue
            if math.hypot(o.position[0] - g.position[0], o.position[1] - g.position[1]) < 0.02 and \
                    abs(o.position[2] - g.position[2] - (o.size[2] + g.size[2]) / 2) < 0.01:
                used.add(g.name)
                used.add(o.name)
                out.append(TruthObject("assembled_piece", np.array(o.position) + [0, 0, o.size[2] / 2]))
                break
    for o in objs:
        if o.name in used or o.cls == "orange_brick" and o.name in used:
            continue
        if o.name not in used:
            top = np.array(o.position, dtype=float)
            top[2] = o.position[2] + o.size[2] / 2 if o.cls != "basket" else table_top
            out.append(TruthObject(o.cls, top))
    vis = []
    for t in out:
        u, v, d = cam.project(t.top)
        if d > 0 and 3 <= u < cam.width - 3 and 3 <= v < cam.height - 3:
            vis.append(t)
    return vis


def _sim_inputs(sim, tick: int, prop) -> Inputs:
    inp = Inputs(clock=clock(tick, sim.sim_time))
    frames = {img.camera: (img, info) for info, img in sim.render(tick)}
    inp.ceiling, inp.ceiling_info = frames["ceiling"]
    inp.head, inp.head_info = frames["head"]
    for kind, msg, params in prop:
        if kind == "joints":
            inp.joints = msg
        elif kind == "gripper":
            inp.grippers[params["side"]] = msg
        elif kind == "range":
            inp.ranges[params["side"]] = msg
    return inp


def make_sim(scenario: str):
    from services.sim_baxter.config import SimConfig
    from services.sim_baxter.scenario import load_scenario, scenario_path
    from services.sim_baxter.sim import Sim

    return Sim(SimConfig(scenario=scenario, ack_from=[]), load_scenario(scenario_path(scenario)))


def build_sim_scene(sim, seed: int) -> tuple[bool, dict[str, bool]]:
    """Lay out a seeded scene in sim_baxter's world; returns (basket on table, humans)."""
    import pybullet as p

    from services.sim_baxter import humans as simhumans
    from services.sim_baxter.scenario import ObjectSpec
    from services.sim_baxter.world import TABLE_TOP

    sim.reset(seed)
    rng = np.random.default_rng(seed + 100)
    w = sim.world
    storage = w.by_class("storage_area")[0].pose(sim.cid)[0]
    assembly = w.by_class("assembly_area")[0].pose(sim.cid)[0]
    taken = [storage[:2], assembly[:2], (0.60, 0.0)]
    basket = bool(rng.random() < 0.6)
    if basket:
        w.add(ObjectSpec(name="basket", cls="basket", xy=[0.82, 0.10]), 0.82, 0.10, 0.0)
        taken.append((0.82, 0.10))
    count = [0]

    def add(cls, x, y, z=None, yaw=0.0):
        count[0] += 1
        o = w.add(ObjectSpec(name=f"b{count[0]}_{cls}", cls=cls, xy=[x, y]), x, y, yaw)
        if z is not None:
            p.resetBasePositionAndOrientation(o.body, [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]),
                                              physicsClientId=sim.cid)

    def piece(x, y, floor=TABLE_TOP, yaw=0.0):
        add("green_brick", x, y, floor + 0.0205, yaw)
        add("orange_brick", x, y, floor + 0.0615, yaw)

    def free(sep=0.1):
        for _ in range(300):
            x, y = rng.uniform(0.50, 1.05), rng.uniform(-0.25, 0.40)
            if basket and abs(x - 0.82) < 0.15 and abs(y - 0.10) < 0.15:
                continue  # clear of the basket's walls
            if all(math.hypot(x - a, y - b) >= sep for a, b in taken):
                taken.append((x, y))
                return x, y
        return None

    for i in rng.permutation(4)[: int(rng.integers(0, 4))]:
        piece(storage[0] - 0.05 + 0.1 * (i % 2), storage[1] - 0.05 + 0.1 * (i // 2))
    if basket:
        for i in range(int(rng.integers(0, 3))):
            piece(0.82 - 0.04 + 0.08 * i, 0.10, floor=TABLE_TOP + 0.0105)
    for _ in range(int(rng.integers(0, 3))):
        xy = free()
        if xy:
            piece(*xy, yaw=float(rng.uniform(0, 1.5)))
    for _ in range(int(rng.integers(0, 4))):
        xy = free()
        if xy:
            add(str(rng.choice(["green_brick", "orange_brick"])), *xy, yaw=float(rng.uniform(0, 1.5)))
    for _ in range(3):  # settle; the simulator welds orange-on-green pieces
        sim.sample()
    level = float(rng.uniform(LIT, 1.0))  # a lit room (darkness: bench_sight_vs_light)
    sim.light.level = level
    sim.world.set_lamp(level)
    truth_h = {}
    for role in ROLES:
        inview = bool(rng.random() < 0.45)
        th = inview and role != "helper" and bool(rng.random() < 0.5)
        simhumans.place(sim.cid, sim.bodies[role], inview, th)
        if inview:
            truth_h[role] = th
    return basket, truth_h


def arm_over_table(sim, rng) -> None:
    """Put the right arm in a seeded pose with its gripper 5-30 cm over the table (occlusion)."""
    import pybullet as p

    from services.sim_baxter.world import TABLE_TOP

    r = sim.robot
    target = [float(rng.uniform(0.55, 0.95)), float(rng.uniform(-0.35, 0.15)),
              TABLE_TOP + float(rng.uniform(0.05, 0.30))]
    down = p.getQuaternionFromEuler([math.pi, 0, float(rng.uniform(-1, 1))])
    link, (wrist_pos, wrist_orn) = r.carrier_target("right_gripper", target, down)
    q = p.calculateInverseKinematics(r.body, link, wrist_pos, wrist_orn, maxNumIterations=200,
                                     physicsClientId=sim.cid)
    movable = [j for j in range(p.getNumJoints(r.body, physicsClientId=sim.cid))
               if p.getJointInfo(r.body, j, physicsClientId=sim.cid)[2] != p.JOINT_FIXED]
    for j, v in zip(movable, q, strict=False):
        name = p.getJointInfo(r.body, j, physicsClientId=sim.cid)[1].decode()
        if name.startswith("right_"):
            p.resetJointState(r.body, j, v, physicsClientId=sim.cid)


def _score_sim(s: Score, pc, truth, inp: Inputs, truth_h: dict, basket: bool) -> None:
    from services.sim_baxter.world import TABLE_TOP

    cam = CameraModel.from_info(inp.ceiling_info)
    s.m.add(match(pc.objects, sim_truth_objects(truth, cam, TABLE_TOP)))
    s.humans(truth_h, pc)
    s.light.append((truth.light_level, pc.scalars["light"]))
    s.scalars["pieces_in_storage"].append(pc.scalars["pieces_in_storage"] == truth.stored)
    s.scalars["pieces_in_basket"].append(pc.scalars["pieces_in_basket"] == truth.in_basket)
    s.scalars["bricks_on_table"].append(pc.scalars["bricks_on_table"] == truth.bricks_on_table)
    s.scalars["basket_present"].append(pc.scalars["basket_present"] == float(basket))
    s.frames += 1


def bench_sim_scenes(n: int, frames_out: list) -> list[Score]:
    """Seeded scenes; then the arm moves over the table: scored at first sight (a fresh
    perception, nothing remembered) and as the next frame of the same perception."""
    plain = Score("sim scenes")
    first = Score("arm over the table, first sight")
    after = Score("arm over the table, next frame")
    sim = make_sim("operational")
    try:
        for seed in range(n):
            basket, truth_h = build_sim_scene(sim, seed)
            inp = _sim_inputs(sim, 0, sim.proprio(0))
            frames_out.append(inp)
            core = PerceptionCore(Config())
            _score_sim(plain, core.step(inp), sim.truth(0), inp, truth_h, basket)
            arm_over_table(sim, np.random.default_rng(seed + 7))
            inp = _sim_inputs(sim, 1, sim.proprio(1))
            truth = sim.truth(1)
            _score_sim(after, core.step(inp), truth, inp, truth_h, basket)
            _score_sim(first, PerceptionCore(Config()).step(inp), truth, inp, truth_h, basket)
    finally:
        sim.close()
    return [plain, first, after]


def bench_sim_humans(n: int) -> list[Score]:
    """Head camera only: n seeded random line-ups of the operators at random light levels."""
    from services.sim_baxter import humans as simhumans

    lit, dark = Score(f"sim humans (head camera, light {LIT}..1)"), Score(f"sim humans (head camera, light 0..{LIT})")
    sim = make_sim("operational")
    core = PerceptionCore(Config())
    rng = np.random.default_rng(77)
    try:
        for k in range(n):
            truth_h = {}
            for role in ROLES:
                inview = bool(rng.random() < 0.5)
                th = inview and role != "helper" and bool(rng.random() < 0.5)
                simhumans.place(sim.cid, sim.bodies[role], inview, th)
                if inview:
                    truth_h[role] = th
            sim.light.level = float(rng.uniform(0.0, 1.0))
            sim.world.set_lamp(sim.light.level)
            frames = {img.camera: (img, info) for info, img in sim.render(k)}
            inp = Inputs(clock=clock(k))
            inp.head, inp.head_info = frames["head"]
            s = lit if sim.light.level >= LIT else dark
            s.humans(truth_h, core.step(inp))
            s.frames += 1
    finally:
        sim.close()
    return [lit, dark]


def bench_sim_run(ticks: int) -> list[Score]:
    from services.sim_baxter.world import TABLE_TOP

    lit = Score(f"sim run ({ticks} ticks), ticks with light >= {LIT}")
    dark = Score(f"sim run ({ticks} ticks), ticks with light < {LIT}")
    sim = make_sim("operational")
    core = PerceptionCore(Config())
    try:
        for tick in range(1, ticks + 1):
            sim.tick = tick
            for _ in range(sim.samples_per_tick):
                sim.sample()
            prop = sim.proprio(tick)
            sim.end_tick()
            inp = _sim_inputs(sim, tick, prop)
            truth = sim.truth(tick)
            pc = core.step(inp)
            s = lit if truth.light_level >= LIT else dark
            cam = CameraModel.from_info(inp.ceiling_info)
            s.m.add(match(pc.objects, sim_truth_objects(truth, cam, TABLE_TOP)))
            th = {r: (r in truth.thumbs_up) for r in truth.humans_present}
            s.humans(th, pc)
            s.light.append((truth.light_level, pc.scalars["light"]))
            s.scalars["bricks_on_table"].append(pc.scalars["bricks_on_table"] == truth.bricks_on_table)
            s.scalars["button_present"].append(pc.scalars["button_present"] == float(truth.button_present))
            s.scalars["pieces_in_storage"].append(pc.scalars["pieces_in_storage"] == truth.stored)
            s.frames += 1
    finally:
        sim.close()
    return [lit, dark]


def bench_sight_vs_light(seeds: int, levels: list[float], noise: bool = True) -> list[dict[str, str]]:
    """Seeded sim scenes, each at every light level (camera noise on or off), scored by a fresh
    perception: recall of bricks, pieces and the button, of areas and the basket, false
    positives, badges read (all three operators in view), light estimate error."""
    from services.sim_baxter import humans as simhumans
    from services.sim_baxter.config import SensorNoiseConfig
    from services.sim_baxter.sensor_noise import SensorNoise
    from services.sim_baxter.world import TABLE_TOP

    sim = make_sim("operational")
    if not noise:
        sim.noise = SensorNoise(SensorNoiseConfig(enabled=False))
    small = {lv: Match() for lv in levels}
    other = {lv: Match() for lv in levels}
    badges = {lv: [0, 0] for lv in levels}
    lerr: dict[float, list[float]] = {lv: [] for lv in levels}
    tick = 0
    try:
        for seed in range(seeds):
            build_sim_scene(sim, seed)
            for role in ROLES:
                simhumans.place(sim.cid, sim.bodies[role], True, role != "helper" and seed % 2 == 0)
            for lv in levels:
                tick += 1
                sim.light.level = lv
                sim.world.set_lamp(lv)
                inp = _sim_inputs(sim, tick, sim.proprio(tick))
                pc = PerceptionCore(Config()).step(inp)
                cam = CameraModel.from_info(inp.ceiling_info)
                truth = sim_truth_objects(sim.truth(tick), cam, TABLE_TOP)
                small[lv].add(match([o for o in pc.objects if o.cls in SMALL], [t for t in truth if t.cls in SMALL]))
                other[lv].add(match([o for o in pc.objects if o.cls not in SMALL],
                                    [t for t in truth if t.cls not in SMALL]))
                seen = {h.role for h in pc.humans}
                badges[lv][0] += sum(r in seen for r in ROLES)
                badges[lv][1] += len(ROLES)
                lerr[lv].append(abs(pc.scalars["light"] - lv))
    finally:
        sim.close()
    rows = []
    for lv in levels:
        a, b = small[lv], other[lv]
        rows.append({
            "light": f"{lv:.2f}",
            "bricks, pieces, button: recall": f"{a.recall:.2f} ({a.tp}/{a.tp + a.fn})",
            "areas, basket: recall": f"{b.recall:.2f} ({b.tp}/{b.tp + b.fn})",
            "false positives": str(a.fp + b.fp),
            "badges read": f"{badges[lv][0] / max(1, badges[lv][1]):.2f} ({badges[lv][0]}/{badges[lv][1]})",
            "light err max": f"{max(lerr[lv]):.3f}",
        })
    return rows


# --- speed -----------------------------------------------------------------------------
def bench_speed(inputs: list[Inputs]) -> dict[str, float]:
    core = PerceptionCore(Config())
    out = {}
    for cam in ("ceiling", "head"):
        cpu, wall = [], []
        for rep in range(3):
            for inp in inputs:
                one = Inputs(clock=inp.clock)
                setattr(one, cam, getattr(inp, cam))
                setattr(one, f"{cam}_info", getattr(inp, f"{cam}_info"))
                t0, c0 = time.perf_counter(), time.thread_time()
                core.step(one)
                c1, t1 = time.thread_time(), time.perf_counter()
                if rep:
                    cpu.append(c1 - c0)
                    wall.append(t1 - t0)
        out[f"{cam}_cpu_ms"] = 1000 * float(np.median(cpu))
        out[f"{cam}_wall_ms"] = 1000 * float(np.median(wall))
        out[f"{cam}_fps"] = 1.0 / float(np.median(cpu))
    return out


def bench_latency(inputs: list[Inputs], n: int) -> dict[str, float]:
    """Frames of tick k published, then clock(k): time until Percept(k) arrives."""
    from motive.keys import CAMERA_IMAGE, CAMERA_INFO, CLOCK, GRIPPER, JOINTS, PERCEPT, RANGE
    from motive.testing import running_stack

    lat_img, lat_clock = [], []
    with tempfile.TemporaryDirectory() as d, running_stack(Path(d)) as stack:
        stack.start_service("perception")
        stack.wait_alive(["perception"])
        with stack.bus("bench") as bus:
            inbox = bus.inbox(PERCEPT)
            time.sleep(0.5)
            for k in range(n):
                inp = inputs[k % len(inputs)]
                t_img = time.perf_counter()
                for cam in ("ceiling", "head"):
                    info, img = getattr(inp, f"{cam}_info"), getattr(inp, cam)
                    info.tick = img.tick = k
                    bus.publish(CAMERA_INFO, info, camera=cam)
                    bus.publish(CAMERA_IMAGE, img, camera=cam)
                if inp.joints:
                    inp.joints.tick = k
                    bus.publish(JOINTS, inp.joints)
                for side, g in inp.grippers.items():
                    g.tick = k
                    bus.publish(GRIPPER, g, side=side)
                for side, r in inp.ranges.items():
                    r.tick = k
                    bus.publish(RANGE, r, side=side)
                t_clk = time.perf_counter()
                bus.publish(CLOCK, clock(k))
                item = inbox.get(timeout=10)
                t_end = time.perf_counter()
                if item is None or item.msg.tick != k:
                    raise RuntimeError(f"no Percept({k}): {stack.procs['perception'].log()[-2000:]}")
                if k >= 3:
                    lat_img.append(t_end - t_img)
                    lat_clock.append(t_end - t_clk)
                time.sleep(0.05)
    return {
        "image_to_percept_ms": 1000 * float(np.median(lat_img)),
        "image_to_percept_p95_ms": 1000 * float(np.percentile(lat_img, 95)),
        "clock_to_percept_ms": 1000 * float(np.median(lat_clock)),
    }


def table(rows: list[dict[str, str]]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(r[k] for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer scenes and ticks")
    ap.add_argument("--fixtures", type=int, default=40)
    ap.add_argument("--sim-scenes", type=int, default=15)
    ap.add_argument("--sim-humans", type=int, default=200)
    ap.add_argument("--ticks", type=int, default=160)
    ap.add_argument("--latency-ticks", type=int, default=40)
    ap.add_argument("--no-sim", action="store_true")
    ap.add_argument("--light-seeds", type=int, default=8, help="scenes of the sight-vs-light sweep")
    ap.add_argument("--light-only", action="store_true", help="only the sight-vs-light sweep")
    ap.add_argument("--verbose", action="store_true", help="print misses and disagreements")
    args = ap.parse_args()
    if args.quick:
        args.fixtures, args.sim_scenes, args.ticks, args.latency_ticks = 10, 4, 20, 15
        args.sim_humans, args.light_seeds = 20, 2
    if args.light_only:
        print("## Sight vs light (camera noise on)")
        print(table(bench_sight_vs_light(args.light_seeds, LIGHT_LEVELS)))
        print()
        print("## Sight vs light (camera noise off)")
        print(table(bench_sight_vs_light(args.light_seeds, LIGHT_LEVELS, noise=False)))
        return 0
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[-1]})
    cv2.setNumThreads(1)
    rows = []
    scores = []
    frames: list[Inputs] = []
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        scores.append(bench_fixtures(args.fixtures, Path(d)))
        rows.append(scores[-1].row())
        print(f"fixtures done in {time.perf_counter() - t0:.1f} s", flush=True)
    sim_ok = not args.no_sim
    if sim_ok:
        try:
            import services.sim_baxter.sim  # noqa: F401
        except Exception as exc:  # noqa: BLE001
            print(f"sim_baxter not usable ({exc!r}): sim sets skipped")
            sim_ok = False
    if sim_ok:
        t0 = time.perf_counter()
        for sc in bench_sim_scenes(args.sim_scenes, frames):
            scores.append(sc)
            rows.append(sc.row())
        print(f"sim scenes done in {time.perf_counter() - t0:.1f} s", flush=True)
        for sc in bench_sim_humans(args.sim_humans):
            scores.append(sc)
            rows.append(sc.row())
        t0 = time.perf_counter()
        for sc in bench_sim_run(args.ticks):
            scores.append(sc)
            rows.append(sc.row())
        print(f"sim run done in {time.perf_counter() - t0:.1f} s", flush=True)
        t0 = time.perf_counter()
        sight = bench_sight_vs_light(args.light_seeds, LIGHT_LEVELS)
        print(f"sight vs light done in {time.perf_counter() - t0:.1f} s", flush=True)
    if not frames:
        with tempfile.TemporaryDirectory() as d, World(Path(d)) as w:
            random_scene(w, 0)
            w.human("verifier", 1, 0.42, True)
            for lv in (0.2, 0.6, 1.0):
                img, info = w.render(CEILING, lv)
                himg, hinfo = w.render(HEAD, lv)
                frames.append(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=himg, head_info=hinfo))
    speed = bench_speed(frames)
    os.sched_setaffinity(0, set(cpus))
    lat = bench_latency(frames, args.latency_ticks)
    if args.verbose:
        for sc in scores:
            print(sc.report())
    print()
    print("## Accuracy (targets: precision, recall >= 0.95; median error <= 1.5 cm; identity,")
    print("## gesture >= 0.98; light within 0.05 after calibration, monotonic)")
    print(table(rows))
    print()
    if sim_ok:
        print("## Sight vs light: simulator scenes with camera noise, a fresh perception per frame")
        print(table(sight))
        print()
    print(f"speed, one core ({len(frames)} frames x 2): ceiling {speed['ceiling_cpu_ms']:.2f} ms CPU/frame "
          f"= {speed['ceiling_fps']:.0f} fps (wall {speed['ceiling_wall_ms']:.2f} ms); head "
          f"{speed['head_cpu_ms']:.2f} ms CPU/frame = {speed['head_fps']:.0f} fps (wall {speed['head_wall_ms']:.2f} ms)")
    print(f"latency through the router and the service ({args.latency_ticks} ticks): frames published -> "
          f"Percept received median {lat['image_to_percept_ms']:.1f} ms (p95 {lat['image_to_percept_p95_ms']:.1f}); "
          f"clock -> Percept {lat['clock_to_percept_ms']:.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
