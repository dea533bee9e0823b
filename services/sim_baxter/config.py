"""The sim_baxter service config (defaults = the embedded default; override with --set)."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec


class CameraConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    width: int = 320
    height: int = 240
    fov_deg: float = 45.0  # vertical field of view
    near: float = 0.05  # m
    far: float = 4.0  # m


class SensorNoiseConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """Camera sensor model applied to the rendered RGB frames (services/sim_baxter/sensor_noise.py)."""

    enabled: bool = True  # false: the renderer's noise-free frames
    # DN per photoelectron at the fixed exposure (full scale 255 / gain = 1020 e-)
    gain: Annotated[float, msgspec.Meta(gt=0.0)] = 0.25
    # electrons rms per pixel and channel (x gain = an 11 DN noise floor): calibrated so that
    # perception is unaffected above light ~0.3 and loses the bricks below ~0.1 (docs/perception.md)
    read_noise: Annotated[float, msgspec.Meta(ge=0.0)] = 45.0


class SimConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """sim_baxter: the pybullet Baxter, its world, humans and scenario; the clock master."""

    scenario: str = "bootstrap"  # name under experiments/scenarios/ or a path to a YAML file
    seed: int = 0  # seeds object jitter and random arrival times; sim/reset may change it
    mode: Literal["lockstep", "realtime"] = "lockstep"
    tick_period: float = 1.0  # s of robot time per tick (one cognitive step)
    physics_hz: int = 120  # physics steps per robot second (a multiple of sensor_hz; 240: half the speed, docs/performance.md)
    sensor_hz: int = 10  # joints, grippers, range: samples per robot second
    # the URDF's fixed links merged into the links that carry them: the same robot, a quarter
    # less physics per step (robot.py; false: the 56-link model of sessions 1-4)
    merge_fixed_links: bool = True
    solver_iterations: int = 20  # constraint solver iterations per physics step (50: -27 % physics speed with the arm moving)
    ack_from: list[str] = msgspec.field(default_factory=lambda: ["policies"])  # lockstep acknowledgers
    # lockstep: tick 0 waits (at most ack_timeout) for these services' liveliness as well as the
    # acknowledgers', so that none misses it; a stack lists every service it runs
    start_after: list[str] = msgspec.field(default_factory=list)
    ack_timeout: float = 30.0  # s wall: a missing ack becomes a logged stall, then the tick advances
    ack_republish: float = 3.0  # s wall: republish the current tick while its acks are missing
    watchdog_timeout: float = 5.0  # s robot time without a joint command -> arms hold position
    render: Literal["fast", "full"] = "fast"  # fast: collision shapes as visuals (~25 ms/frame)
    cameras: bool = True  # render and publish camera images
    cull_unseen: bool = True  # leave out of a camera's frame what it cannot see (the floor from the ceiling): same frames, cheaper
    # fill the table (ceiling) and the far wall (head) in instead of rasterising them, while they
    # cover the frame: same frames, ~10 ms less per frame (backdrop.py)
    fill_backdrops: bool = True
    ceiling: CameraConfig = msgspec.field(default_factory=lambda: CameraConfig(fov_deg=45.0))
    ceiling_height: float = 1.0  # m above the table top
    head: CameraConfig = msgspec.field(default_factory=lambda: CameraConfig(fov_deg=50.0))
    camera_noise: SensorNoiseConfig = msgspec.field(default_factory=SensorNoiseConfig)  # RGB, both cameras
    range_max: float = 0.4  # m, hand range sensor
    show_min_x: float = 0.55  # m: a held piece counts as shown to the verifier ahead of this...
    show_min_height: float = 0.25  # m: ...and this high above the table top
    # s: ...for this long without a break (the verifier inspects the piece; a piece swung up
    # for an instant on the way elsewhere is not an inspection). show_object presents for 2 ticks
    show_dwell: float = 1.5
    operators: list[str] | None = None  # roles of the scenario's operators that appear (None: all; Fig. 9 sweep)
    max_ticks: int = 0  # stop after this many ticks (0: run until stopped)
