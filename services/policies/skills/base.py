"""The skill base: a small state machine advanced once per tick.

Each tick the executive calls :meth:`Skill.step` with that tick's observation; the
skill checks whether the motion it commanded last tick arrived (the robot side moves
the arm toward the commanded joint targets during the tick), advances its phase and
returns the commands of this tick. Every skill has a timeout in ticks, and turns
"no IK solution" and "object not perceived" into a failure with the reason.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import msgspec
import numpy as np

from motive.messages import PerceivedObject
from motive.regions import area_containing
from services.policies.kinematics import ArmKinematics, IKError
from services.policies.types import Action, Observation, StepResult


class SkillConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """Geometry and timing shared by the skills (metres, ticks)."""

    approach_height: float = 0.06  # pre-grasp / pre-place height of the tool above the object's top
    carry_height: float = 0.14  # tool height above the highest point it carries over
    lift_height: float = 0.10  # lift after a grasp, above the grasp point (the carry goes higher)
    grasp_depth: float = 0.5  # grasp the object at this fraction of its height below its top
    min_tool_z_above_table: float = 0.012  # the fingertips never go lower than this above the table
    occlusion_radius: float = 0.10  # m: an object this close (xy) to the tool may be hidden by the arm
    arrive_tol: float = 0.015  # a motion arrived when the tool is this close to its target
    phase_ticks: int = 3  # a motion that has not arrived this many ticks after its last step is accepted as is
    fine_velocity: bool = True  # fine steps as synchronized joint velocities (see Action.mode)
    fine_step: float = 0.12  # m: longest step per tick near objects (descend, lift, lower, press)
    min_step: float = 0.04  # m: a step is never cut shorter than this
    line_tol: float = 0.004  # m: largest deviation of a fine step's joint-space path from the straight line
    free_step: float = 0.50  # m: longest step per tick in free space (approach, carry, retreat)
    free_dip: float = 0.02  # m: a free move's path may not dip more than this below its lower end
    tick_fill: float = 0.7  # fraction of the tick the slowest joint may need for a step at the commanded speed
    max_offset: float = 0.03  # m: largest correction of a target the arm settles short of
    speed: float = 0.7  # fraction of the joint velocity limits
    close_ticks: int = 2  # ticks to wait for holding after closing the gripper
    grasp_retries: int = 1  # re-approach after a missed grasp
    push_step: float = 0.05  # m of push per tick
    push_clearance: float = 0.05  # start a push this far behind the object's near face
    push_height: float = 0.01  # tool (fingertip) height above the table while pushing: contact low
    # to the ready pose from lower than this above the table, straight up first (:meth:`Skill.to_ready`)
    ready_lift: float = 0.10
    # the skills guided by the ceiling camera (grasp, put, push, press, show) cannot act below
    # this ambient light (perception's `light` estimate): they fail with "too dark". The
    # authors' code has the same rule (actions need more than 20 lux); it is what makes a
    # robot whose task outranks its energy drive unable to go on once the light runs out
    # (Fig. 9, cases c, d, f). Asking for help and setting a held piece down need no sight.
    min_light: float = 0.15
    look_pose: list[float] = msgspec.field(default_factory=lambda: [0.40, -0.50, 0.05])  # tool: arm out of the camera's view
    push_contact: float = 0.034  # m from the tool centre to the pushed face at the end (incl. the slide)
    push_tol: float = 0.04  # a push succeeded when the object is this close to its destination
    press_depth: float = 0.012  # tool below the button's top while pressing
    show_pose: list[float] = msgspec.field(default_factory=lambda: [0.62, -0.18, 0.32])  # tool, base frame
    show_ticks: int = 2  # ticks the piece is held towards the human
    release_clearance: float = 0.012  # gap between the held piece and what it is put on
    timeout: dict[str, int] = msgspec.field(
        default_factory=lambda: {
            "grasp_object": 24, "put_object_in": 20, "push_object": 26, "show_object": 32,
            "press_object": 16, "ask_nicely": 12, "set_down": 12, "safe_pose": 4,
        }
    )


def in_area(obs: Observation, o: PerceivedObject) -> str:
    """The area (storage, assembly, basket) whose footprint holds the object's centre, or ''
    (:func:`motive.regions.area_containing`, the definition perception's scalars use)."""
    return area_containing(
        o.position, ((a.cls, a.position, a.size) for a in obs.objects() if a.track_id != o.track_id)
    )


class SkillError(Exception):
    """A skill cannot go on; the message is the reason reported on policies/status."""


class Skill:
    """Base class: subclasses set ``name`` and implement :meth:`_step`."""

    name: ClassVar[str] = "skill"
    needs_holding: ClassVar[bool | None] = None  # True: needs a held piece; False: a free gripper
    needs_sight: ClassVar[bool] = True  # guided by the camera: fails below ``SkillConfig.min_light``

    def __init__(self, kin: ArmKinematics, cfg: SkillConfig, params: dict[str, Any] | None = None) -> None:
        self.kin = kin
        self.cfg = cfg
        self.params = dict(params or {})
        self.phase = "start"
        self.ticks = 0
        self.phase_ticks = 0
        self.target: np.ndarray | None = None  # Cartesian target of the current motion
        self.target_q: np.ndarray | None = None
        self.timeout = int(self.params.get("timeout", cfg.timeout.get(self.name, 20)))
        self.held: dict[str, Any] = {}  # what a grasp picked (cls, size), for put/show
        self.finished = False

    # --- the tick -----------------------------------------------------------------
    def step(self, obs: Observation) -> StepResult:
        """Advance once; never raises (failures come back as a StepResult)."""
        if self.finished:
            return StepResult(Action(), self.phase, "failure", "stepped after it finished")
        self.ticks += 1
        self.phase_ticks += 1
        if self.ticks > self.timeout:
            return self._end(StepResult(Action(), self.phase, "failure",
                                        f"timeout after {self.timeout} ticks in phase {self.phase}"))
        light = obs.scalar("light", 1.0)
        if self.needs_sight and light < self.cfg.min_light:
            return self._end(StepResult(Action(), self.phase, "failure",
                                        f"too dark to see: light {light:.2f} < {self.cfg.min_light:.2f}"))
        try:
            res = self._step(obs)
        except IKError as exc:
            res = StepResult(Action(), self.phase, "failure", str(exc))
        except SkillError as exc:
            res = StepResult(Action(), self.phase, "failure", str(exc))
        if res.result != "running":
            self._end(res)
        res.progress = 1.0 if res.result == "success" else min(0.99, res.progress or self.progress())
        return res

    def _end(self, res: StepResult) -> StepResult:
        self.finished = True
        return res

    def _step(self, obs: Observation) -> StepResult:
        raise NotImplementedError

    def progress(self) -> float:
        return min(0.99, self.ticks / max(1, self.timeout))

    def atomic(self) -> bool:
        """True while the skill is in a phase that must complete before a switch (closing)."""
        return False

    def atomic_within_drive(self) -> bool:
        """True while the skill is in a phase that must complete before a switch to another
        goal of the same drive; a goal of another drive interrupts it as usual."""
        return False

    # --- helpers --------------------------------------------------------------------
    def set_phase(self, phase: str) -> None:
        self.phase = phase
        self.phase_ticks = 0
        self.target = None
        self.target_q = None

    def move(self, obs: Observation, pos: np.ndarray | list[float], gripper: str | None = None,
             speed: float | None = None, fine: bool = False) -> Action:
        """Command the tool towards ``pos`` (gripper pointing down), as far as one tick allows.

        Fine moves (near objects) are sent as synchronized joint velocities, so the tool
        follows the joint-space line; the step is the longest (<= ``fine_step``) whose
        joint-space path stays within ``line_tol`` of the straight Cartesian line. Free
        moves are position targets (each joint ramps at its own rate): the longest step
        (<= ``free_step``) whose predicted path does not dip below its lower end. Both are
        cut so that the slowest joint needs at most ``tick_fill`` of the tick at ``speed``.
        """
        pos = np.asarray(pos, dtype=float)
        speed = speed or self.cfg.speed
        if self.target is None or float(np.linalg.norm(self.target - pos)) > 1e-4:
            self.target = pos
            self._offset = np.zeros(3)
            self._same = 0
            self.phase_budget = self.cfg.phase_ticks + 1
        d = pos - obs.tool
        n = float(np.linalg.norm(d))
        if n > 1e-6 and getattr(self, "_same", 0) >= 1 and obs.tool_speed < 0.005 and n > self.cfg.arrive_tol * 0.5:
            # the arm settled short of the target (sag under load, contact): aim past it
            self._offset = np.clip(self._offset + d, -self.cfg.max_offset, self.cfg.max_offset)
        yaw = float(self.params.get("yaw", 0.0))
        seed = self.target_q if self.target_q is not None else obs.q
        length = min(n, self.cfg.fine_step if fine else self.cfg.free_step)
        while True:
            whole = length >= n - 1e-9
            goal = pos if whole else obs.tool + d / n * length
            try:
                res = self._ik(goal + (self._offset if whole else 0.0), yaw, seed, obs.q, speed)
            except IKError:
                if not (whole and np.any(self._offset)):
                    raise
                # aiming past the target left the reach (the arm stalled against something
                # near the edge of the workspace): aim at the target itself
                self._offset = np.zeros(3)
                res = self._ik(goal, yaw, seed, obs.q, speed)
            if length <= self.cfg.min_step or self._feasible(obs, res.q, goal, speed, fine):
                break
            length = max(self.cfg.min_step, length / 2)
        self._same = getattr(self, "_same", 0) + 1 if whole else 0
        if not whole:
            self.phase_budget = self.phase_ticks + self.cfg.phase_ticks + 1
        self.target_q = res.q
        return Action(arm=res.q, speed=speed, gripper=gripper, tool_target=goal,
                      mode="velocity" if fine and self.cfg.fine_velocity else "position")

    def _ik(self, goal: np.ndarray, yaw: float, seed: np.ndarray, q: np.ndarray, speed: float):
        """IK for the tool at ``goal``; the parallel gripper is symmetric, so yaw + pi is the same
        grasp: take whichever needs less joint motion from ``q`` (the wrist never spins half a turn)."""
        rate = self.kin.velocity_limit * speed
        try:
            best = self.kin.ik(goal, yaw, seed=seed)
        except IKError:
            best = None
        if best is not None and float(np.max(np.abs(best.q - q) / rate)) <= 0.5 * self.cfg.tick_fill:
            return best
        try:
            flip = self.kin.ik(goal, yaw + math.pi, seed=seed)
        except IKError:
            if best is None:
                raise
            return best
        if best is None or float(np.max(np.abs(flip.q - q) / rate)) < float(np.max(np.abs(best.q - q) / rate)):
            return flip
        return best

    def _feasible(self, obs: Observation, q1: np.ndarray, goal: np.ndarray, speed: float, fine: bool) -> bool:
        """The step to ``q1`` fits in a tick and its path is straight (fine) or does not dip (free)."""
        q0 = obs.q
        dq = q1 - q0
        rate = self.kin.velocity_limit * speed
        need = float(np.max(np.abs(dq) / rate))
        if need > self.cfg.tick_fill:
            return False
        p0 = obs.tool
        if fine:
            seg = goal - p0
            L2 = float(seg @ seg)
            for s in (0.25, 0.5, 0.75):
                p = self.kin.fk(q0 + s * dq)[0]
                t = float(np.clip((p - p0) @ seg / L2, 0.0, 1.0)) if L2 > 0 else 0.0
                if float(np.linalg.norm(p - (p0 + t * seg))) > self.cfg.line_tol:
                    return False
            return True
        low = min(float(p0[2]), float(goal[2])) - self.cfg.free_dip
        for t in np.linspace(0.0, need, 7)[1:-1]:  # position mode: every joint ramps at its own rate
            q = q0 + np.sign(dq) * np.minimum(np.abs(dq), rate * t)
            if float(self.kin.fk(q)[0][2]) < low:
                return False
        return True

    def arrived(self, obs: Observation) -> bool:
        """The current motion reached its target (or ran out of its tick budget, then accepted)."""
        if self.target is None:
            return True
        close = float(np.linalg.norm(obs.tool - self.target)) < self.cfg.arrive_tol
        return close or self.phase_ticks > getattr(self, "phase_budget", self.cfg.phase_ticks)

    def retreat(self, obs: Observation, up: np.ndarray, reason: str) -> StepResult:
        """The way straight up to ``up`` after a release, with the fingers open: success on
        the tick whose motion reaches it, running while a tick's step falls short. A skill
        that reported success after one short step (4 cm of a 10 cm retreat, the arm near
        a singular wrist) left the open fingers around the piece's top, and the next
        policy's first free move swept it over (Fig. 10 runs, session 6: a piece set down
        before pressing the switch, knocked apart on the way to it)."""
        act = self.move(obs, up, "open", fine=True)
        whole = act.tool_target is not None and float(np.linalg.norm(act.tool_target - up)) < 1e-6
        if whole or self.arrived(obs):
            return self.success(act, reason)
        return self.running(act)

    def to_ready(self, obs: Observation, table_z: float, gripper: str | None = None,
                 speed: float | None = None) -> Action:
        """Towards the ready pose; from low over the table (under ``ready_lift``) straight up
        first. The ready pose's joint motion from low beside a brick swept it 3-24 cm, out of
        the workspace (bootstrap seed 5, session 9: a push learner that lost sight of the
        green brick next to its fingers, then exploration's posture changes)."""
        speed = speed or self.cfg.speed
        up = table_z + self.cfg.ready_lift
        if float(obs.tool[2]) < up - 0.01:
            try:
                return self.move(obs, np.array([obs.tool[0], obs.tool[1], up]), gripper, speed=speed, fine=True)
            except IKError:
                pass  # no straight way up from here: the ready pose's own motion
        return Action(arm=self.kin.ready.copy(), speed=speed, tool_target=self.kin.ready_pos.copy(), gripper=gripper)

    def hold(self, obs: Observation, gripper: str | None = None) -> Action:
        return Action(arm=obs.q.copy(), speed=self.cfg.speed, gripper=gripper, tool_target=obs.tool.copy())

    def table_z(self, obj: PerceivedObject) -> float:
        """Table height under an object: its visible top minus its height."""
        return float(obj.position[2] - obj.size[2])

    def find(self, obs: Observation, cls: str, track_id: int = -1) -> PerceivedObject | None:
        """The object by track id, else the nearest of its class outside the ``avoid_areas`` param."""
        if track_id >= 0:
            o = obs.track(track_id)
            if o is not None:
                return o
        avoid = set(self.params.get("avoid_areas") or ())
        objs = [o for o in obs.objects(cls) if not (avoid and in_area(obs, o) in avoid)]
        if not objs:
            return None
        return min(objs, key=lambda o: float(np.linalg.norm(np.array(o.position[:2]) - obs.tool[:2])))

    def need(self, obs: Observation, cls: str, track_id: int = -1) -> PerceivedObject:
        o = self.find(obs, cls, track_id)
        if o is None:
            raise SkillError(f"object {cls} not perceived")
        return o

    def running(self, action: Action, reason: str = "") -> StepResult:
        return StepResult(action, self.phase, "running", reason)

    def success(self, action: Action, reason: str = "") -> StepResult:
        return StepResult(action, self.phase, "success", reason)

    def failure(self, action: Action, reason: str) -> StepResult:
        return StepResult(action, self.phase, "failure", reason)
