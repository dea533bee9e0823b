"""Each skill's state machine on a kinematic table world (tests/policies/kinworld.py)."""

from __future__ import annotations

import numpy as np

from motive.messages import PerceivedHuman
from services.policies.skills import SKILLS, SkillConfig
from tests.policies.kinworld import TABLE_Z, KinWorld, Obj, run_skill

CFG = SkillConfig()


def make(kin, name, params=None):
    return SKILLS[name](kin, CFG, params or {})


def phases(results):
    out = []
    for r in results:
        if not out or out[-1] != r.phase:
            out.append(r.phase)
    return out


def test_grasp_object_succeeds_and_lifts(kin):
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    res = run_skill(w, make(kin, "grasp_object", {"object": "green_brick"}))
    assert res[-1].result == "success", res[-1].reason
    assert phases(res)[:4] == ["approach", "descend", "close", "lift"]
    assert len(res) <= 4, [r.phase for r in res]  # one tick per phase
    assert w.held is not None and w.tool[2] > TABLE_Z + 0.10


def test_grasp_fails_when_object_not_perceived(kin):
    w = KinWorld(kin, [])
    res = run_skill(w, make(kin, "grasp_object", {"object": "green_brick"}))
    assert res[-1].result == "failure" and "not perceived" in res[-1].reason


def test_grasp_fails_on_ungraspable_after_retry(kin):
    w = KinWorld(kin, [Obj("button", [0.70, -0.20], graspable=False)])
    res = run_skill(w, make(kin, "grasp_object", {"object": "button"}))
    assert res[-1].result == "failure" and "not holding" in res[-1].reason
    assert sum(1 for r in res if r.reason == "missed, retrying") == 1


def test_grasp_reports_no_ik_solution(kin):
    w = KinWorld(kin, [Obj("green_brick", [1.40, -0.20])])
    res = run_skill(w, make(kin, "grasp_object", {"object": "green_brick"}))
    assert res[-1].result == "failure" and "no IK solution" in res[-1].reason


def test_put_object_in_area_and_on_green(kin):
    area = Obj("assembly_area", [0.68, -0.05], size=[0.16, 0.16, 0.0], flat=True)
    w = KinWorld(kin, [Obj("green_brick", [0.72, -0.30]), area])
    assert run_skill(w, make(kin, "grasp_object"))[-1].result == "success"
    res = run_skill(w, make(kin, "put_object_in", {"place": "assembly_area", "held_height": 0.05}))
    assert res[-1].result == "success", res[-1].reason
    assert phases(res) == ["carry", "lower", "release", "retreat"]
    assert len(res) <= 5, [r.phase for r in res]
    g = w.objects[0]
    assert abs(g.xy[0] - 0.68) < 0.09 and abs(g.xy[1] + 0.05) < 0.09 and w.held is None
    # orange on top of the green brick
    w.objects.append(Obj("orange_brick", [0.60, -0.35]))
    assert run_skill(w, make(kin, "grasp_object", {"object": "orange_brick"}))[-1].result == "success"
    res = run_skill(w, make(kin, "put_object_in", {"place": "green_brick", "held_height": 0.05}))
    assert res[-1].result == "success", res[-1].reason
    o = w.objects[2]
    assert abs(o.z0 - g.top) < 1e-6 and np.linalg.norm(np.array(o.xy) - np.array(g.xy)) < 0.02


def test_put_fails_without_held_piece(kin):
    w = KinWorld(kin, [Obj("storage_area", [0.7, -0.3], size=[0.2, 0.2, 0.0], flat=True)])
    res = run_skill(w, make(kin, "put_object_in", {"place": "storage_area"}))
    assert res[-1].result == "failure" and "nothing in the gripper" in res[-1].reason


def test_push_object_moves_it_to_destination(kin):
    w = KinWorld(kin, [Obj("orange_brick", [0.70, -0.15])])
    res = run_skill(w, make(kin, "push_object", {"object": "orange_brick", "to": [0.70, -0.30]}))
    assert res[-1].result == "success", res[-1].reason
    assert "push" in phases(res)
    assert np.linalg.norm(np.array(w.objects[0].xy) - [0.70, -0.30]) < CFG.push_tol


def test_press_object_reaches_the_button(kin):
    w = KinWorld(kin, [Obj("button", [0.65, -0.25], size=[0.05, 0.05, 0.02], graspable=False)])
    res = run_skill(w, make(kin, "press_object"))
    assert res[-1].result == "success", res[-1].reason
    assert phases(res) == ["above", "press", "up"]
    assert len(res) <= 4, [r.phase for r in res]


