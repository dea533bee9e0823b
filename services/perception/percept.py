"""One tick's inputs to one Percept: frame validation and the whole pipeline, no bus.

``PerceptionCore.step`` is what the service calls on every tick and what the tests and the
benchmark call directly. A frame it cannot use raises nothing: the reason is recorded in
``errors`` (counted per reason) and the source is reported stale; the last good result of
that camera is kept. A camera passed as None (no new frame) keeps its last result too;
the caller decides when a source is stale by its age.
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from dataclasses import dataclass, field

import cv2
import numpy as np

from motive.messages import (
    CameraInfo,
    Clock,
    GripperState,
    Image,
    JointState,
    PerceivedHuman,
    PerceivedObject,
    Percept,
    RangeState,
)
from services.perception import light as lightmod
from services.perception.attention import Attention, Candidate
from services.perception.config import Config
from services.perception.detectors import (
    PIECES,
    GraspMemory,
    SceneObject,
    compose,
    counts,
    membership,
)
from services.perception.humans import Human, HumanDetector, PresenceMemory
from services.perception.kinematics import ARM_JOINTS, Kinematics, tip_link
from services.perception.objects import CameraModel, ObjectDetector
from services.perception.occlusion import SceneMemory
from services.perception.tracking import Tracker

log = logging.getLogger("perception")
SIDES = ("left", "right")

# every scalar of docs/contract.md section 4, in its order
SCALARS = (
    "light", "operating_time", "motor_effort", "human_present", "verifier_present",
    "collector_present", "helper_present", "thumbs_up", "holding", "gripper_free", "piece_in_gripper",
    "assembled_in_gripper", "assembled", "in_storage", "pieces_in_storage",
    "piece_in_assembly_area", "pieces_in_basket", "basket_present", "bricks_on_table",
    "button_present", "gripper_speed", "focus_distance", "focus_angle", "range",
    "object_between_pads", "gripper_towards_human", "brick_to_assemble",
)


class FrameError(ValueError):
    """A camera frame that cannot be used; ``reason`` is a short counter name."""

    def __init__(self, camera: str, reason: str, detail: str) -> None:
        self.camera, self.reason, self.detail = camera, reason, detail
        super().__init__(f"camera '{camera}': {reason}: {detail}")


def decode_frame(
    img: Image, info: CameraInfo | None, want_depth: bool, width: int = 0, height: int = 0
) -> tuple[np.ndarray, np.ndarray | None]:
    """(rgb HxWx3 uint8, depth HxW float32 or None); raises FrameError naming the fault."""
    cam = img.camera
    if info is None:
        raise FrameError(cam, "no_camera_info", "no CameraInfo received for this camera")
    if (img.width, img.height) != (info.width, info.height):
        raise FrameError(
            cam, "size_mismatch",
            f"image {img.width}x{img.height} but camera info {info.width}x{info.height}",
        )
    if (width and img.width != width) or (height and img.height != height):
        raise FrameError(cam, "wrong_size", f"image {img.width}x{img.height}, expected {width}x{height}")
    if img.width <= 0 or img.height <= 0:
        raise FrameError(cam, "wrong_size", f"image {img.width}x{img.height}")
    if info.fx <= 0 or info.fy <= 0:
        raise FrameError(cam, "bad_camera_info", f"focal lengths fx={info.fx} fy={info.fy}")
    if img.encoding == "rgb8":
        n = img.width * img.height * 3
        if len(img.data) != n:
            raise FrameError(cam, "corrupt", f"rgb8 data has {len(img.data)} bytes, expected {n}")
        rgb = np.frombuffer(img.data, dtype=np.uint8).reshape(img.height, img.width, 3)
    elif img.encoding in ("jpeg", "png"):
        bgr = cv2.imdecode(np.frombuffer(img.data, dtype=np.uint8), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FrameError(cam, "corrupt", f"{img.encoding} data does not decode")
        if bgr.shape[:2] != (img.height, img.width):
            raise FrameError(cam, "size_mismatch", f"decoded {bgr.shape[1]}x{bgr.shape[0]}")
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    else:  # pragma: no cover - the schema restricts encodings
        raise FrameError(cam, "wrong_encoding", f"encoding {img.encoding!r}")
    depth = None
    if want_depth:
        if img.depth_encoding != "32FC1":
            raise FrameError(cam, "no_depth", f"depth encoding {img.depth_encoding!r}, expected 32FC1")
        n = img.width * img.height * 4
        if len(img.depth) != n:
            raise FrameError(cam, "depth_size_mismatch", f"depth has {len(img.depth)} bytes, expected {n}")
        depth = np.frombuffer(img.depth, dtype="<f4").reshape(img.height, img.width)
        ok = np.isfinite(depth) & (depth > 0)
        if ok.mean() < 0.5:
            raise FrameError(cam, "corrupt", f"only {ok.mean():.0%} of depth pixels are valid")
    return rgb, depth


@dataclass
class Inputs:
    """Everything one tick may use; any item may be missing (None)."""

    clock: Clock
    ceiling: Image | None = None
    ceiling_info: CameraInfo | None = None
    head: Image | None = None
    head_info: CameraInfo | None = None
    joints: JointState | None = None
    grippers: dict[str, GripperState] = field(default_factory=dict)
    ranges: dict[str, RangeState] = field(default_factory=dict)


class PerceptionCore:
    """The perception pipeline with its state (tracks, focus, grasp memory, last results)."""

    def __init__(self, cfg: Config, kin: Kinematics | None = None) -> None:
        self.cfg = cfg
        self.kin = kin or Kinematics(cfg.urdf_path or None)
        self.objects = ObjectDetector(cfg.objects)
        self.humans = HumanDetector(cfg.humans)
        self.presence = PresenceMemory(cfg.humans.keep_frames)
        self.tracker = Tracker(cfg.tracking)
        self.attention = Attention(cfg.attention)
        self.grasp = GraspMemory(cfg.held_radius, cfg.same_piece_xy)
        self.memory = SceneMemory(cfg.occlusion_margin, cfg.region_keep, cfg.region_cover_above,
                                  cfg.objects.assembled_xy_tol, tuple(cfg.keep_placed_in),
                                  cfg.place_empty, cfg.same_piece_xy,
                                  math.sqrt(cfg.objects.classes["orange_brick"].footprint) or 0.04)
        self._count_history: dict[str, deque[float]] = {}
        self._counted: dict[str, set[int]] = {}  # track ids each held count counted last frame
        self._singles = {n for n, c in cfg.objects.classes.items() if c.single}
        self.errors: Counter[str] = Counter()
        self.counts: Counter[str] = Counter()  # how often a path was taken (head_searched_ahead)
        self._cams: dict[str, CameraModel] = {}
        self._scene: list[SceneObject] = []
        self._people: list[Human] = []
        self._people_cam: CameraModel | None = None
        self._light = 0.0
        self._scene_scalars: dict[str, float] = {}
        self.timings: dict[str, float] = {}
        # (head Image, its CameraInfo, humans) found ahead of the tick (detect_humans), or None
        self.head_ahead: tuple[Image, CameraInfo, list[Human]] | None = None

    def detect_humans(self, img: Image, info: CameraInfo, detector: HumanDetector) -> list[Human]:
        """The humans of a head frame, as :meth:`step` finds them (raises FrameError), with a
        detector of the caller's (the service runs this ahead of the tick in a thread of its
        own and puts ``(img, info, humans)`` in ``head_ahead``, which ``step`` then uses for
        that very frame: the same result, off the tick's critical path)."""
        rgb, _ = decode_frame(img, info, False, self.cfg.width, self.cfg.height)
        return detector.detect(rgb)

    def _camera(self, info: CameraInfo) -> CameraModel:
        m = self._cams.get(info.camera)
        key = (
            info.width, info.height, info.fx, info.fy, info.cx, info.cy,
            tuple(info.pose.position), tuple(info.pose.orientation),
        )
        if m is None or m.key != key:
            m = CameraModel.from_info(info)
            self._cams[info.camera] = m
        return m

    def _frame(self, name: str, img: Image | None, info: CameraInfo | None, depth: bool):
        if img is None:
            return None
        try:
            rgb, d = decode_frame(img, info, depth, self.cfg.width, self.cfg.height)
        except FrameError as exc:
            self.errors[f"{name}:{exc.reason}"] += 1
            log.warning("skipped frame of tick %d: %s", img.tick, exc)
            return None
        return rgb, d

    # --- proprioception -------------------------------------------------------
    def _arm(self, js: JointState | None) -> tuple[dict[str, np.ndarray], float, float]:
        """(tips per side, primary tip speed, motor effort)."""
        if js is None:
            return {}, 0.0, 0.0
        q = dict(zip(js.names, js.position, strict=False))
        qd = dict(zip(js.names, js.velocity, strict=False))
        tips = {s: self.kin.pose(tip_link(s), q)[:3, 3] for s in SIDES}
        speed = float(np.linalg.norm(self.kin.velocity(tip_link(self.cfg.primary), q, qd)))
        effort = 0.0
        for name, e in zip(js.names, js.effort, strict=False):
            if name.split("_", 1)[-1] in ARM_JOINTS and name.split("_", 1)[0] in SIDES:
                lim = self.kin.effort_limit(name)
                if lim > 0:
                    effort = max(effort, abs(e) / lim)
        return tips, speed, min(1.0, effort)

    HELD_COUNTS = {"pieces_in_storage": "storage_area", "pieces_in_basket": "basket"}

    def _hold_counts(self, s: dict[str, float], scene: list[SceneObject], holding: bool) -> None:
        """Each of ``HELD_COUNTS`` becomes its largest value over the last frames (config),
        unless a piece counted there in the last frame is the one the hand holds now: a piece
        taken out shows at once (it showed ``count_hold_frames`` - 1 frames late, 2 ticks of a
        stored count one too high at every grasp in the storage area)."""
        for k, region in self.HELD_COUNTS.items():
            h = self._count_history.setdefault(k, deque(maxlen=max(1, self.cfg.count_hold_frames)))
            if holding and self.grasp.held_id in self._counted.get(k, ()):
                h.clear()
            self._counted[k] = {
                o.track_id for o in scene
                if o.cls == "assembled_piece" and not o.held and o.inside == region
            }
            h.append(s[k])
            s[k] = max(h)
        s["in_storage"] = float(s["pieces_in_storage"] > 0)

    # --- the tick -------------------------------------------------------------
    def step(self, inp: Inputs, stale: list[str] | None = None, before_head=None) -> Percept:  # noqa: ANN001
        """The percept of ``inp``. ``before_head``: called once the ceiling frame is done, before
        the head frame's humans are taken (the service waits there for its search ahead, which
        so runs beside the ceiling pipeline; nothing of the ceiling part depends on it)."""
        cfg = self.cfg
        stale = list(stale or [])
        tips, speed, effort = self._arm(inp.joints)
        if inp.joints is None and "joints" not in stale:
            stale.append("joints")
        grip = inp.grippers.get(cfg.primary)
        holding = bool(grip and grip.holding)
        primary_tip = tips.get(cfg.primary)

        ceiling = self._frame("ceiling", inp.ceiling, inp.ceiling_info, True)
        if inp.ceiling is not None and ceiling is None and "ceiling" not in stale:
            stale.append("ceiling")
        if ceiling is not None:
            cam = self._camera(inp.ceiling_info)
            rgb, depth = ceiling
            blobs, stats = self.objects.detect(rgb, depth, cam)
            scene = compose(blobs, cfg.objects)
            if cfg.keep_occluded:
                z = self.objects.last_z
                scene = self.memory.regions_fix(scene, cam, z, stats["table_z"], self._singles)
            ids = self.tracker.update([o.cls for o in scene], [o.position for o in scene])
            for o, i in zip(scene, ids, strict=True):
                o.track_id = i
            live = [(t.track_id, t.cls, t.position) for t in self.tracker.tracks.values()]
            new = {t.track_id for t in self.tracker.tracks.values() if t.age == 1}
            self.grasp.update(holding, primary_tip, scene, live, new)
            self._light = lightmod.estimate(lightmod.brightness(stats, cfg.light.source), cfg.light)
            if cfg.keep_occluded:
                scene = self.memory.carry(
                    scene, self.tracker, cam, depth, self.grasp.held_id, holding, primary_tip,
                    stats["table_z"], dark=self._light < cfg.keep_in_dark_below,
                )
            membership(scene)
            self._scene = scene
        else:
            # no new frame: keep the last scene; the gripper state still moves on
            live = [(t.track_id, t.cls, t.position) for t in self.tracker.tracks.values()]
            for o in self._scene:
                o.held = False
            self.grasp.update(holding, primary_tip, self._scene, live)
        scene = self._scene
        s = counts(scene, holding, self.grasp.held_cls)
        self._hold_counts(s, scene, holding)

        if before_head is not None:
            before_head()
        pre = self.head_ahead
        if inp.head is not None and pre is not None and pre[0] is inp.head and pre[1] is inp.head_info:
            # the same frame and info, decoded and searched ahead of the tick (detect_humans)
            self.counts["head_searched_ahead"] += 1
            self._people = self.presence.update(pre[2])
            self._people_cam = self._camera(inp.head_info)
        else:
            head = self._frame("head", inp.head, inp.head_info, False)
            if head is not None:
                self._people = self.presence.update(self.humans.detect(head[0]))
                self._people_cam = self._camera(inp.head_info)
            elif inp.head is not None and "head" not in stale:
                stale.append("head")
        people = self._people

        # objects with distance and angle from each gripper tip
        objects: list[PerceivedObject] = []
        cands: list[Candidate] = []
        for o in scene:
            dist, ang = {}, {}
            for side, tip in tips.items():
                d = o.position - tip
                dist[side] = float(np.linalg.norm(d))
                ang[side] = float(math.atan2(d[1], d[0]))
            objects.append(
                PerceivedObject(
                    track_id=o.track_id, cls=o.cls, position=[float(v) for v in o.position],
                    size=[float(v) for v in o.size], distance=dist, angle=ang, pixels=o.pixels,
                )
            )
            t = self.tracker.tracks.get(o.track_id)
            cands.append(
                Candidate(
                    o.track_id, o.cls, dist.get(cfg.primary, cfg.far),
                    cfg.objects.classes.get(o.cls).graspable if o.cls in cfg.objects.classes
                    else o.cls in PIECES,
                    age=t.age if t else 1, moved=t.moved if t else 0.0, held=o.held,
                )
            )
        focus = self.attention.select(cands)
        fobj = next((o for o in objects if o.track_id == focus), None)

        humans = []
        for h in people:
            bearing = 0.0
            if self._people_cam is not None:
                r = self._people_cam.ray(h.u, h.v)
                bearing = float(math.atan2(r[1], r[0]))
            humans.append(PerceivedHuman(badge_id=h.badge_id, role=h.role, thumbs_up=h.thumbs_up, bearing=bearing))

        rng = inp.ranges.get(cfg.primary)
        if grip is None and f"gripper_{cfg.primary}" not in stale:
            stale.append(f"gripper_{cfg.primary}")
        if rng is None and f"range_{cfg.primary}" not in stale:
            stale.append(f"range_{cfg.primary}")
        s.update(
            light=self._light,
            operating_time=float(inp.clock.sim_time),
            motor_effort=effort,
            human_present=float(bool(humans)),
            verifier_present=float(any(h.role == "verifier" for h in humans)),
            collector_present=float(any(h.role == "collector" for h in humans)),
            helper_present=float(any(h.role == "helper" for h in humans)),
            thumbs_up=float(any(h.thumbs_up for h in humans)),
            gripper_speed=speed,
            focus_distance=fobj.distance.get(cfg.primary, cfg.far) if fobj else cfg.far,
            focus_angle=fobj.angle.get(cfg.primary, 0.0) if fobj else 0.0,
            range=float(rng.distance) if rng else float(cfg.far),
            object_between_pads=float(bool(rng and rng.object_between_pads)),
            gripper_towards_human=float(
                primary_tip is not None
                and primary_tip[0] >= cfg.towards_min_x
                and primary_tip[2] >= cfg.towards_min_z
            ),
        )
        scalars = {k: float(s[k]) for k in SCALARS}
        return Percept(
            tick=inp.clock.tick, stamp=float(inp.clock.sim_time), scalars=scalars,
            objects=objects, humans=humans, focus=focus, stale=sorted(stale),
        )
