"""Scoring a run from its timeline: counts, event times and the Fig. 10 stages.

Every figure here is computed from what the external observer saw (sim/truth,
sim/events, motivation and policy messages). Nothing is assumed.
"""

from __future__ import annotations

from typing import Any

from experiments.plots import presence_spans


def _first(events: list[dict[str, Any]], kind: str, **match: str) -> int | None:
    for e in events:
        if e["kind"] == kind and all(e.get(k) == v or e.get("detail", {}).get(k) == v
                                     for k, v in match.items()):
            return int(e["tick"])
    return None


def _achieved(data: dict[str, Any], goal: str, start: int = -1, end: int = 10**9) -> list[int]:
    return [
        int(e["tick"])
        for e in data["motivation_events"]
        if e["kind"] == "goal_achieved" and e["goal_id"] == goal and start <= e["tick"] < end
    ]


def _edge_history(data: dict[str, Any], parent: str, child: str) -> tuple[list[int], list[int]]:
    """Ticks at which the sub-goal edge parent -> child (child a sub-goal of parent) was
    learned, and ticks at which it was forgotten (extinction down to evidence 0).

    The learner's event names the edge in its detail: ``src`` the parent, ``dst`` the sub-goal;
    ``rule`` "extinction" marks a loss of evidence.
    """
    learned: list[int] = []
    forgotten: list[int] = []
    for e in data["motivation_events"]:
        if e["kind"] != "edge_learned":
            continue
        d = e.get("detail", {})
        if str(d.get("src", "")) != parent or str(d.get("dst", "")) != child:
            continue
        if d.get("rule") == "extinction":
            if float(d.get("evidence", 0)) < 1:
                forgotten.append(int(e["tick"]))
        else:
            learned.append(int(e["tick"]))
    return learned, forgotten


def _edge_learned(data: dict[str, Any], parent: str, child: str) -> int | None:
    """Tick at which the edge parent -> child was last learned, if it still stands at the end."""
    learned, forgotten = _edge_history(data, parent, child)
    if not learned or (forgotten and forgotten[-1] >= learned[-1]):
        return None
    return learned[-1]


def _sim(events: list[dict[str, Any]], kind: str, start: int = -1, end: int = 10**9,
         **match: str) -> list[dict[str, Any]]:
    return [e for e in events if e["kind"] == kind and start <= e["tick"] < end
            and all(e.get("detail", {}).get(k) == v for k, v in match.items())]


def _last_observed(ticks: list[dict[str, Any]]) -> dict[str, Any]:
    """The last tick the simulator's truth came in for: the stack may tick on a few steps
    while it stops, and the very last record can hold only the motivation's state (its
    counts 0: a run's summary once read 0 pieces, 0 verified)."""
    seen = [t for t in ticks if t.get("light") == t.get("light")]  # light is NaN without truth
    return seen[-1] if seen else {}


def _strongest_operational(tick: dict[str, Any], kinds: dict[str, str]) -> str:
    """The operational drive with the highest weighted value at ``tick`` ("" if none is > 0)."""
    ops = {d: v for d, v in tick["drives"].items() if kinds.get(d, "operational") == "operational" and v > 0}
    return max(ops, key=lambda d: ops[d]) if ops else ""