def test_show_object_grasps_then_presents(kin):
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    w.humans = [PerceivedHuman(badge_id=1, role="verifier", thumbs_up=False, bearing=0.1)]
    res = run_skill(w, make(kin, "show_object", {"object": "green_brick"}))
    assert res[-1].result == "success", res[-1].reason
    assert phases(res)[-2:] == ["raise", "present"] and w.held is not None
    assert w.tool[2] > 0.2


def test_show_object_fails_without_human(kin):
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    res = run_skill(w, make(kin, "show_object"))
    assert res[-1].result == "failure" and "no human" in res[-1].reason


def test_ask_nicely_says_help_and_waits_for_a_change(kin):
    w = KinWorld(kin, [])
    sk = make(kin, "ask_nicely")
    obs = w.observe()
    r = sk.step(obs)
    assert r.action.say is not None and r.action.say[1] == "help"
    for _ in range(3):
        obs = w.advance(r.action)
        r = sk.step(obs)
        assert r.result == "running"
    w.humans = [PerceivedHuman(badge_id=3, role="helper", thumbs_up=False, bearing=0.0)]
    r = sk.step(w.advance(r.action))
    assert r.result == "success" and "human_present" in r.reason


def test_ask_nicely_succeeds_when_the_helper_joins_an_operator(kin):
    w = KinWorld(kin, [])
    w.humans = [PerceivedHuman(badge_id=2, role="collector", thumbs_up=False, bearing=-0.3)]
    sk = make(kin, "ask_nicely")
    r = sk.step(w.observe())
    for _ in range(3):
        r = sk.step(w.advance(r.action))
        assert r.result == "running"
    w.humans = w.humans + [PerceivedHuman(badge_id=3, role="helper", thumbs_up=False, bearing=0.0)]
    r = sk.step(w.advance(r.action))
    assert r.result == "success" and "helper_present" in r.reason


def test_ask_nicely_times_out(kin):
    w = KinWorld(kin, [])
    res = run_skill(w, make(kin, "ask_nicely", {"timeout": 5}))
    assert res[-1].result == "failure" and "timeout" in res[-1].reason and len(res) == 6


def test_set_down_places_before_release(kin):
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    assert run_skill(w, make(kin, "grasp_object"))[-1].result == "success"
    res = run_skill(w, make(kin, "set_down", {"table_z": TABLE_Z, "held_height": 0.05}))
    assert res[-1].result == "success"
    assert w.held is None and abs(w.objects[0].z0 - TABLE_Z) < 1e-6
    # it was released low, not dropped from the lift height
    rel = next(i for i, r in enumerate(res) if r.action.gripper == "open")
    assert rel >= 1


def test_a_piece_to_store_is_never_taken_from_storage(kin):
    """G7 binding: with only a stored assembled piece in view, nothing is picked (no re-grasp)."""
    from services.policies.executive import Executive, ExecutiveConfig

    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    stored = Obj("assembled_piece", [0.62, -0.40], size=[0.05, 0.05, 0.10])
    w = KinWorld(kin, [storage, stored])
    ex = Executive(ExecutiveConfig(), kin, None, None)
    obs = w.observe()
    skill, params = ex._bind("put_object_in", {"object": "assembled_piece", "place": "storage_area"}, obs)
    assert "track_id" not in params and params["avoid_areas"] == ["storage_area"]
    res = run_skill(w, make(kin, skill, params))
    assert res[-1].result == "failure" and "not perceived" in res[-1].reason
    assert w.held is None
    # a piece outside the storage area is the one taken
    w.objects.append(Obj("assembled_piece", [0.72, -0.20], size=[0.05, 0.05, 0.10]))
    obs = w.observe()
    skill, params = ex._bind("put_object_in", {"object": "assembled_piece", "place": "storage_area"}, obs)
    assert params["track_id"] == obs.objects("assembled_piece")[1].track_id
    # shown to an operator: the stored one
    _, params = ex._bind("show_object", {"object": "assembled_piece", "human": "verifier"}, obs)
    assert params["track_id"] == obs.objects("assembled_piece")[0].track_id


def test_freeing_the_gripper_puts_an_assembled_piece_back_in_storage(kin):
    """G10 (put_object_in without a place): a held assembled piece goes to storage, a brick is set down."""
    from services.policies.executive import Executive, ExecutiveConfig

    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    w = KinWorld(kin, [storage, Obj("assembled_piece", [0.72, -0.20], size=[0.05, 0.05, 0.10])])
    assert run_skill(w, make(kin, "grasp_object", {"object": "assembled_piece"}))[-1].result == "success"
    ex = Executive(ExecutiveConfig(), kin, None, None)
    ex.held = {"cls": "assembled_piece", "size": [0.05, 0.05, 0.10]}
    skill, params = ex._bind("put_object_in", {}, w.observe())
    assert skill == "put_object_in" and params["place"] == "storage_area"
    ex.held = {"cls": "green_brick", "size": [0.05, 0.05, 0.05]}
    assert ex._bind("put_object_in", {}, w.observe())[0] == "set_down"


