"""bench/replay_perception.py: a recording's sensors through this checkout's PerceptionCore.

The fast tests record a few ticks of an in-process simulator (operators arriving at once, so
the head camera's humans count) with the project's Recorder over a bare router, the percepts
made by a PerceptionCore fed as the service feeds it; the last one replays a real stack run
(30 ticks of the operational experiment, about 15 s).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from motive import keys as K
from motive.config import ConfigError
from motive.messages import Clock
from motive.recorder import Recorder
from motive.testing import running_stack
from services.perception.config import Config
from services.perception.percept import SCALARS, SIDES, Inputs, PerceptionCore
from tests.sim_baxter.helpers import write_scenario

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "bench"))
import replay_perception as rp  # noqa: E402

TICKS = 6
HIDE_ORANGE = "objects.classes.orange_brick.min_pixels=1000000"  # no blob is that big


def _record(out: Path, tmp: Path) -> None:
    """TICKS ticks of the operational world, the verifier and collector arriving at tick 1."""
    from services.sim_baxter.config import SimConfig
    from services.sim_baxter.scenario import load_scenario
    from services.sim_baxter.sim import Sim

    sc = load_scenario(
        write_scenario(
            tmp,
            "operational",
            operators=[
                {
                    "role": "verifier",
                    "arrive": {"min": 1, "max": 1},
                    "max_stay": 50,
                    "min_shown": 1,
                },
                {
                    "role": "collector",
                    "arrive": {"min": 1, "max": 1},
                    "max_stay": 50,
                    "basket_target": 3,
                },
            ],
        )
    )
    sim = Sim(SimConfig(scenario="operational"), sc)
    core = PerceptionCore(Config())
    sent = 0
    with (
        running_stack(tmp / "stack") as stack,
        stack.bus("rec") as rbus,
        Recorder(rbus, out) as rec,
        stack.bus("robot") as bus,
    ):
        time.sleep(0.3)  # the recorder's subscription reaches the router

        def put(kd, msg, **params) -> None:  # noqa: ANN001
            nonlocal sent
            bus.publish(kd, msg, lossless=True, **params)
            sent += 1

        for tick in range(TICKS):
            inp = Inputs(clock=None)  # type: ignore[arg-type]  # set below
            for _ in range(sim.samples_per_tick if tick else 1):
                if tick:
                    sim.sample()
                for kind, msg, params in sim.proprio(tick):  # the tick's last sample counts
                    put(
                        {"joints": K.JOINTS, "gripper": K.GRIPPER, "range": K.RANGE}[kind],
                        msg,
                        **params,
                    )
                    if kind == "joints":
                        inp.joints = msg
                    else:
                        getattr(inp, f"{kind}s")[params["side"]] = msg
            if tick:
                sim.end_tick()
            for info, img in sim.render_each(tick, ("head", "ceiling")):
                put(K.CAMERA_INFO, info, camera=info.camera)
                put(K.CAMERA_IMAGE, img, camera=img.camera)
                setattr(inp, img.camera, img)
                setattr(inp, f"{img.camera}_info", info)
            put(K.SIM_TRUTH, sim.truth(tick))
            inp.clock = Clock(
                tick=tick,
                sim_time=sim.sim_time,
                wall_time=time.time(),
                mode="lockstep",
                tick_period=1.0,
            )
            put(K.CLOCK, inp.clock)
            put(K.PERCEPT, core.step(inp))
            deadline = time.monotonic() + 20  # lockstep: tick k+1 only once k is in
            while rec.stats.received < sent and time.monotonic() < deadline:
                time.sleep(0.02)
            sim.tick = tick + 1
    sim.close()
    assert rec.stats.received == sent and rec.stats.dropped == 0, rec.stats.summary()
    assert set(SIDES) <= set(inp.grippers)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    tmp = tmp_path_factory.mktemp("replay")
    out = tmp / "run.mcap"
    _record(out, tmp)
    yield out


@pytest.fixture(scope="module")
def replayed(recording: Path) -> rp.Replay:
    return rp.replay(recording)


@pytest.mark.multiprocess
def test_the_replay_reproduces_every_recorded_scalar(replayed: rp.Replay) -> None:
    assert sorted(replayed.replayed) == list(range(TICKS))
    assert sorted(replayed.recorded) == sorted(replayed.truth) == list(range(TICKS))
    # the recording exercises the head camera and the scene: humans seen, bricks counted
    rec = replayed.recorded
    assert any(rec[k]["verifier_present"] == 1.0 for k in rec), (
        "no human seen: the head path is untested"
    )
    assert all(rec[k]["bricks_on_table"] >= 1.0 for k in rec)
    rows = rp.compare(replayed)
    assert [r.scalar for r in rows] == list(SCALARS)
    changed = {r.scalar: r.diffs[:3] for r in rows if r.equal != TICKS or r.ticks != TICKS}
    assert not changed, changed
    assert not replayed.errors


@pytest.mark.multiprocess
def test_an_override_changes_the_replay_and_the_table_shows_it_broke_ticks(
    recording: Path, replayed: rp.Replay, capsys: pytest.CaptureFixture[str]
) -> None:
    hidden = rp.replay(recording, [HIDE_ORANGE])
    assert hidden.config.objects.classes["orange_brick"].min_pixels == 1000000
    rows = {r.scalar: r for r in rp.compare(hidden)}
    bricks = rows["bricks_on_table"]
    assert bricks.equal == 0 and bricks.first_diff == 0  # the orange brick is never seen
    assert all(b == a - 1 for _, a, b, _ in bricks.diffs), bricks.diffs
    base = {r.scalar: r for r in rp.compare(replayed)}["bricks_on_table"]
    assert bricks.wrong_replayed == base.wrong_replayed + bricks.broken and bricks.broken > 0
    assert rows["verifier_present"].equal == TICKS  # the head camera is not concerned

    # the command line: the same numbers in the table, the changed ticks listed
    assert rp.main([str(recording), "--set", HIDE_ORANGE, "--show", "2"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("bricks_on_table "))
    assert line.split()[:4] == ["bricks_on_table", str(TICKS), "0", "0"], line
    assert f"{bricks.wrong_recorded} -> {bricks.wrong_replayed}" in line
    assert "bricks_on_table, differs (tick: recorded -> replayed): 0: " in out


@pytest.mark.multiprocess
def test_a_tick_range_keeps_the_state_of_the_ticks_before(
    recording: Path, replayed: rp.Replay
) -> None:
    part = rp.replay(recording, ticks=(2, 4))
    assert sorted(part.replayed) == [2, 3, 4] and sorted(part.recorded) == [2, 3, 4]
    assert {k: part.replayed[k] for k in part.replayed} == {
        k: replayed.replayed[k] for k in (2, 3, 4)
    }


@pytest.mark.multiprocess
def test_a_bad_override_names_the_field(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ConfigError, match="no_such_field"):
        rp.replay(recording, ["no_such_field=1"])
    with pytest.raises(ConfigError, match="count_hold_frames"):
        rp.replay(recording, ["count_hold_frames=many"])
    assert rp.main([str(recording), "--set", "tracking.no_such_field=1"]) == 2
    assert "no_such_field" in capsys.readouterr().err


def test_compare_counts_ticks_fixed_and_broken_against_the_truth() -> None:
    base = dict.fromkeys(SCALARS, 0.0)
    rep = rp.Replay(mcap=Path("x.mcap"), config=Config(), base="the defaults", sets=[])
    # pieces_in_storage, truth 1 on every tick; recorded 1, 2, 1, 0; replayed 1, 1, 0, 0
    for k, (a, b) in enumerate([(1, 1), (2, 1), (1, 0), (0, 0)]):
        rep.recorded[k] = {**base, "pieces_in_storage": float(a), "light": 0.5}
        rep.replayed[k] = {**base, "pieces_in_storage": float(b), "light": 0.5 + 0.04 * k}
        rep.truth[k] = {"pieces_in_storage": 1.0, "light": 0.5}
    rows = {r.scalar: r for r in rp.compare(rep, light_tol=0.1)}
    r = rows["pieces_in_storage"]
    assert (r.ticks, r.equal, r.first_diff) == (4, 2, 1)
    assert [d[0] for d in r.diffs] == [1, 2]
    assert (r.judged, r.wrong_recorded, r.wrong_replayed, r.fixed, r.broken) == (4, 2, 2, 1, 1)
    light = rows["light"]  # off by 0.04 k: beyond 0.1 from tick 3 on
    assert (light.equal, light.wrong_recorded, light.wrong_replayed, light.broken) == (1, 0, 1, 1)
    assert rows["focus_angle"].truth == "" and rows["focus_angle"].judged == 0


@pytest.mark.multiprocess
def test_a_stack_run_replays_to_its_recorded_percepts(tmp_path: Path) -> None:
    """The service and the replay feed the core alike: a lockstep run of the whole stack
    (operational, 30 ticks) replays to its percepts on every tick."""
    from experiments.cli import EXPERIMENTS
    from experiments.runner import load_experiment, run_experiment

    result = run_experiment(
        load_experiment(EXPERIMENTS["operational"]),
        tmp_path / "op",
        seed=1,
        progress=False,
        steps=30,
    )
    assert result.complete, result.steps_done
    rep = rp.replay(tmp_path / "op")  # the run directory: the run's own perception config
    assert len(rep.replayed) >= 28
    changed = {r.scalar: r.diffs[:3] for r in rp.compare(rep) if r.equal != r.ticks or r.ticks < 28}
    assert not changed, changed
