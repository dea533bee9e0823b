"""Exploration's candidates and kinematic predictions, and the world model's contact cue,
on the kinematic table world (not the simulator)."""

from __future__ import annotations

import numpy as np

from services.policies.exploration import ExploreConfig, Explorer, object_middle
from services.policies.types import Action
from services.policies.world_model import WorldModel, action_vector
from tests.policies.kinworld import TABLE_Z, KinWorld, Obj


def test_some_candidates_are_at_objects_and_down_onto_them_predicts_between_the_pads(kin):
    ex = Explorer(kin, ExploreConfig(seed=2))
    w = KinWorld(kin, [Obj("green_brick", [0.68, -0.20], size=[0.04, 0.04, 0.04])])
    obs = w.observe()
    mid = object_middle(obs.objects()[0])
    cands = ex.candidates(obs)
    near = [t for t in cands if np.linalg.norm(t[:2] - mid[:2]) < 0.04]
    assert len(near) >= int(0.3 * len(cands)) - 1  # object_fraction, over the object
    assert all(t[2] > mid[2] + 0.02 + 0.01 for t in near if np.linalg.norm(t[:2] - mid[:2]) > 0.015)
    # the tool over the object: straight down between the open fingers is predicted as such
    q = kin.ik(mid + np.array([0.0, 0.0, 0.05]), seed=obs.q).q
    obs = w.advance(Action(arm=q))
    assert not obs.between_pads
    assert ex.predict(obs, mid)["object_between_pads"] == 1.0
    assert ex.predict(obs, mid + np.array([0.0, 0.0, 0.05]))["object_between_pads"] == 0.0
    assert ex.predict(obs, mid + np.array([0.10, 0.0, 0.0]))["object_between_pads"] == 0.0


def test_the_contact_cue_is_the_path_beyond_the_touch_point_low_over_the_table():
    wmod = WorldModel()
    s = np.zeros(len(wmod.variables))
    m = np.zeros(len(wmod.variables), dtype=bool)
    i = wmod.variables.index("orange_brick_x")
    s[i:i + 2] = [0.70, -0.10]
    m[i:i + 2] = True
    wmod.tops["orange_brick"] = (TABLE_Z + 0.02, 0.01)
    k = 2 * wmod.classes.index("orange_brick")
    low = np.array([0.60, -0.10, TABLE_Z + 0.012])
    # 15 cm along x through the brick: touches it at 0.675 (half width 1 cm + finger 1.5 cm)
    cue = wmod.contact(low, s, m, action_vector(low, low + [0.15, 0.0, 0.0], False))
    assert np.allclose(cue[k:k + 2], [0.075, 0.0], atol=1e-6)
    # beside it, above it, or stopping short of it: no contact
    for start, d in ((low + [0, 0.05, 0], [0.15, 0, 0]), (low + [0, 0, 0.05], [0.15, 0, 0]),
                     (low, [0.05, 0, 0])):
        cue = wmod.contact(start, s, m, action_vector(start, start + np.array(d), False))
        assert np.allclose(cue, 0.0), (start, d, cue)


def test_exploration_never_pushes_an_assembled_piece_sideways(kin):
    """Low moves pass assembled pieces, stored ones too, only above their tops: pushed
    sideways a piece tips over and comes apart (Fig. 10 seed 8, session 6: exploring after
    the run-out knocked two stored pieces apart, a pair for the robot, and the table never
    ran empty). The pieces lie between the tool and the middle of the workspace, where
    pushing a brick is allowed."""
    from services.policies.exploration import _segment_distance

    cfg = ExploreConfig(seed=3)
    ex = Explorer(kin, cfg)
    pieces = [Obj("assembled_piece", xy, size=[0.045, 0.045, 0.08]) for xy in ([0.66, -0.44], [0.60, -0.44])]
    w = KinWorld(kin, [Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True), *pieces])
    obs = w.observe()
    q = kin.ik(np.array([0.74, -0.50, TABLE_Z + 0.06]), seed=obs.q).q
    obs = w.advance(Action(arm=q))
    hits = 0
    for _ in range(40):
        res = ex.step(obs)
        t = np.asarray(res.action.tool_target if res.action.tool_target is not None else obs.tool)
        low = min(float(obs.tool[2]), float(t[2]))
        for o in obs.objects("assembled_piece"):
            mid = object_middle(o)
            if (float(np.linalg.norm((t - obs.tool)[:2])) > 0.02 and low <= o.position[2] + 0.03
                    and _segment_distance(mid, obs.tool, t) <= 0.08):
                hits += 1
        obs = w.advance(res.action)
        for p in pieces:  # the kinematic world shoves what it hits: put them back
            p.xy = [0.66, -0.44] if p is pieces[0] else [0.60, -0.44]
        obs = w.observe()
    assert hits == 0, hits