def test_the_next_piece_shown_is_another_stored_one(kin):
    """After a piece was shown and put back, the next show picks a stored piece not shown yet
    (the verifier wants to see each one); once nobody is in view the memory is dropped."""
    from services.policies.executive import Executive, ExecutiveConfig

    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    a = Obj("assembled_piece", [0.58, -0.40], size=[0.05, 0.05, 0.10])
    b = Obj("assembled_piece", [0.66, -0.40], size=[0.05, 0.05, 0.10])
    w = KinWorld(kin, [storage, a, b])
    ex = Executive(ExecutiveConfig(), kin, None, None)
    obs = w.observe()
    first = obs.objects("assembled_piece")[0]
    _, params = ex._bind("show_object", {"object": "assembled_piece", "human": "verifier"}, obs)
    assert params["track_id"] == first.track_id
    ex.shown_xy.append(np.array(first.position[:2]))  # it was shown and put back there
    _, params = ex._bind("show_object", {"object": "assembled_piece", "human": "verifier"}, obs)
    assert params["track_id"] == obs.objects("assembled_piece")[1].track_id
    # every stored piece shown: any of them again (not none)
    ex.shown_xy.append(np.array(obs.objects("assembled_piece")[1].position[:2]))
    _, params = ex._bind("show_object", {"object": "assembled_piece", "human": "verifier"}, obs)
    assert params["track_id"] == first.track_id
    # the bare sub-goal G11 (assembled piece in the gripper) serving a show takes an unshown one
    ex.shown_xy = [np.array(first.position[:2])]
    ex._served_place = lambda obs: ""  # the most activated goal it serves is a show (G6)
    _, params = ex._bind("grasp_object", {"object": "assembled_piece"}, obs)
    assert params["track_id"] == obs.objects("assembled_piece")[1].track_id
    ex._served_place = lambda obs: "basket"  # serving the collector: the first stored piece
    _, params = ex._bind("grasp_object", {"object": "assembled_piece"}, obs)
    assert params["track_id"] == first.track_id


def test_show_object_is_atomic_while_raising_and_presenting(kin):
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    w.humans = [PerceivedHuman(badge_id=1, role="verifier", thumbs_up=False, bearing=0.1)]
    sk = make(kin, "show_object", {"object": "green_brick"})
    obs = w.observe()
    phases = []
    for _ in range(60):
        res = sk.step(obs)
        phases.append((sk.phase, sk.atomic_within_drive()))
        obs = w.advance(res.action)
        if res.result != "running":
            break
    assert res.result == "success", res.reason
    assert all(at for ph, at in phases if ph in ("raise", "present"))
    assert any(ph == "grasp" and not at for ph, at in phases)
    assert not sk.atomic()  # against another drive's goal it yields


def test_a_piece_in_the_basket_is_not_collected_again(kin):
    from services.policies.executive import Executive, ExecutiveConfig

    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    basket = Obj("basket", [0.68, 0.16], size=[0.18, 0.18, 0.0], flat=True)
    inside = Obj("assembled_piece", [0.68, 0.16], size=[0.05, 0.05, 0.10])
    w = KinWorld(kin, [storage, basket, inside])
    ex = Executive(ExecutiveConfig(), kin, None, None)
    _, params = ex._bind("put_object_in", {"object": "assembled_piece", "place": "basket"}, w.observe())
    assert "track_id" not in params and params["avoid_areas"] == ["basket"]
    w.objects.append(Obj("assembled_piece", [0.60, -0.40], size=[0.05, 0.05, 0.10]))
    obs = w.observe()
    _, params = ex._bind("put_object_in", {"object": "assembled_piece", "place": "basket"}, obs)
    assert params["track_id"] == obs.objects("assembled_piece")[1].track_id