def operational_summary(data: dict[str, Any]) -> dict[str, Any]:
    """The summary.json of the operational run, with the Fig. 10 stages checked.

    Two stages are behaviours in a situation that a timing can leave out: the interruption for
    light needs the energy need to become the strongest while an operator is there (the light
    falls every ~48 steps, a visit lasts 20-80), and novelty's turn needs the task drive to be
    left without a reachable goal after the run-out (a helper called for light just then
    brings bricks as well). Such a stage records ``arose``; if the situation never came, it is
    ``ok`` and listed in ``not_arisen``, never counted as shown.
    """
    ticks = data["ticks"]
    kinds: dict[str, str] = data.get("drive_kinds", {})
    sev = data["sim_events"]
    last = _last_observed(ticks)
    verifier = presence_spans(ticks, "verifier")
    collector = presence_spans(ticks, "collector")
    removed = _first(sev, "button_removed")
    ran_out = _first(sev, "bricks_ran_out")
    light_on = [e for e in sev if e["kind"] == "light_on"]
    by_button = [e["tick"] for e in light_on if e.get("detail", {}).get("by") == "button"]
    by_helper = [e["tick"] for e in light_on if e.get("detail", {}).get("by") == "helper"]

    def at(tick: int, field: str) -> int:
        rec = next((t for t in ticks if t["tick"] >= tick), last)
        return int(rec.get(field, 0)) if rec else 0

    stages: dict[str, dict[str, Any]] = {}
    stages["light_restored_by_switch"] = {
        "ok": bool(by_button) and bool(_achieved(data, "G4")),
        "ticks": by_button, "G4_achieved": _achieved(data, "G4"),
    }
    after = removed if removed is not None else 10**9
    stages["light_restored_by_asking"] = {
        "ok": removed is not None and any(t >= after for t in by_helper)
        and bool(_achieved(data, "G3", after)),
        "ticks": [t for t in by_helper if t >= after], "G3_achieved": _achieved(data, "G3", after),
    }
    if verifier:
        a, b = verifier[0]
        stored_before = at(a, "stored")
        shown = _achieved(data, "G6", a, b)
        pieces_shown = _sim(sev, "piece_shown", a, b + 1, role="verifier")
        thumbs = _sim(sev, "operator_satisfied", a, b + 1, role="verifier")
        # pieces that came apart (fell over) during the visit before being shown: the verifier
        # wants them no more (sim operators), they cannot be shown
        shown_at = {e.get("detail", {}).get("piece"): e["tick"] for e in pieces_shown}
        fell = {e.get("detail", {}).get("piece") for e in _sim(sev, "fell_apart", a, b + 1)
                if shown_at.get(e.get("detail", {}).get("piece"), 10**9) > e["tick"]}
        stages["verifier_shown_stored_pieces"] = {
            # thumbs-up (the verifier saw every piece stored when it came) and the robot's G6
            "ok": bool(thumbs) and len(pieces_shown) >= max(1, stored_before - len(fell)) and bool(shown),
            "present": [a, b], "stored_at_arrival": stored_before, "came_apart": len(fell),
            "G6_achieved": len(shown), "pieces_shown": len(pieces_shown),
            "thumbs_up": thumbs[0]["tick"] if thumbs else None,
        }
    if collector:
        a, b = collector[0]
        thumbs = _sim(sev, "operator_satisfied", a, b + 1, role="collector")
        taken = _sim(sev, "basket_taken", a, b + 2)
        g5 = _achieved(data, "G5", a, b + 1)
        stages["basket_filled"] = {
            # the collector's thumbs-up: the basket holds its target (sim truth), by G5 puts
            "ok": bool(thumbs) and bool(g5),
            "present": [a, b], "G5_achieved": len(g5),
            "pieces_taken": int(taken[0].get("detail", {}).get("pieces", 0)) if taken else 0,
            "thumbs_up": thumbs[0]["tick"] if thumbs else None,
        }
    humans_spans = verifier + collector
    visiting = [t for t in ticks if any(a <= t["tick"] < b for a, b in humans_spans)]
    interrupted = [t["tick"] for t in visiting if t["selected_drive"] == "energy"]
    # the energy need the strongest operational one while an operator is there
    needed = [t["tick"] for t in visiting if _strongest_operational(t, kinds) == "energy"]
    stages["interrupted_for_light"] = {
        "ok": bool(interrupted) or not needed, "arose": bool(needed or interrupted),
        "ticks": interrupted[:20], "needed": needed[:20],
    }
    if ran_out is not None:
        after_out = [t for t in ticks if t["tick"] >= ran_out]
        nov = [t["tick"] for t in after_out if t["selected_drive"] == "novelty"]
        # the task the strongest operational drive, but no operational drive in control: the
        # task had no reachable goal and no other need had one either
        idle = [t["tick"] for t in after_out if _strongest_operational(t, kinds) == "task"
                and kinds.get(t["selected_drive"], "") != "operational"]
        stages["novelty_took_over"] = {
            "ok": bool(nov) or not idle, "arose": bool(idle or nov),
            "first": nov[0] if nov else None, "ticks_selected": len(nov), "task_idle": idle[:20],
        }
        refills = _sim(sev, "bricks_refilled", ran_out, by="helper")
        stages["helper_refilled_after_run_out"] = {
            "ok": bool(refills), "ticks": [e["tick"] for e in refills],
            "G3_achieved": _achieved(data, "G3", ran_out),
        }
    learned = _edge_learned(data, "G8", "G3")
    ever, forgotten = _edge_history(data, "G8", "G3")
    stages["G3_learned_as_subgoal_of_G8"] = {
        # the edge stands at the end of the run (learned, and not forgotten since)
        "ok": learned is not None, "tick": learned, "learned": ever, "forgotten": forgotten,
    }

    return {
        "steps": len(ticks),
        "assembled": int(last.get("assembled", 0)) + int(last.get("stored", 0)) + int(last.get("in_basket", 0)),
        "stored_at_end": int(last.get("stored", 0)),
        "verified": int(last.get("verified", 0)),
        "in_basket": int(last.get("in_basket", 0)),
        "G7_achieved": len(_achieved(data, "G7")),
        "events": {
            "verifier_present": verifier, "collector_present": collector,
            "button_removed": removed, "bricks_ran_out": ran_out,
            "light_on_by_button": by_button, "light_on_by_helper": by_helper,
        },
        "G3_to_G8_learned": learned is not None,
        "stages": stages,
        "all_stages_ok": all(s["ok"] for s in stages.values()),
        "not_arisen": [k for k, s in stages.items() if not s.get("arose", True)],
    }


def count_summary(data: dict[str, Any]) -> dict[str, Any]:
    """Assembled and verified parts of a run (Fig. 9), plus how dark it got.

    Counts come from the simulator's events (a piece the collector took away still counts):
    ``assembled`` pieces assembled, less those that fell over and came apart (its bricks,
    assembled again, count once more), ``verified`` pieces shown to the verifier,
    ``in_basket`` pieces the collector took (or still in the basket at the end).
    """
    ticks = data["ticks"]
    sev = data["sim_events"]
    last = _last_observed(ticks)
    lights = [t["light"] for t in ticks if t["light"] == t["light"]]
    dark = sum(1 for x in lights if x < 0.3) / len(lights) if lights else 0.0
    taken = sum(int(e.get("detail", {}).get("pieces", 0)) for e in sev if e["kind"] == "basket_taken")
    return {
        "assembled": max(0, sum(1 for e in sev if e["kind"] == "assembled")
                         - sum(1 for e in sev if e["kind"] == "fell_apart")),
        "verified": sum(1 for e in sev if e["kind"] == "piece_shown"),
        "in_basket": taken + int(last.get("in_basket", 0)),
        "dark_fraction": round(dark, 3),
        "steps": len(ticks),
    }
