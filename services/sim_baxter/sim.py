"""The simulation without the bus: build and reset the world from a scenario, integrate
ticks, apply commands, produce sensor messages and ground truth.

service.py drives it (clock, bus); bench/bench_sim.py uses it directly.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pybullet as p

from motive.joint_commands import CommandRejected
from motive.messages import (
    CameraInfo,
    GripperCommand,
    GripperState,
    Image,
    JointCommand,
    JointState,
    Pose,
    RangeState,
    SimEvent,
    SimTruth,
    TruthObject,
)
from motive.regions import AREAS
from services.sim_baxter import humans, operators
from services.sim_baxter.backdrop import Backdrop
from services.sim_baxter.cameras import Camera, Frame
from services.sim_baxter.config import SimConfig
from services.sim_baxter.grasp import Grasper
from services.sim_baxter.light import Light
from services.sim_baxter.pieces import Pieces
from services.sim_baxter.robot import Robot
from services.sim_baxter.scenario import ObjectSpec, Scenario
from services.sim_baxter.sensor_noise import SensorNoise
from services.sim_baxter.timeline import Timeline, draw
from services.sim_baxter.world import (
    FLOOR_RGBA,
    FLOOR_Z,
    TABLE_CENTER,
    TABLE_SIZE,
    TABLE_THICK,
    TABLE_TOP,
    WALL_HALF,
    WALL_POS,
    WALL_RGBA,
    World,
    rgba,
)

SIDES = ("right", "left")
log = logging.getLogger("sim_baxter.sim")


class Sim:
    def __init__(self, cfg: SimConfig, scenario: Scenario) -> None:
        self.cfg, self.sc = cfg, scenario
        self.cid = p.connect(p.DIRECT)
        if cfg.solver_iterations < 1:
            raise ValueError(f"solver_iterations must be >= 1, not {cfg.solver_iterations}")
        if cfg.physics_hz <= 0 or cfg.sensor_hz <= 0 or cfg.physics_hz % cfg.sensor_hz:
            raise ValueError(f"physics_hz ({cfg.physics_hz}) must be a positive multiple of sensor_hz ({cfg.sensor_hz})")
        self.dt = 1.0 / cfg.physics_hz
        self.steps_per_sample = cfg.physics_hz // cfg.sensor_hz
        self.samples_per_tick = int(round(cfg.tick_period * cfg.sensor_hz))
        self.cams = {
            "ceiling": Camera("ceiling", cfg.ceiling.width, cfg.ceiling.height, cfg.ceiling.fov_deg,
                              cfg.ceiling.near, cfg.ceiling.far, depth=True),
            "head": Camera("head", cfg.head.width, cfg.head.height, cfg.head.fov_deg,
                           cfg.head.near, cfg.head.far, depth=False),
        }
        self.noise = SensorNoise(cfg.camera_noise)  # camera sensor model on the RGB frames
        self.timing = {"physics": 0.0, "render": 0.0, "steps": 0, "frames": 0}  # CPU s of the sim thread
        self.seed = cfg.seed
        self.sim_time = 0.0  # robot time since start; keeps running across resets
        self._shown_since: dict[str, float] = {}  # piece -> sim time it entered the show region
        self.tick = 0  # set by the service; keeps counting across resets
        self.reset(cfg.seed)

    # --- build / reset ----------------------------------------------------------
    def reset(self, seed: int) -> None:
        c = self.cid
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=self.cfg.solver_iterations, deterministicOverlappingPairs=1,
                                    physicsClientId=c)
        self.world = World(c)
        self.world.build_static(split_floor=self.cfg.cull_unseen)
        # bodies a camera cannot see, left out of its frames: the floor from the ceiling camera
        # (the table hides it; its triangles cost 12 ms of each frame; the frames are the same,
        # tests/sim_baxter/test_render_cost.py)
        self.unseen = {"ceiling": ((self.world.floor_visual, FLOOR_RGBA),)} if self.cfg.cull_unseen else {}
        # the big flat faces behind everything else, filled in rather than drawn (backdrop.py)
        for bd in getattr(self, "backdrops", {}).values():
            bd.close()
        self.backdrops: dict[str, Backdrop] = {}
        if self.cfg.fill_backdrops and self.cfg.cull_unseen:
            self.backdrops = {
                "ceiling": Backdrop(self.world.table, (TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2, TABLE_THICK / 2),
                                    (TABLE_CENTER[0], TABLE_CENTER[1], TABLE_TOP - TABLE_THICK / 2), rgba("table"),
                                    "depth", axis=2, sign=1.0),
                "head": Backdrop(self.world.wall, WALL_HALF, WALL_POS, WALL_RGBA, "cleared", axis=0, sign=-1.0),
            }
        self.timing["backdrop_frames"] = self.timing.get("backdrop_frames", 0)
        self.robot = Robot(c, self.cfg.render, self.cfg.merge_fixed_links)
        self.grasper = Grasper(self.world, self.robot)
        self.pieces = Pieces(self.world)
        self.light = Light(self.sc.light)
        self.light.reset()
        self.events: list[SimEvent] = []
        self.tick0 = self.tick  # scenario time (arrivals, timeline) counts from the reset
        self._serial = {"green_brick": 0, "orange_brick": 0}
        for spec in self.sc.objects:
            if spec.cls == "basket":
                continue
            x = spec.xy[0] + self.rng.uniform(-spec.jitter, spec.jitter)
            y = spec.xy[1] + self.rng.uniform(-spec.jitter, spec.jitter)
            self.world.add(spec, x, y, self.rng.uniform(-spec.yaw_jitter, spec.yaw_jitter))
        self.bodies = {role: humans.build(c, role) for role in humans.BADGE_ID}
        self.ops = [operators.Operator(s, draw(self.rng, s.arrive)) for s in self.sc.operators]
        if self.cfg.operators is not None:  # drawn first, so the seed gives the same times
            self.ops = [o for o in self.ops if o.role in self.cfg.operators]
        self.helper = operators.Helper(self.sc.helper)
        self.timeline = Timeline.from_scenario(self.sc, self.rng)
        self.bricks_exhausted = False
        self.verified: set[str] = set()
        self.collected = 0
        self._missing_since: dict[str, int] = {}
        self.last_joint_cmd = self.sim_time
        self.watchdog_tripped = True  # nothing to hold before the first command
        self._button_pressed_at = -1e9
        self.world.set_lamp(self.light.level)
        t = self.sim_time
        for _ in range(int(0.2 * self.cfg.physics_hz)):  # let objects settle (not robot time)
            self._physics_step()
        self.sim_time = t
        self._update_humans()

    def close(self) -> None:
        for bd in self.backdrops.values():
            bd.close()
        try:
            p.disconnect(self.cid)
        except p.error:
            pass

    def event(self, kind: str, /, **detail: str | float) -> None:
        self.events.append(SimEvent(tick=self.tick, kind=kind, detail=detail))
        log.info("event %s %s", kind, detail or "")

    def take_events(self) -> list[SimEvent]:
        ev, self.events = self.events, []
        return ev

    # --- commands -------------------------------------------------------------
    def joint_command(self, msg: JointCommand, limb: str) -> None:
        """Apply a joint command (raises CommandRejected with the reason)."""
        if msg.limb != limb:
            raise CommandRejected(f"message limb {msg.limb!r} on the key of limb {limb!r}")
        self.robot.command(limb, msg.mode, msg.names, msg.values, msg.speed)
        self.last_joint_cmd = self.sim_time
        self.watchdog_tripped = False

    def gripper_command(self, msg: GripperCommand, side: str) -> None:
        if msg.side != side:
            raise CommandRejected(f"message side {msg.side!r} on the key of side {side!r}")
        if msg.action == "open":
            self.robot.gripper(side, 1.0)
        elif msg.action == "close":
            self.robot.gripper(side, 0.0)
        else:
            if not (np.isfinite(msg.position) and 0.0 <= msg.position <= 1.0):
                raise CommandRejected(f"gripper position {msg.position} not in [0, 1]")
            self.robot.gripper(side, msg.position)

    def say(self, text: str, kind: str) -> None:
        self.event("said", text=text, kind=kind)
        if kind == "help" and operators.request_help(self.helper, self.tick - self.tick0):
            self.event("help_requested", arrive_tick=float(self.helper.arrive_tick + self.tick0))

    # --- integration ----------------------------------------------------------
    def _physics_step(self) -> None:
        self.robot.control(self.dt)
        p.stepSimulation(physicsClientId=self.cid)
        self.sim_time += self.dt
        self._check_button()

    def _check_button(self) -> None:
        buttons = self.world.by_class("button")
        if not buttons:
            return
        force = 0.0
        for cp in p.getContactPoints(bodyA=self.robot.body, bodyB=buttons[0].body, physicsClientId=self.cid):
            # normal points from B (button) to A (robot): pressing down means it points up
            if cp[7][2] > 0.7:
                force += cp[9]
        if force >= self.sc.light.press_force and self.light.restore(self.sim_time):
            self.world.set_lamp(self.light.level)
            self.event("light_on", by="button", force=round(force, 2))

    def sample(self) -> None:
        """Integrate one sensor period (1/sensor_hz s): physics, grasps, assembly, showing."""
        t0 = time.thread_time()
        for _ in range(self.steps_per_sample):
            self._physics_step()
        self._watchdog()
        groups = self.pieces.group_of()
        for side in SIDES:
            closing = self.robot.gripper_target[side] < self.robot.opening(side) + 0.02 and \
                self.robot.gripper_target[side] < 0.999
            name = self.grasper.update(side, closing, groups)
            if name:
                self.event("grasped", side=side, object=name)
        held = self.held_names()
        for piece in self.pieces.fall_apart(held):
            self.event("fell_apart", piece=piece)
        for piece in self.pieces.snap(held):
            self.event("assembled", piece=piece, orange=self.pieces.orange_of(piece) or "")
        self._check_show()
        self.timing["physics"] += time.thread_time() - t0
        self.timing["steps"] += self.steps_per_sample

    def _watchdog(self) -> None:
        if not self.watchdog_tripped and self.sim_time - self.last_joint_cmd >= self.cfg.watchdog_timeout:
            self.robot.hold(("right", "left", "head"))
            self.watchdog_tripped = True
            log.warning("watchdog: no joint command for %.1f s of robot time, arms hold position",
                        self.cfg.watchdog_timeout)
            self.event("watchdog", timeout=self.cfg.watchdog_timeout)

    def held_names(self) -> set[str]:
        """Names of every brick held, with the other brick of a held piece."""
        out = set()
        for side in SIDES:
            n = self.grasper.holding(side)
            if n:
                out.add(n)
                for green, (orange, _) in self.pieces.welds.items():
                    if n in (green, orange):
                        out |= {green, orange}
        return out

    def held_piece(self, side: str) -> str | None:
        """The piece id held by ``side`` (a grasped orange maps to its green)."""
        n = self.grasper.holding(side)
        if n is None:
            return None
        return self.pieces.group_of().get(self.world.objects[n].body, n) if n in self.world.objects else None

    def _check_show(self) -> None:
        verifiers = [o for o in self.ops if o.role == "verifier" and o.state == "present"]
        if not verifiers:
            self._shown_since = {}
            return
        pieces = set(self.pieces.pieces())
        in_view: dict[str, float] = {}
        for side in SIDES:
            piece = self.held_piece(side)
            if piece not in pieces:
                continue
            pos = p.getBasePositionAndOrientation(self.world.objects[piece].body, physicsClientId=self.cid)[0]
            if pos[0] >= self.cfg.show_min_x and pos[2] >= TABLE_TOP + self.cfg.show_min_height:
                in_view[piece] = self._shown_since.get(piece, self.sim_time)
        self._shown_since = in_view
        for piece, since in in_view.items():
            if self.sim_time - since >= self.cfg.show_dwell - 1e-6:
                for op in verifiers:
                    if operators.show(op, piece):
                        self.verified.add(piece)
                        self.event("piece_shown", role=op.role, piece=piece, shown=float(len(op.shown)))

    def end_tick(self) -> None:
        """Scenario logic at the end of tick ``self.tick``: light, timeline, supply, operators."""
        self.light.tick()
        self.world.set_lamp(self.light.level)
        k = self.tick - self.tick0  # scenario time
        for kind in self.timeline.pop(k):
            self._scheduled(kind)
        held = self.held_names()
        stored = self.pieces.stored(held)
        w = operators.World(stored=stored, in_basket=self.pieces.in_basket(held),
                            dark=self.light.level < self.sc.light.dark_threshold,
                            no_bricks=self.pieces.no_pair(), pieces=frozenset(self.pieces.pieces()))
        for op in self.ops:
            was = op.state
            for kind, detail in operators.tick_operator(op, k, w):
                self.event(kind, **detail)
            if op.role == "collector" and was != op.state:
                if op.state == "present":
                    self._bring_basket()
                elif op.state == "gone":
                    self._take_basket()
        for kind, detail in operators.tick_helper(self.helper, k, w):
            self.event(kind, **detail)
            if kind == "helper_light_on":
                self.light.last_switch = -1e9
                self.light.restore(self.sim_time)
                self.world.set_lamp(self.light.level)
                self.event("light_on", by="helper")
            elif kind == "helper_brings_bricks":
                n = self._refill(self.sc.supply.helper_refill, force=True)
                self.event("bricks_refilled", by="helper", count=float(n))
        self._supply()
        self._update_humans()

    def _scheduled(self, kind: str) -> None:
        if kind == "remove_button":
            for b in self.world.by_class("button"):
                self.world.remove(b.name)
            self.event("button_removed")
        elif kind == "bricks_run_out":
            self.bricks_exhausted = True
            taken = 0
            if self.sc.supply.run_out == "clear":  # the stock is used up (scenario.SupplySpec)
                for name in self.pieces.singles(self.held_names()):  # wherever they lie
                    self.world.remove(name)
                    taken += 1
            self.event("bricks_ran_out", taken=float(taken))
        elif kind == "light_off":
            self.light.off()
            self.world.set_lamp(0.0)
            self.event("light_off")

    def _update_humans(self) -> None:
        shown = {o.role: o for o in self.ops if o.in_view}
        for role, body in self.bodies.items():
            if role == "helper":
                humans.place(self.cid, body, self.helper.in_view, False)
            else:
                op = shown.get(role)
                humans.place(self.cid, body, op is not None, bool(op and op.thumbs_up))

    # --- bricks: supply, basket ---------------------------------------------------
    def _free_spot(self, center: list[float], size: list[float], clearance: float = 0.08,
                   area_margin: float = 0.03) -> tuple[float, float] | None:
        """A spot in the rectangle ``center`` +- ``size``/2, ``clearance`` from every object and
        outside every area (motive.regions' footprint grown by ``area_margin``: a brick's half
        width and the perceived extent's error). A brick put in an area is never taken by the
        skills: the helper's refill put an orange brick in the assembly area, the robot had
        no pair, asked, and the helper saw a pair and did nothing (the learned G8 -> G3 was
        forgotten)."""
        others = [p.getBasePositionAndOrientation(o.body, physicsClientId=self.cid)[0]
                  for o in self.world.objects.values() if o.cls not in AREAS]
        areas = [o for o in self.world.objects.values() if o.cls in AREAS]
        for _ in range(30):
            x = center[0] + self.rng.uniform(-size[0] / 2, size[0] / 2)
            y = center[1] + self.rng.uniform(-size[1] / 2, size[1] / 2)
            if any(self.pieces.inside(a, (x, y), -area_margin) for a in areas):
                continue
            if all((x - q[0]) ** 2 + (y - q[1]) ** 2 >= clearance ** 2 for q in others):
                return x, y
        return None

    def _new_brick(self, cls: str) -> bool:
        sup = self.sc.supply
        spot = self._free_spot(sup.region_center, sup.region_size)
        if spot is None:  # the region is full: around it
            spot = self._free_spot(sup.region_center, [2 * v for v in sup.region_size])
        if spot is None:
            return False
        self._serial[cls] += 1
        name = f"{cls}_s{self._serial[cls]}"
        template = next((s for s in self.sc.objects if s.cls == cls), None)
        spec = ObjectSpec(name=name, cls=cls, xy=list(spot),
                          size=template.size if template else None, mass=template.mass if template else None,
                          friction=template.friction if template else 0.8)
        self.world.add(spec, spot[0], spot[1], 0.0)
        return True

    def _supply(self) -> None:
        sup = self.sc.supply
        if not sup.enabled or self.bricks_exhausted:
            return
        # the bricks the robot can use (a brick lying in the storage area, or an orange one
        # beside the green in the assembly area, is never taken: counted, it kept the robot
        # without a pair until the run-out)
        loose = self.pieces.usable(self.held_names())
        for cls, keep in sup.keep.items():
            have = sum(1 for n in loose if self.world.objects[n].cls == cls)
            if have >= keep or len(self.world.by_class(cls)) >= sup.max_bricks:
                self._missing_since.pop(cls, None)
                continue
            since = self._missing_since.setdefault(cls, self.tick)
            if self.tick - since >= sup.refill_delay_ticks and self._new_brick(cls):
                self._missing_since.pop(cls, None)
                self.event("brick_supplied", cls=cls)

    def _refill(self, pairs: int, force: bool = False) -> int:
        n = 0
        for _ in range(pairs):
            for cls in ("green_brick", "orange_brick"):
                n += self._new_brick(cls)
        return n

    def _bring_basket(self) -> None:
        if self.world.by_class("basket"):
            return
        spec = next((s for s in self.sc.objects if s.cls == "basket"),
                    ObjectSpec(name="basket", cls="basket", xy=list(self.sc.basket_xy)))
        self.world.add(spec, self.sc.basket_xy[0], self.sc.basket_xy[1], 0.0)

    def _take_basket(self) -> None:
        held = self.held_names()
        inside = self.pieces.in_basket(held)
        for g in inside:
            orange = self.pieces.orange_of(g)
            self.pieces.forget(g)
            self.world.remove(g)
            if orange:
                self.world.remove(orange)
        self.collected += len(inside)
        for b in self.world.by_class("basket"):
            self.world.remove(b.name)
        self.event("basket_taken", pieces=float(len(inside)))

    # --- sensors --------------------------------------------------------------
    def proprio(self, tick: int) -> list[tuple[str, object, dict]]:
        """(kind, message, key params) for joints, both grippers and both range sensors."""
        names, q, v, e = self.robot.joint_states()
        out: list[tuple[str, object, dict]] = [
            ("joints", JointState(tick=tick, stamp=self.sim_time, names=names, position=q, velocity=v, effort=e), {})
        ]
        for side in SIDES:
            holding = self.grasper.holding(side) is not None
            force = self.robot.finger_force(side) if holding or self.robot.gripper_target[side] < 0.999 else 0.0
            out.append(("gripper", GripperState(tick=tick, stamp=self.sim_time, side=side, holding=holding,
                                                opening=self.robot.opening(side), force=force), {"side": side}))
            dist, _body = self.robot.range_ray(side, self.cfg.range_max)
            lo, hi = self.robot.pad_span(side)
            out.append(("range", RangeState(tick=tick, stamp=self.sim_time, side=side, distance=dist,
                                            max_range=self.cfg.range_max,
                                            object_between_pads=bool(_body >= 0 and lo <= dist <= hi)),
                        {"side": side}))
        return out

    def place_cameras(self) -> None:
        top = TABLE_TOP + self.cfg.ceiling_height
        self.cams["ceiling"].set_pose(np.array([TABLE_CENTER[0], TABLE_CENTER[1] - 0.05, top]),
                                      np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))
        hp, hr = self.robot.link_pose("head_camera_link")
        self.cams["head"].set_pose(hp, hr[:, 2], np.array([0.0, 0.0, 1.0]))

    def render_frame(self, name: str, ambient: float, diffuse: float) -> Frame:
        """The noise-free frame of camera ``name`` (placed), without the bodies it cannot see, its
        backdrop filled in if it covers the frame (the same frame as drawing it)."""
        cam = self.cams[name]
        hidden = list(self.unseen.get(name, ()))
        fill = None
        bd = self.backdrops.get(name)
        if bd is not None and bd.covers(cam.eye, cam.rot, cam.fx, cam.fy, cam.width, cam.height,
                                        floor_z=FLOOR_Z if bd.mode == "cleared" else None):
            colour, z = bd.look(cam.view(), tuple(cam.proj), cam.light(ambient, diffuse))
            hidden.append((bd.body, bd.rgba))
            self.timing["backdrop_frames"] += 1

            def fill(rgb: np.ndarray, zb: np.ndarray) -> None:
                if bd.mode == "depth":  # nothing nearer than the table: table
                    mask = zb > np.float32(z)
                    zb[mask] = z
                else:  # nothing drawn: wall
                    mask = zb >= np.float32(1.0)
                rgb[mask] = colour
        for body, _ in hidden:  # alpha 0: TinyRenderer skips the body (its triangles cost, even hidden)
            p.changeVisualShape(body, -1, rgbaColor=[0, 0, 0, 0], physicsClientId=self.cid)
        try:
            return cam.render(self.cid, ambient, diffuse, fill=fill)
        finally:
            for body, rgba_ in hidden:
                p.changeVisualShape(body, -1, rgbaColor=rgba_, physicsClientId=self.cid)

    def render(self, tick: int) -> list[tuple[CameraInfo, Image]]:
        """(info, image) of every camera (ceiling, head)."""
        return list(self.render_each(tick, tuple(self.cams)))

    def render_each(self, tick: int, order: tuple[str, ...]):  # noqa: ANN201 - a generator
        """(info, image) of each camera in ``order``, each yielded as soon as it is rendered (the
        service publishes it before rendering the next: the frames do not depend on the order)."""
        self.place_cameras()
        amb, dif = self.light.coefficients()
        for name in order:
            cam = self.cams[name]
            t0 = time.thread_time()
            fr = self.render_frame(name, amb, dif)
            fr.rgb = self.noise.apply(fr.rgb, self.seed, name, tick)
            self.timing["render"] += time.thread_time() - t0
            self.timing["frames"] += 1
            pos, quat = cam.pose()
            info = CameraInfo(tick=tick, stamp=self.sim_time, camera=name, width=cam.width, height=cam.height,
                              fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy, pose=Pose(position=pos, orientation=quat),
                              has_depth=cam.has_depth)
            img = Image(tick=tick, stamp=self.sim_time, camera=name, width=cam.width, height=cam.height,
                        encoding="rgb8", data=fr.rgb.tobytes(),
                        depth_encoding="32FC1" if fr.depth is not None else "",
                        depth=fr.depth.astype("<f4").tobytes() if fr.depth is not None else b"")
            yield info, img

    def truth(self, tick: int) -> SimTruth:
        objs = []
        for o in self.world.objects.values():
            pos, orn = p.getBasePositionAndOrientation(o.body, physicsClientId=self.cid)
            objs.append(TruthObject(name=o.name, cls=o.cls, position=[round(v, 6) for v in pos],
                                    orientation=[round(v, 6) for v in orn], size=list(o.size)))
        held = self.held_names()
        holding = {s: n for s in SIDES if (n := self.grasper.holding(s))}
        ops_in_view = [o for o in self.ops if o.in_view]
        return SimTruth(
            tick=tick, sim_time=round(self.sim_time, 6), light_level=round(self.light.level, 6), objects=objs,
            assembled=len(self.pieces.pieces()), stored=len(self.pieces.stored(held)), verified=len(self.verified),
            in_basket=len(self.pieces.in_basket(held)),
            humans_present=[o.role for o in ops_in_view] + (["helper"] if self.helper.in_view else []),
            thumbs_up=[o.role for o in ops_in_view if o.thumbs_up],
            button_present=bool(self.world.by_class("button")),
            bricks_on_table=len(self.pieces.loose(held)), holding=holding,
        )