def test_a_brick_out_of_reach_is_not_chosen_while_another_will_do(kin):
    from services.policies.executive import Executive, ExecutiveConfig

    far = Obj("green_brick", [0.92, -0.28])  # pushed to the far edge, nearer the tool (x 0.62)
    near = Obj("green_brick", [0.45, 0.10])
    w = KinWorld(kin, [far, near])
    ex = Executive(ExecutiveConfig(), kin, None, None)
    obs = w.observe()
    g = obs.objects("green_brick")
    _, params = ex._bind("grasp_object", {"object": "brick"}, obs)
    assert params["track_id"] == next(o.track_id for o in g if o.position[0] < 0.7)
    # only the far one: it is still the one named (the grasp then reports why it fails)
    w2 = KinWorld(kin, [Obj("green_brick", [0.92, -0.15])])
    obs2 = w2.observe()
    _, params = ex._bind("grasp_object", {"object": "brick"}, obs2)
    assert params["track_id"] == obs2.objects("green_brick")[0].track_id


def test_sight_guided_skills_fail_in_the_dark_and_asking_does_not(kin):
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    w.light = CFG.min_light - 0.05
    res = run_skill(w, make(kin, "grasp_object", {"object": "green_brick"}))
    assert res[-1].result == "failure" and "too dark" in res[-1].reason and len(res) == 1
    assert w.held is None
    ask = make(kin, "ask_nicely", {"text": "help"})
    assert ask.step(w.observe()).result == "running"  # speech needs no light
    w.light = CFG.min_light + 0.05
    assert run_skill(w, make(kin, "grasp_object", {"object": "green_brick"}))[-1].result == "success"


def test_the_sub_goal_serves_the_goal_whose_operator_is_there(kin):
    """G5 (basket) and G6 (show) share the human drive's activation and both wait for a piece
    in the gripper; G11 serves the one whose operator is there (it served the basket's
    binding with the verifier there and showed the same piece again and again)."""
    from types import SimpleNamespace

    from motive.messages import GoalActivation, MotivationState, Percept
    from motive.messages.ltm import ContextCondition, Goal
    from services.policies.executive import Executive, ExecutiveConfig

    def ctx(*exprs):
        return [ContextCondition(expr=e, reason=e) for e in exprs]

    goals = {
        "G5": Goal(id="G5", name="in_basket", predicate="x > 0", target={"object": "assembled_piece", "place": "basket"},
                   contexts=ctx("human_present > 0.5", "collector_present > 0.5 or verifier_present < 0.5",
                                "assembled_in_gripper > 0.5 and basket_present > 0.5")),
        "G6": Goal(id="G6", name="shown", predicate="x > 0", target={"object": "assembled_piece", "human": "verifier"},
                   contexts=ctx("human_present > 0.5", "verifier_present > 0.5 or collector_present < 0.5",
                                "assembled_in_gripper > 0.5")),
    }
    ex = Executive(ExecutiveConfig(), kin, SimpleNamespace(goal=goals.get), None)

    def served(verifier: bool, g5_available: bool = False, g6_available: bool = False):
        mot = MotivationState(tick=0, drives=[], selected_goal="G11", selected_drive="human", reason="", goals=[
            GoalActivation(goal_id="G5", activation=0.95, available=g5_available, drive="human"),
            GoalActivation(goal_id="G6", activation=0.95, available=g6_available, drive="human"),
        ])
        scalars = {"human_present": 1.0, "verifier_present": float(verifier), "collector_present": float(not verifier),
                   "assembled_in_gripper": 0.0, "basket_present": float(not verifier)}
        percept = Percept(tick=0, stamp=0.0, scalars=scalars, objects=[], humans=[])
        return ex._served_place(SimpleNamespace(motivation=mot, percept=percept))

    assert served(verifier=True) == ""  # the verifier is there: a show
    assert served(verifier=False) == "basket"  # the collector is there
    assert served(verifier=True, g5_available=True) == "basket"  # an available goal comes first


def test_exploration_standing_in_for_failed_policies_tries_no_random_policy(kin):
    """Random Table 2 policies are novelty's (4.3.4): exploration standing in for an
    operational goal's failed policies only moves (a task drive stuck in the dark asked for
    help by chance and had the light turned on)."""
    from types import SimpleNamespace

    from services.policies.executive import Executive, ExecutiveConfig, Running

    cfg = ExecutiveConfig()
    cfg.explore.policy_prob = 1.0
    knowledge = SimpleNamespace(policies={"ask": SimpleNamespace(id="ask", skill="ask_nicely", params={})})
    ex = Executive(cfg, kin, knowledge, None)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    stand_in = Running("G8", "explore", "explore", None, {}, 0, retry_at=5)
    ex._explore(w.observe(), stand_in)
    assert stand_in.skill is None and stand_in.sub_policy == ""
    novelty = Running("G1", "explore", "explore", None, {}, 0)
    ex._explore(w.observe(), novelty)
    assert novelty.sub_policy == "ask"


