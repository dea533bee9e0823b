"""Multi-process: the skills and the executive against the live sim + perception (+ LTM).

One sim process per scene, reset with ``sim/reset`` between seeds. The executive runs in
the test process as ``policies`` (tests/policies/simrun.py) and sees only the contract;
the test scores with ``sim/truth`` / ``sim/events``. 5 seeds by default; the ``slow``
variants run the 20 seeds of the issue.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from motive import keys as K
from motive.testing import Stack, running_stack
from services.policies.kinematics import ArmKinematics
from tests.policies.simrun import SimRunner, start_world

pytestmark = pytest.mark.multiprocess
REPO = Path(__file__).resolve().parents[2]
FAST, SLOW = 5, 20


@pytest.fixture(scope="module")
def kin_mp() -> Iterator[ArmKinematics]:
    k = ArmKinematics("right")
    yield k
    k.close()


def _world(tmp: Path, scenario: str, ltm: bool) -> Iterator[tuple[Stack, SimRunner]]:
    with running_stack(tmp / scenario) as st:
        start_world(st, scenario)
        knowledge = None
        if ltm:
            st.start_service("ltm", "--set", f"seed={REPO / 'experiments/operational/ltm.yaml'}",
                             "--set", f"db_path={tmp / 'ltm.sqlite'}")
            st.wait_alive(["ltm"], 30)
        with st.bus("policies") as bus:
            if ltm:
                from services.policies.knowledge import Knowledge

                knowledge = Knowledge(bus)
                assert knowledge.loaded.wait(20), "LTM not loaded"
            r = SimRunner(bus, ArmKinematics("right"), knowledge=knowledge)
            r.events = bus.inbox(K.SIM_EVENTS, 10000)
            time.sleep(0.3)
            r.next_tick()
            yield st, r
            if knowledge is not None:
                knowledge.close()
            r.kin.close()


@pytest.fixture(scope="module")
def bootstrap(tmp_path_factory) -> Iterator[tuple[Stack, SimRunner]]:
    yield from _world(tmp_path_factory.mktemp("pol_boot"), "bootstrap", ltm=False)


@pytest.fixture(scope="module")
def operational(tmp_path_factory) -> Iterator[tuple[Stack, SimRunner]]:
    yield from _world(tmp_path_factory.mktemp("pol_op"), "operational", ltm=True)


def _rate(r: SimRunner, seeds: int, trial) -> tuple[float, list[str]]:
    ok, notes = 0, []
    for seed in range(seeds):
        r.reset(seed)
        good, note = trial(r, seed)
        ok += good
        notes.append(f"seed {seed}: {'ok' if good else 'FAIL'} {note}")
    return ok / seeds, notes


def grasp_trial(r: SimRunner, seed: int):
    ep = r.skill("grasp_object", {"object": "green_brick"})
    held = ep.truth.holding.get("right", "")
    z = next(o.position[2] for o in ep.truth.objects if o.name == held) if held else None
    return ep.result == "success" and held == "green_block" and z > -0.10, f"{ep.result} {ep.reason} ({ep.ticks} ticks)"


def push_trial(r: SimRunner, seed: int):
    start = next(o.position for o in r.truth.get().objects if o.name == "orange_block")
    ep = r.skill("push_object", {"object": "orange_brick", "direction": [0, -1], "distance": 0.10})
    end = next(o.position for o in ep.truth.objects if o.name == "orange_block")
    dest = np.array(start[:2]) + [0.0, -0.10]
    err = float(np.linalg.norm(np.array(end[:2]) - dest))
    return ep.result == "success" and err < 0.04, f"{ep.result} {ep.reason}; truth {err * 100:.1f} cm off"


def put_trial(r: SimRunner, seed: int):
    ep = r.skill("put_object_in", {"object": "green_brick", "place": "assembly_area"}, max_ticks=50)
    area = next(o for o in ep.truth.objects if o.cls == "assembly_area")
    green = [o for o in ep.truth.objects if o.cls == "green_brick"]
    inside = any(np.all(np.abs(np.array(g.position[:2]) - area.position[:2]) <= np.array(area.size[:2]) / 2)
                 and g.position[2] < -0.14 for g in green)
    return ep.result == "success" and inside and not ep.truth.holding, f"{ep.result} {ep.reason}"


def press_trial(r: SimRunner, seed: int):
    r.events.drain()
    ep = r.skill("press_object", {"object": "button"})
    lit = [e for e in (x.msg for x in r.events.drain()) if e.kind == "light_on" and e.detail.get("by") == "button"]
    return ep.result == "success" and bool(lit), f"{ep.result} {ep.reason}; light_on events {len(lit)}"


@pytest.mark.parametrize("name,trial", [("grasp", grasp_trial), ("push", push_trial)])
def test_bootstrap_skills(bootstrap, name, trial):
    rate, notes = _rate(bootstrap[1], FAST, trial)
    assert rate >= 0.8, "\n".join(notes)


@pytest.mark.parametrize("name,trial", [("put", put_trial), ("press", press_trial)])
def test_operational_skills(operational, name, trial):
    rate, notes = _rate(operational[1], FAST, trial)
    assert rate >= 0.8, "\n".join(notes)


@pytest.mark.slow
@pytest.mark.parametrize("name,trial", [("grasp", grasp_trial), ("push", push_trial)])
def test_bootstrap_skills_20_seeds(bootstrap, name, trial):
    rate, notes = _rate(bootstrap[1], SLOW, trial)
    print(name, rate, *notes, sep="\n")
    assert rate >= 0.9, "\n".join(notes)


@pytest.mark.slow
@pytest.mark.parametrize("name,trial", [("put", put_trial), ("press", press_trial)])
def test_operational_skills_20_seeds(operational, name, trial):
    rate, notes = _rate(operational[1], SLOW, trial)
    print(name, rate, *notes, sep="\n")
    assert rate >= 0.9, "\n".join(notes)


def test_ask_nicely_brings_the_helper(operational):
    r = operational[1]
    r.reset(0)
    r.events.drain()
    ep = r.skill("ask_nicely", {"text": "Could somebody help me, please?"})
    kinds = [x.msg.kind for x in r.events.drain()]
    assert "help_requested" in kinds, kinds
    assert ep.result == "success" and "human_present" in ep.reason, ep.reason


def test_executive_unknown_goal_is_reported_and_arm_goes_safe(operational):
    r = operational[1]
    r.reset(1)
    ep = r.run(4, goal="G99")
    fails = [s for s in ep.statuses if s.result == "failure"]
    assert fails and all("unknown in LTM" in s.reason for s in fails)
    q = r.io.arm_q(r.io.joints.get())
    assert float(np.max(np.abs(q - r.kin.ready))) < 0.1  # the safe pose


def test_executive_serves_ltm_goal_and_records_context(operational):
    """G8 (piece in gripper) -> the LTM's best policy for it -> grasp_object on a brick."""
    r = operational[1]
    r.reset(2)
    before = sum(c.successes for c in r.ex.knowledge.contexts_for("G8"))
    ep = r.run(30, goal="G8", until=lambda obs, out: any(s.result == "success" for s in out.statuses))
    assert ep.result == "until", [(s.policy, s.phase, s.result, s.reason) for s in ep.statuses][-6:]
    first = next(i for i, s in enumerate(ep.statuses) if s.result == "success")
    assert {s.policy for s in ep.statuses[: first + 1]} == {"grasp_object"}
    assert ep.truth.holding.get("right", "").startswith("green_brick")
    assert sum(c.successes for c in r.ex.knowledge.contexts_for("G8")) == before + 1
    assert r.ex.knowledge.flush(10)


