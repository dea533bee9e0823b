"""The skill base: a small state machine advanced once per tick.

Each tick the executive calls :meth:`Skill.step` with that tick's observation; the
skill checks whether the motion it commanded last tick arrived (the robot side moves
the arm toward the commanded joint targets during the tick), advances its phase and
returns the commands of this tick. Every skill has a timeout in ticks, and turns
"no IK solution" and "object not perceived" into a failure with the reason.
"""

from __future__ import annotations

from typing import Any, ClassVar

import msgspec
import numpy as np

from motive.messages import PerceivedObject
from services.policies.kinematics import ArmKinematics, IKError
from services.policies.types import Action, Observation, StepResult


class SkillConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """Geometry and timing shared by the skills (metres, ticks)."""

    approach_height: float = 0.12  # pre-grasp height of the tool above the object's top
    carry_height: float = 0.14  # tool height above the highest point it carries over
    lift_height: float = 0.14  # lift after a grasp, above the grasp point
    grasp_depth: float = 0.5  # grasp the object at this fraction of its height below its top
    min_tool_z_above_table: float = 0.012  # the fingertips never go lower than this above the table
    occlusion_radius: float = 0.10  # m: an object this close (xy) to the tool may be hidden by the arm
    arrive_tol: float = 0.015  # a motion arrived when the tool is this close to its target
    phase_ticks: int = 3  # a motion that has not arrived this many ticks after its last step is accepted as is
    fine_velocity: bool = True  # fine steps as synchronized joint velocities (see Action.mode)
    fine_step: float = 0.04  # m per tick near objects (descend, lift, lower, push, press)
    max_offset: float = 0.03  # m: largest correction of a target the arm settles short of
    free_step: float = 0.15  # m per tick in free space (approach, carry, retreat)
    speed: float = 0.7  # fraction of the joint velocity limits
    close_ticks: int = 2  # ticks to wait for holding after closing the gripper
    grasp_retries: int = 1  # re-approach after a missed grasp
    push_step: float = 0.05  # m of push per tick
    push_clearance: float = 0.05  # start a push this far behind the object's near face
    push_height: float = 0.01  # tool (fingertip) height above the table while pushing: contact low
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


class SkillError(Exception):
    """A skill cannot go on; the message is the reason reported on policies/status."""


class Skill:
    """Base class: subclasses set ``name`` and implement :meth:`_step`."""

    name: ClassVar[str] = "skill"
    needs_holding: ClassVar[bool | None] = None  # True: needs a held piece; False: a free gripper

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

    # --- helpers --------------------------------------------------------------------
    def set_phase(self, phase: str) -> None:
        self.phase = phase
        self.phase_ticks = 0
        self.target = None
        self.target_q = None

    def move(self, obs: Observation, pos: np.ndarray | list[float], gripper: str | None = None,
             speed: float | None = None, fine: bool = False) -> Action:
        """Command the tool towards ``pos`` (gripper pointing down), along a straight line.

        The robot side moves each joint at its own rate, so a long joint-space move is a
        curve in Cartesian space; the line is cut into steps of at most ``fine_step`` (near
        objects) or ``free_step`` m, one per tick, each solved by IK from the current posture.
        """
        pos = np.asarray(pos, dtype=float)
        step = self.cfg.fine_step if fine else self.cfg.free_step
        if self.target is None or float(np.linalg.norm(self.target - pos)) > 1e-4:
            self.target = pos
            self.phase_budget = int(np.ceil(float(np.linalg.norm(pos - obs.tool)) / step)) + self.cfg.phase_ticks
            self._offset = np.zeros(3)
            self._same = 0
        d = pos - obs.tool
        n = float(np.linalg.norm(d))
        goal = pos if n <= step else obs.tool + d / n * step
        self._same = getattr(self, "_same", 0) + 1 if n <= step else 0
        if self._same >= 2 and obs.tool_speed < 0.005 and n > self.cfg.arrive_tol * 0.5:
            # the arm settled short of the target (sag under load, contact): aim past it
            self._offset = np.clip(self._offset + d, -self.cfg.max_offset, self.cfg.max_offset)
        seed = self.target_q if self.target_q is not None else obs.q
        res = self.kin.ik(goal + (self._offset if n <= step else 0.0),
                          float(self.params.get("yaw", 0.0)), seed=seed)
        self.target_q = res.q
        return Action(arm=res.q, speed=speed or self.cfg.speed, gripper=gripper, tool_target=goal,
                      mode="velocity" if fine and self.cfg.fine_velocity else "position")

    def arrived(self, obs: Observation) -> bool:
        """The current motion reached its target (or ran out of its tick budget, then accepted)."""
        if self.target is None:
            return True
        close = float(np.linalg.norm(obs.tool - self.target)) < self.cfg.arrive_tol
        return close or self.phase_ticks > getattr(self, "phase_budget", self.cfg.phase_ticks)

    def hold(self, obs: Observation, gripper: str | None = None) -> Action:
        return Action(arm=obs.q.copy(), speed=self.cfg.speed, gripper=gripper, tool_target=obs.tool.copy())

    def table_z(self, obj: PerceivedObject) -> float:
        """Table height under an object: its visible top minus its height."""
        return float(obj.position[2] - obj.size[2])

    def find(self, obs: Observation, cls: str, track_id: int = -1) -> PerceivedObject | None:
        """The object by track id, else the nearest of its class."""
        if track_id >= 0:
            o = obs.track(track_id)
            if o is not None:
                return o
        return obs.nearest(cls)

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
