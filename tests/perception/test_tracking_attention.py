"""Track ids across frames and the attention rules."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.perception.attention import Attention, Candidate
from services.perception.config import AttentionConfig, Config, TrackingConfig
from services.perception.percept import PerceptionCore
from services.perception.tracking import Tracker
from tests.perception.helpers import joints, perceive
from tests.perception.scenes import World


def test_ids_stable_while_objects_move_within_the_gate() -> None:
    t = Tracker(TrackingConfig(gate=0.08, max_missed=2))
    a, b = np.array([0.8, 0.0, -0.16]), np.array([0.9, 0.1, -0.16])
    ids0 = t.update(["green_brick", "orange_brick"], [a, b])
    for k in range(1, 6):
        step = np.array([0.02 * k, 0.0, 0.0])
        # detection order changes; ids must follow the objects
        ids = t.update(["orange_brick", "green_brick"], [b + step, a + step])
        assert ids == [ids0[1], ids0[0]]


def test_new_ids_for_jumps_new_objects_and_lost_tracks() -> None:
    t = Tracker(TrackingConfig(gate=0.05, max_missed=1))
    p = np.array([0.8, 0.0, -0.16])
    (i0,) = t.update(["green_brick"], [p])
    (i1,) = t.update(["green_brick"], [p + [0.2, 0, 0]])  # out of the gate: a different object
    assert i1 != i0
    assert t.update(["orange_brick"], [p + [0.2, 0, 0]]) != [i1]  # another class never matches
    t.update([], [])
    t.update([], [])
    (i2,) = t.update(["green_brick"], [p + [0.2, 0, 0]])
    assert i2 not in (i0, i1)  # lost after max_missed, ids are never reused


def test_a_missed_frame_keeps_the_id() -> None:
    t = Tracker(TrackingConfig(gate=0.05, max_missed=2))
    p = np.array([0.8, 0.0, -0.16])
    (i0,) = t.update(["green_brick"], [p])
    t.update([], [])  # occluded by the arm
    assert t.update(["green_brick"], [p]) == [i0]


def _c(tid, cls, d, graspable=True, age=5, moved=0.0, held=False):
    return Candidate(tid, cls, d, graspable, age, moved, held)


def test_nearest_graspable_with_hysteresis_and_held_excluded() -> None:
    att = Attention(AttentionConfig(rule="nearest_graspable", hysteresis=0.02))
    cands = [_c(1, "green_brick", 0.30), _c(2, "orange_brick", 0.20), _c(3, "box", 0.05, False),
             _c(4, "storage_area", 0.01, False)]
    assert att.select(cands) == 2
    cands[0].distance = 0.19  # nearer, but by less than the hysteresis
    assert att.select(cands) == 2
    cands[0].distance = 0.10
    assert att.select(cands) == 1
    cands[0].held = True
    assert att.select(cands) == 2
    assert att.select([]) == -1


def test_nearest_and_salient_rules() -> None:
    cands = [_c(1, "green_brick", 0.30), _c(3, "box", 0.05, False), _c(4, "basket", 0.01, False)]
    assert Attention(AttentionConfig(rule="nearest")).select(cands) == 3
    sal = Attention(AttentionConfig(rule="salient"))
    cands.append(_c(7, "orange_brick", 0.5, age=1))  # just appeared
    assert sal.select(cands) == 7
    cands[-1].age = 9
    cands[0].moved = 0.04  # pushed
    assert sal.select(cands) == 1
    with pytest.raises(ValueError):
        Attention(AttentionConfig(rule="loudest"))


def test_focus_distance_and_angle_in_the_percept(tmp_path: Path) -> None:
    core = PerceptionCore(Config())
    js = joints({"right_s1": -0.3, "right_e1": 1.0, "right_w1": 0.9})
    tip = core.kin.pose("right_gripper", {"right_s1": -0.3, "right_e1": 1.0, "right_w1": 0.9})[:3, 3]
    with World(tmp_path) as w:
        w.brick("green_brick", 0.75, -0.2)
        w.brick("orange_brick", 1.05, 0.3)
        pc, _ = perceive(w, core=core, head=False, joints=js)
    near = min(pc.objects, key=lambda o: np.linalg.norm(np.asarray(o.position) - tip))
    assert pc.focus == near.track_id
    d = np.asarray(near.position) - tip
    assert pc.scalars["focus_distance"] == pytest.approx(np.linalg.norm(d), abs=1e-6)
    assert pc.scalars["focus_angle"] == pytest.approx(np.arctan2(d[1], d[0]), abs=1e-6)
    assert set(near.distance) == {"left", "right"}
    with World(tmp_path) as w:  # nothing graspable: no focus, focus_distance is "far"
        w.box("box", (0.011, 0.011, 0.015), (0.9, 0.0, -0.165))
        pc, _ = perceive(w, head=False, joints=js)
    assert pc.focus == -1 and pc.scalars["focus_distance"] == Config().far
