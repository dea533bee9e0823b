"""The bootstrap run's report: which skills were learned, their Fig. 7 surfaces, the timeline.

Reads the run's own long-term memory file after the stack stopped (the utility models the
executive stored as skills) and the observer's timeline. The shape checks are the ones
Fig. 7 shows: push utility highest at distance ~0 with a speed above a threshold; grasp
utility higher the closer and the slower.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from experiments.plots import plot_timeline, plot_utility_surfaces


def classify_skill(predicate: str) -> str:
    """push or grasp, from the virtual goal's predicate (what effect it stands for)."""
    p = predicate.replace(" ", "")
    if "holding" in p or "piece_in_gripper" in p:
        return "grasp"
    if "gripper_speed" in p or "moved" in p or "focus_distance" in p:
        return "push"
    return "other"


def push_shape_ok(value: Any) -> dict[str, Any]:
    """Highest utility at distance ~0 with speed above a threshold."""
    d = np.linspace(0.0, 0.3, 31)
    v = np.linspace(0.0, 0.3, 31)
    dd, vv = np.meshgrid(d, v)
    z = value(dd.ravel(), vv.ravel()).reshape(dd.shape)
    i, j = np.unravel_index(np.argmax(z), z.shape)
    near, far = z[:, :4].mean(), z[:, -4:].mean()
    slow, fast = z[:3, :4].mean(), z[-10:, :4].mean()
    return {"ok": bool(d[j] <= 0.05 and v[i] > 0.0 and near > far and fast > slow),
            "argmax_distance": float(d[j]), "argmax_speed": float(v[i]),
            "near_minus_far": float(near - far), "fast_minus_slow_at_contact": float(fast - slow)}


def grasp_shape_ok(value: Any) -> dict[str, Any]:
    """Utility higher the closer and the slower."""
    d = np.linspace(0.0, 0.3, 31)
    v = np.linspace(0.0, 0.3, 31)
    dd, vv = np.meshgrid(d, v)
    z = value(dd.ravel(), vv.ravel()).reshape(dd.shape)
    by_distance = np.diff(z.mean(axis=0))
    by_speed = np.diff(z.mean(axis=1))
    return {"ok": bool((by_distance <= 1e-6).mean() > 0.8 and (by_speed <= 1e-6).mean() > 0.8),
            "decreasing_in_distance": float((by_distance <= 1e-6).mean()),
            "decreasing_in_speed": float((by_speed <= 1e-6).mean())}


def learned_models(run_dir: Path) -> list[dict[str, Any]]:
    """Utility models in the run's LTM with the goal each serves."""
    from services.ltm.store import LtmStore

    db = run_dir / "ltm.sqlite"
    if not db.exists():
        return []
    store = LtmStore(db)
    try:
        _, models = store.models(kind="utility")
        _, goals = store.goals(include_retired=True)
        by_id = {g.id: g for g in goals}
        out = []
        for m in models:
            _, full = store.model(m.id)
            goal = by_id.get(m.goal)
            predicate = goal.predicate if goal else ""
            out.append({"model": full, "goal": m.goal, "predicate": predicate,
                        "origin": goal.origin if goal else "", "skill": classify_skill(predicate),
                        "retired": goal.retired if goal else False})
        return out
    finally:
        store.close()


def bootstrap_summary(data: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    from services.policies.utility import UtilityModel

    plot_timeline(data, run_dir / "timeline.png")
    models = learned_models(run_dir)
    surfaces, skills = [], {}
    for entry in models:
        um = UtilityModel.from_model(entry["model"])
        skill = entry["skill"]
        check = push_shape_ok(um.value) if skill == "push" else grasp_shape_ok(um.value)
        skills.setdefault(skill, []).append({
            "model": entry["model"].id, "goal": entry["goal"], "predicate": entry["predicate"],
            "retired": entry["retired"], "samples": entry["model"].stats.get("samples", 0),
            "shape": check,
        })
        surfaces.append((f"{skill} ({entry['model'].id})", lambda d, v, um=um: um.value(d, v)))
    if surfaces:
        plot_utility_surfaces(surfaces, run_dir / "fig7_utility_models.png")
    ev = data["motivation_events"]
    created = [e for e in ev if e["kind"] == "virtual_goal_created"]
    retired = [e for e in ev if e["kind"] == "virtual_goal_retired"]

    def learned(skill: str) -> bool:
        return any(s["shape"]["ok"] for s in skills.get(skill, []))

    return {
        "steps": len(data["ticks"]),
        "virtual_goals_created": [(e["tick"], e["goal_id"]) for e in created],
        "virtual_goals_retired": [(e["tick"], e["goal_id"]) for e in retired],
        "skills": skills,
        "push_learned": learned("push"),
        "grasp_learned": learned("grasp"),
        "both_learned": learned("push") and learned("grasp"),
    }
