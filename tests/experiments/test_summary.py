"""The Fig. 10 / Fig. 9 scoring on hand-made timelines (no stack)."""

from __future__ import annotations

from experiments.summary import count_summary, operational_summary


def _tick(k: int, **kw) -> dict:
    rec = dict(tick=k, drives={"task": 0.85, "energy": 0.1, "novelty": 0.3}, raw_drives={},
               selected_goal="", selected_drive="task",
               policy="", policy_result="", light=1.0, humans=[], assembled=0, stored=0,
               verified=0, in_basket=0, bricks_on_table=2, button_present=True)
    rec.update(kw)
    return rec


def _sev(k: int, kind: str, **detail) -> dict:
    return {"tick": k, "kind": kind, "detail": detail}


def _goal(k: int, gid: str) -> dict:
    return {"tick": k, "kind": "goal_achieved", "goal_id": gid, "detail": {}}


def _data() -> dict:
    ticks = [_tick(k) for k in range(60)]
    for k in range(10, 20):
        ticks[k]["humans"] = ["verifier"]
    for k in range(30, 40):
        ticks[k]["humans"] = ["collector"]
    ticks[12]["selected_drive"] = "energy"
    ticks[12]["drives"] = {"task": 0.85, "energy": 1.0, "novelty": 0.3}
    for k in range(50, 60):
        ticks[k]["selected_drive"] = "novelty"
    for k in range(5, 60):
        ticks[k]["stored"] = 1
    sev = [
        _sev(3, "light_on", by="button"), _sev(4, "assembled", piece="g1"),
        _sev(14, "piece_shown", role="verifier", piece="g1"),
        _sev(15, "operator_satisfied", role="verifier"),
        _sev(36, "operator_satisfied", role="collector"), _sev(39, "basket_taken", pieces=3.0),
        _sev(40, "button_removed"), _sev(45, "light_on", by="helper"),
        _sev(48, "bricks_ran_out", taken=2.0), _sev(55, "bricks_refilled", by="helper", count=4.0),
    ]
    mev = [_goal(3, "G4"), _goal(14, "G6"), _goal(33, "G5"), _goal(45, "G3"), _goal(55, "G3"),
           {"tick": 56, "kind": "edge_learned", "goal_id": "G3",
            "detail": {"src": "G8", "dst": "G3", "rule": "subgoal"}}]
    kinds = {"task": "operational", "energy": "operational", "novelty": "cognitive"}
    return {"ticks": ticks, "sim_events": sev, "motivation_events": mev, "policy_results": [],
            "drive_kinds": kinds}


def test_every_stage_found_in_a_complete_timeline() -> None:
    s = operational_summary(_data())
    assert {k for k, v in s["stages"].items() if not v["ok"]} == set()
    assert s["all_stages_ok"] and s["G3_to_G8_learned"]
    assert s["stages"]["basket_filled"]["pieces_taken"] == 3


def test_each_missing_stage_is_reported() -> None:
    d = _data()
    # the learned edge the other way round (G3 -> G8) is not the paper's G8 -> G3
    d["motivation_events"][-1]["detail"] = {"src": "G3", "dst": "G8", "rule": "subgoal"}
    d["sim_events"] = [e for e in d["sim_events"]
                       if not (e["kind"] == "operator_satisfied" and e["detail"]["role"] == "collector")
                       and e["kind"] != "bricks_refilled"]
    for t in d["ticks"][50:]:
        t["selected_drive"] = ""  # the task without a reachable goal, nothing in control
    s = operational_summary(d)
    bad = {k for k, v in s["stages"].items() if not v["ok"]}
    assert bad == {"G3_learned_as_subgoal_of_G8", "basket_filled", "helper_refilled_after_run_out",
                   "novelty_took_over"}
    assert not s["all_stages_ok"]


def test_a_need_for_light_during_a_visit_must_be_served() -> None:
    d = _data()
    d["ticks"][12]["selected_drive"] = "human"  # the energy need strongest, not served (G3 held)
    st = operational_summary(d)["stages"]["interrupted_for_light"]
    assert st["arose"] and not st["ok"] and st["needed"] == [12]


def test_a_stage_whose_situation_never_came_is_listed_not_shown() -> None:
    d = _data()
    d["ticks"][12]["selected_drive"] = "human"
    d["ticks"][12]["drives"] = {"task": 0.85, "energy": 0.5, "novelty": 0.3}  # light never low in a visit
    for t in d["ticks"][48:]:
        t["selected_drive"] = "energy"  # the helper, called for light, brought bricks too
        t["drives"] = {"task": 0.85, "energy": 0.9, "novelty": 0.3}
    s = operational_summary(d)
    assert s["all_stages_ok"]
    assert set(s["not_arisen"]) == {"interrupted_for_light", "novelty_took_over"}
    assert not s["stages"]["novelty_took_over"]["arose"]
    assert operational_summary(_data())["not_arisen"] == []


def test_counts_include_pieces_the_collector_took() -> None:
    c = count_summary(_data())
    assert c["assembled"] == 1 and c["verified"] == 1 and c["in_basket"] == 3
    assert c["dark_fraction"] == 0.0


def test_a_piece_that_fell_apart_and_was_assembled_again_counts_once() -> None:
    data = _data()
    data["sim_events"] += [_sev(50, "fell_apart", piece="g1"), _sev(55, "assembled", piece="g1", orange="o1")]
    assert count_summary(data)["assembled"] == 1


def test_a_stored_piece_that_came_apart_during_the_verifier_s_visit_is_not_required() -> None:
    """Two pieces stored at arrival, one fell apart before it was shown: the verifier's
    thumbs-up for the other one is the stage (the simulator's verifier wants it no more)."""
    d = _data()
    for t in d["ticks"][5:]:
        t["stored"] = 2
    assert not operational_summary(d)["stages"]["verifier_shown_stored_pieces"]["ok"]
    d["sim_events"].append(_sev(12, "fell_apart", piece="g2"))
    st = operational_summary(d)["stages"]["verifier_shown_stored_pieces"]
    assert st["ok"] and st["came_apart"] == 1, st
    # one that came apart after it was shown still had to be shown
    d["sim_events"][-1] = _sev(16, "fell_apart", piece="g1")
    assert not operational_summary(d)["stages"]["verifier_shown_stored_pieces"]["ok"]


def test_counts_come_from_the_last_tick_with_the_simulators_truth() -> None:
    d = _data()
    d["ticks"][-1]["in_basket"] = 2
    d["ticks"].append(_tick(60, light=float("nan"), stored=0, in_basket=0))  # the stack stopping
    assert operational_summary(d)["stored_at_end"] == 1
    assert count_summary(d)["in_basket"] == 3 + 2