def test_no_candidate_aims_at_a_stored_piece(kin):
    """Candidates at objects are aimed at objects outside the storage area and the basket:
    aimed at from above, a stored piece was caught by the grasp reflex after the run-out
    (Fig. 10 seed 5, session 6)."""
    ex = Explorer(kin, ExploreConfig(seed=2, object_fraction=0.5))
    stored = Obj("assembled_piece", [0.62, -0.40], size=[0.045, 0.045, 0.08])
    w = KinWorld(kin, [Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True), stored,
                       Obj("green_brick", [0.70, -0.10], size=[0.04, 0.04, 0.04])])
    obs = w.observe()
    at = [t for _ in range(5) for t in ex.candidates(obs)[: ex.cfg.candidates // 2]]
    assert all(np.linalg.norm(t[:2] - np.array([0.62, -0.40])) > 0.03 for t in at)
    assert sum(np.linalg.norm(t[:2] - np.array([0.70, -0.10])) < 0.03 for t in at) >= len(at) // 2


def test_exploration_keeps_low_moves_off_the_storage_area_while_it_holds_pieces(kin):
    """No step passes lower than 3 cm above the stored pieces over the storage area (grown by
    5 cm): low moves there pushed and tipped stored pieces (Fig. 10 seed 11, session 7). An
    empty storage area is free to explore."""
    from services.policies.exploration import over_results

    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    stored = Obj("assembled_piece", [0.58, -0.44], size=[0.045, 0.045, 0.08])
    w = KinWorld(kin, [storage, stored])
    obs = w.observe()
    top = obs.objects("assembled_piece")[0].position[2]
    ex = Explorer(kin, ExploreConfig(seed=4))
    q = kin.ik(np.array([0.66, -0.22, TABLE_Z + 0.16]), seed=obs.q).q
    obs = w.advance(Action(arm=q))
    assert not over_results(obs, obs.tool)
    low_over = 0
    for _ in range(40):
        res = ex.step(obs)
        t = np.asarray(res.action.tool_target if res.action.tool_target is not None else obs.tool)
        for s in np.linspace(0.0, 1.0, 9):
            p = obs.tool + s * (t - obs.tool)
            if p[2] < top + 0.03 and abs(p[0] - 0.62) <= 0.15 and abs(p[1] + 0.40) <= 0.15:
                low_over += 1
        obs = w.advance(res.action)
        stored.xy = [0.58, -0.44]
        obs = w.observe()
    assert low_over == 0, low_over
    # the check itself: low into the area with a piece in it, not with the area empty
    low = np.array([0.62, -0.40, TABLE_Z + 0.03])
    assert over_results(obs, low)
    empty = KinWorld(kin, [storage]).observe()
    assert not over_results(empty, low)
    # from low over the area (a skill left the tool there): up and out, but not along it
    q = kin.ik(np.array([0.60, -0.36, TABLE_Z + 0.07]), seed=obs.q).q
    obs = w.advance(Action(arm=q))
    assert over_results(obs, obs.tool + [0.05, 0.0, 0.0])
    assert not over_results(obs, np.array([0.66, -0.15, TABLE_Z + 0.15]))


def test_a_brick_waiting_in_the_assembly_area_is_left_alone(kin):
    """The task's work under way: a green brick in the assembly area is neither aimed at nor
    passed low over (Fig. 10 seed 4 shifted, session 7: the reflex caught it after the
    run-out, and putting it back hid the refill's lesson)."""
    from services.policies.exploration import over_results

    area = Obj("assembly_area", [0.66, -0.16], size=[0.14, 0.14, 0.0], flat=True)
    waiting = Obj("green_brick", [0.66, -0.16], size=[0.04, 0.04, 0.04])
    w = KinWorld(kin, [area, waiting, Obj("orange_brick", [0.75, -0.40], size=[0.04, 0.04, 0.04])])
    obs = w.observe()
    ex = Explorer(kin, ExploreConfig(seed=2, object_fraction=0.5))
    at = [t for _ in range(5) for t in ex.candidates(obs)[: ex.cfg.candidates // 2]]
    assert all(np.linalg.norm(t[:2] - np.array([0.66, -0.16])) > 0.03 for t in at)
    assert over_results(obs, np.array([0.66, -0.16, TABLE_Z + 0.03]))


def test_closed_fingers_open_on_the_way_down_onto_a_piece_they_can_pinch(kin):
    """A push learner leaves the fingers closed; a move down onto a piece the fingers can pinch
    (wider than their closed gap, narrower than their open one) opens them, and the range
    sensor's prediction says so; a piece narrower than the closed gap is not aimed at from
    above. Bootstrap seeds 4, 5 and 10 (session 8) never brought open fingers down onto the
    green brick in 800 steps."""
    green = Obj("green_brick", [0.68, -0.20], size=[0.04, 0.04, 0.04])
    orange = Obj("orange_brick", [0.70, -0.05], size=[0.02, 0.02, 0.02])
    w = KinWorld(kin, [green, orange])
    obs = w.observe()
    g, o = obs.objects()
    gmid, omid = object_middle(g), object_middle(o)
    q = kin.ik(gmid + np.array([0.0, 0.0, 0.05]), seed=obs.q).q
    w.advance(Action(arm=q))
    w.opening = 0.0  # closed (a push learner closed them)
    obs = w.observe()
    assert not obs.gripper_open
    ex = Explorer(kin, ExploreConfig(seed=2))
    assert ex.fits_fingers(g) and not ex.fits_fingers(o)
    assert ex.opens_onto(obs, gmid) and ex.predict(obs, gmid)["object_between_pads"] == 1.0
    assert not ex.opens_onto(obs, gmid + np.array([0.0, 0.0, 0.05]))  # above its top
    assert not ex.opens_onto(obs, omid) and ex.predict(obs, omid)["object_between_pads"] == 0.0
    # novelty that prefers "between the pads": the step goes down onto the green brick, opening
    ex = Explorer(kin, ExploreConfig(seed=2), novelty=lambda names, rows: [
        r[names.index("object_between_pads")] for r in rows])
    res = ex.step(obs)
    assert res.action.gripper == "open"
    assert np.linalg.norm(res.action.tool_target[:2] - gmid[:2]) < 0.01
    # from over the orange brick, no candidate goes down onto it: all stay above its top
    q = kin.ik(omid + np.array([0.0, 0.0, 0.05]), seed=obs.q).q
    w.advance(Action(arm=q))
    obs = w.observe()
    at = [t for _ in range(10) for t in ex.candidates(obs)
          if np.linalg.norm(t[:2] - omid[:2]) < 0.015]
    assert at and all(t[2] > o.position[2] for t in at)


def test_a_path_clear_above_a_brick_does_not_push_it(kin):
    """A brick pushed past the middle of the workspace is reached from the middle's side over
    its top: a straight path 2 cm above it does not push it (``pass_above`` 1.5 cm); 1 cm
    above, or through it, may (bootstrap seed 5, session 9: with 3 cm exploration never came
    within 5 cm of such a brick in 600 steps)."""
    from services.policies.exploration import pushes_outward

    cfg = ExploreConfig()
    w = KinWorld(kin, [Obj("green_brick", [0.56, -0.15], size=[0.04, 0.04, 0.04])])  # past the middle
    obs = w.observe()
    top = obs.objects()[0].position[2]
    for above, pushes in ((0.02, False), (0.01, True), (-0.02, True)):
        q = kin.ik(np.array([0.68, -0.18, top + above]), seed=obs.q).q
        o = w.advance(Action(arm=q))
        target = np.array([0.56, -0.15, top + above])  # over it, away from the middle
        assert pushes_outward(o, target, cfg.centre(), clear=cfg.pass_above) is pushes, above
