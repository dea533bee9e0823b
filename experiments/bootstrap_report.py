"""The bootstrap run's report: which skills were learned, their Fig. 7 surfaces, the timeline.

Reads the run's own long-term memory file after the stack stopped (the utility models the
executive stored as skills) and the observer's timeline. The shape checks are the ones
Fig. 7 shows: push utility highest at distance ~0 with a speed above a threshold; grasp
utility higher the closer and the slower. A skill counts as learned when its virtual goal
was retired (the world model predicts the effect and the utility model reaches it
consistently) and its utility model passes the shape check. Also plotted: each model's
training curve (mean SGD loss per training call).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from experiments.plots import plot_timeline, plot_utility_surfaces


def classify_skill(predicate: str) -> str:
    """push or grasp, from the virtual goal's predicate (what effect it stands for)."""
    p = predicate.replace(" ", "")
    if "delta(holding)" in p or "piece_in_gripper" in p:
        return "grasp"
    if "gripper_speed" in p or "moved" in p or "focus_distance" in p:
        return "push"
    return "other"


def _grid(extent: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """Distance and speed grids over the region the robot experienced (``extent``: the 95th
    percentiles of its samples' distance and speed, at least 0.1 m and 0.1 m/s, at most 0.3):
    outside it the model was never fitted and its values are extrapolation."""
    dm, vm = extent if extent is not None else (0.3, 0.3)
    return (np.linspace(0.0, float(np.clip(dm, 0.1, 0.3)), 31),
            np.linspace(0.0, float(np.clip(vm, 0.1, 0.3)), 31))


def push_shape_ok(value: Any, extent: tuple[float, float] | None = None) -> dict[str, Any]:
    """Highest utility at distance ~0 with speed above a threshold."""
    d, v = _grid(extent)
    dd, vv = np.meshgrid(d, v)
    z = value(dd.ravel(), vv.ravel()).reshape(dd.shape)
    i, j = np.unravel_index(np.argmax(z), z.shape)
    near, far = z[:, :4].mean(), z[:, -4:].mean()
    slow, fast = z[:3, :4].mean(), z[-10:, :4].mean()
    return {"ok": bool(d[j] <= 0.05 and v[i] > 0.0 and near > far and fast > slow),
            "grid_max": [float(d[-1]), float(v[-1])],
            "argmax_distance": float(d[j]), "argmax_speed": float(v[i]),
            "near_minus_far": float(near - far), "fast_minus_slow_at_contact": float(fast - slow)}


def grasp_shape_ok(value: Any, extent: tuple[float, float] | None = None) -> dict[str, Any]:
    """Utility higher the closer and the slower."""
    d, v = _grid(extent)
    dd, vv = np.meshgrid(d, v)
    z = value(dd.ravel(), vv.ravel()).reshape(dd.shape)
    by_distance = np.diff(z.mean(axis=0))
    by_speed = np.diff(z.mean(axis=1))
    return {"ok": bool((by_distance <= 1e-6).mean() > 0.8 and (by_speed <= 1e-6).mean() > 0.8),
            "grid_max": [float(d[-1]), float(v[-1])],
            "decreasing_in_distance": float((by_distance <= 1e-6).mean()),
            "decreasing_in_speed": float((by_speed <= 1e-6).mean())}


def plot_training_curves(models: list[tuple[str, list[float]]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for label, curve in models:
        ax.plot(range(len(curve)), curve, label=label)
    ax.set_xlabel("training call (one per learning tick)")
    ax.set_ylabel("mean squared error")
    ax.set_yscale("log")
    ax.set_title("utility models: training curves")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
                        "retired": goal.retired if goal else False,
                        # retired because mastered, not dropped as unreachable
                        "mastered": bool(goal and goal.retired and "[abandoned]" not in goal.doc)})
        return out
    finally:
        store.close()


def bootstrap_summary(data: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    from services.policies.utility import UtilityModel

    plot_timeline(data, run_dir / "timeline.png")
    models = learned_models(run_dir)
    surfaces, skills, curves = [], {}, []
    ev = data["motivation_events"]
    created = [e for e in ev if e["kind"] == "virtual_goal_created"]
    retired = [e for e in ev if e["kind"] == "virtual_goal_retired"]
    created_at = {e["goal_id"]: e["tick"] for e in created}
    retired_at = {e["goal_id"]: e["tick"] for e in retired if e.get("detail", {}).get("mastered", 1.0) > 0.5}
    for entry in models:
        um = UtilityModel.from_model(entry["model"])
        skill = entry["skill"]
        st = entry["model"].stats
        extent = (st["distance_p95"], st["gripper_speed_p95"]) if "gripper_speed_p95" in st else None
        check = push_shape_ok(um.value, extent) if skill == "push" else grasp_shape_ok(um.value, extent)
        skills.setdefault(skill, []).append({
            "model": entry["model"].id, "goal": entry["goal"], "predicate": entry["predicate"],
            "retired": entry["retired"], "mastered": entry["mastered"],
            "samples": entry["model"].stats.get("samples", 0),
            "reached": entry["model"].stats.get("reached", 0),
            "created_tick": created_at.get(entry["goal"]), "retired_tick": retired_at.get(entry["goal"]),
            "shape": check,
        })
        surfaces.append((f"{skill} ({entry['model'].id})", lambda d, v, um=um: um.value(d, v)))
        if entry["model"].curve:
            curves.append((f"{skill} ({entry['model'].id})", list(entry["model"].curve)))
    if surfaces:
        plot_utility_surfaces(surfaces, run_dir / "fig7_utility_models.png")
    if curves:
        plot_training_curves(curves, run_dir / "fig7_training_curves.png")

    def learned(skill: str) -> bool:
        return any(s["shape"]["ok"] and s["mastered"] for s in skills.get(skill, []))

    def retired_tick(skill: str) -> int | None:
        ticks = [s["retired_tick"] for s in skills.get(skill, []) if s["retired_tick"] is not None]
        return min(ticks) if ticks else None

    return {
        "steps": len(data["ticks"]),
        "virtual_goals_created": [(e["tick"], e["goal_id"]) for e in created],
        "virtual_goals_retired": [(e["tick"], e["goal_id"]) for e in retired],
        "skills": skills,
        "push_retired_tick": retired_tick("push"),
        "grasp_retired_tick": retired_tick("grasp"),
        "push_learned": learned("push"),
        "grasp_learned": learned("grasp"),
        "both_learned": learned("push") and learned("grasp"),
    }