def test_pieces_are_stored_well_inside_the_storage_area(kin):
    """Every release spot in a flat area keeps the piece's centre at least 4.5 cm from the
    area's edges: a piece stored 3.5 cm in (the old margin) crept 2.5 cm outwards over 200
    ticks of puts beside it (Fig. 10 seed 10, session 6) and, partly hidden by the arm, read
    as a piece outside the storage area (``assembled``): the task drive's G7 then explained
    the refill away and G3 -> G8 was never learned."""
    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    pieces = [Obj("assembled_piece", xy, size=[0.045, 0.045, 0.08])
              for xy in ([0.56, -0.34], [0.68, -0.46], [0.56, -0.46])]
    w = KinWorld(kin, [storage, Obj("assembled_piece", [0.72, -0.20], size=[0.045, 0.045, 0.08])])
    assert run_skill(w, make(kin, "grasp_object", {"object": "assembled_piece"}))[-1].result == "success"
    for n in range(len(pieces) + 1):
        w.objects[2:] = pieces[:n]
        spot = make(kin, "put_object_in", {"place": "storage_area"}).choose_spot(w.observe())
        edge = 0.1 - np.abs(spot[:2] - np.array([0.62, -0.40]))
        assert float(edge.min()) >= 0.045 - 1e-6, (n, spot)


def test_after_a_release_the_fingers_clear_the_piece_before_success(kin):
    """set_down and put_object_in report success only once the retreat straight up has
    reached the piece's top plus the approach height: with one short step (the arm allowed
    4 cm that tick) the next policy's first move swept the piece just released over."""
    import msgspec

    short = msgspec.structs.replace(CFG, fine_step=0.03, min_step=0.02)
    for name, params in (("set_down", {"table_z": TABLE_Z, "held_height": 0.05}),
                         ("put_object_in", {"place": "storage_area", "held_height": 0.05})):
        storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
        w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20]), storage])
        assert run_skill(w, make(kin, "grasp_object"))[-1].result == "success"
        res = run_skill(w, SKILLS[name](kin, short, params))
        assert res[-1].result == "success", (name, res[-1].reason)
        piece = w.objects[0]
        assert w.held is None and w.tool[2] >= piece.top + CFG.approach_height - 0.016, (name, w.tool, piece.top)


def test_a_crowded_storage_area_gets_the_spot_farthest_from_its_pieces(kin):
    """Four stored pieces where the arm and the verifier's put-backs left them (Fig. 10
    seed 1, session 6): the spot chosen is 6.5 cm or more from each (one 5.6 cm from a
    piece, the best of a coarse grid, had the piece lowered there knock it over)."""
    storage = Obj("storage_area", [0.621, -0.401], size=[0.193, 0.193, 0.0], flat=True)
    stored = [Obj("assembled_piece", xy, size=[0.045, 0.045, 0.077])
              for xy in ([0.548, -0.355], [0.59, -0.45], [0.666, -0.344], [0.669, -0.429])]
    w = KinWorld(kin, [Obj("assembled_piece", [0.72, -0.20], size=[0.045, 0.045, 0.077]), storage, *stored])
    assert run_skill(w, make(kin, "grasp_object", {"object": "assembled_piece"}))[-1].result == "success"
    spot = make(kin, "put_object_in", {"place": "storage_area"}).choose_spot(w.observe())
    clear = min(float(np.linalg.norm(spot[:2] - np.array(o.xy))) for o in stored)
    assert clear >= 0.065, (spot, clear)
    assert float((0.0965 - np.abs(spot[:2] - np.array([0.621, -0.401]))).min()) >= 0.045 - 1e-6


def test_random_policies_leave_stored_pieces_alone(kin):
    """A random Table 2 policy takes an object outside the storage area and the basket: a
    random push on a stored piece after the run-out had the task put it back, and the put
    knocked it apart (Fig. 10 seed 9, session 7)."""
    from types import SimpleNamespace

    from services.policies.executive import Executive, ExecutiveConfig

    knowledge = SimpleNamespace(policies={"push": SimpleNamespace(id="push", skill="push_object", params={})})
    ex = Executive(ExecutiveConfig(), kin, knowledge, None)
    storage = Obj("storage_area", [0.62, -0.40], size=[0.2, 0.2, 0.0], flat=True)
    stored = Obj("assembled_piece", [0.62, -0.40], size=[0.045, 0.045, 0.08])
    loose = Obj("green_brick", [0.70, -0.10])
    for objects, want in (([storage, stored], None), ([storage, stored, loose], "green_brick")):
        obs = KinWorld(kin, objects).observe()
        picks = {(c[2].get("object") if c else None) for c in (ex._random_policy(obs) for _ in range(20))}
        assert picks == {want}, picks