def test_preemption_sets_the_piece_down_before_switching(operational):
    """Documented rule: holding + new policy that does not use the piece -> set_down, then switch."""
    r = operational[1]
    r.reset(3)
    ep = r.run(30, goal="G8", until=lambda obs, out: obs.holding and any(
        s.phase == "lift" for s in out.statuses))
    assert ep.result == "until"
    g4 = ("press_object", "push_object")  # the LTM's policies for G4 (press first)
    ep2 = r.run(45, goal="G4", until=lambda obs, out: any(
        s.policy in g4 and s.result == "success" for s in out.statuses))
    seq = [(s.policy, s.result) for s in ep.statuses + ep2.statuses]
    # the grasp ends (its lift is atomic) or is aborted; then set_down, then the press
    assert ("grasp_object", "success") in seq or ("grasp_object", "aborted") in seq, seq
    i_sd = seq.index(("set_down", "success"))
    i_press = next(i for i, (p, _) in enumerate(seq) if p == "press_object")
    assert i_sd < i_press, seq
    assert all(p != "press_object" for p, _ in seq[:i_sd]), seq
    # the switch itself then succeeds (a failed press is retried, or push is tried next)
    assert any(p in g4 and res == "success" for p, res in seq[i_press:]), seq[-4:]
    # the release happened low over the table, not from the lift height
    sd = [s for s in ep2.statuses if s.policy == "set_down"]
    assert any(s.phase == "release" for s in sd), [(s.phase, s.result) for s in sd]
    # the brick was put down, not dropped: it rests on the table
    assert not ep2.truth.holding
    g = [o for o in ep2.truth.objects if o.cls == "green_brick"]
    assert g and all(o.position[2] < -0.14 for o in g)


def test_service_acks_every_tick_and_feeds_the_watchdog(tmp_path):
    """The policies process in lockstep with the sim: one ack and one arm command per tick,
    also with nothing to do (no LTM, no motivation) and with a goal it cannot serve."""
    with running_stack(tmp_path / "svc") as st:
        st.start_service("sim_baxter", "--set", "scenario=bootstrap", "--set", "watchdog_timeout=3.0")
        with st.bus("observer") as bus:
            acks = bus.inbox(K.CLOCK_ACK, 10000, service="policies")
            cmds = bus.inbox(K.CMD_JOINTS, 10000, limb="right")
            status = bus.inbox(K.POLICIES_STATUS, 10000)
            events = bus.inbox(K.SIM_EVENTS, 10000)
            clock = bus.latest(K.CLOCK)
            st.start_service("policies", "--set", "ltm=false", "--set", "goal=G7")
            st.wait_alive(["sim_baxter", "policies"], 60)
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and (clock.get() is None or clock.get().tick < 12):
                clock.wait(2.0, after_seq=clock.seq)
            last = clock.get().tick
            assert last >= 12, st.procs["policies"].log()[-2000:]
            acked = sorted({a.msg.tick for a in acks.drain()})
            ticks_cmd = {c.msg.tick for c in cmds.drain()}
            sts = [s.msg for s in status.drain()]
            kinds = [e.msg.kind for e in events.drain()]
        assert set(range(acked[0], last)) <= set(acked)  # every tick acknowledged, in order
        assert set(range(acked[0], last)) <= ticks_cmd  # an arm command every tick
        assert "watchdog" not in kinds
        assert sts and all(s.result == "failure" and "G7 unknown in LTM" in s.reason for s in sts)
        assert st.stop("policies") == 0
