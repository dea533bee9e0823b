"""The figures a reader compares against the paper: Fig. 10 a-c, Fig. 9, Fig. 7."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DRIVE_COLOURS = {
    "task": "tab:blue",
    "human": "tab:orange",
    "energy": "tab:green",
    "novelty": "tab:purple",
    "effectance": "tab:red",
    "maintenance": "tab:gray",
    "integrity": "tab:brown",
}
ROLE_SHADE = {"verifier": ("gold", 0.25), "collector": ("gray", 0.25), "helper": ("pink", 0.2)}


def presence_spans(ticks: list[dict[str, Any]], role: str) -> list[tuple[int, int]]:
    """[start, end) tick spans during which ``role`` was in view."""
    spans, start = [], None
    for t in ticks:
        here = role in t["humans"]
        if here and start is None:
            start = t["tick"]
        elif not here and start is not None:
            spans.append((start, t["tick"]))
            start = None
    if start is not None:
        spans.append((start, ticks[-1]["tick"] + 1))
    return spans


def _shade(ax: Any, ticks: list[dict[str, Any]], button_removed: int | None) -> None:
    for role, (colour, alpha) in ROLE_SHADE.items():
        for a, b in presence_spans(ticks, role):
            ax.axvspan(a, b, color=colour, alpha=alpha, lw=0)
            ax.axvline(a, color="k", ls=":", lw=0.8)
            ax.axvline(b, color="k", ls=":", lw=0.8)
    if button_removed is not None:
        ax.axvline(button_removed, color="k", lw=1.5)


def _events_at(events: list[dict[str, Any]], kind: str) -> list[int]:
    return [e["tick"] for e in events if e["kind"] == kind]


def plot_fig10(data: dict[str, Any], out_dir: Path) -> list[Path]:
    """Fig. 10 a (drives), b (goals achieved), c (policies used) as PNGs."""
    ticks = data["ticks"]
    if not ticks:
        return []
    removed = _events_at(data["sim_events"], "button_removed")
    button_removed = removed[0] if removed else None
    xs = [t["tick"] for t in ticks]
    paths = []

    fig, ax = plt.subplots(figsize=(12, 4))
    names = sorted({n for t in ticks for n in t["drives"]})
    for n in names:
        ax.plot(xs, [t["drives"].get(n, float("nan")) for t in ticks], label=n,
                color=DRIVE_COLOURS.get(n), lw=1.2)
    _shade(ax, ticks, button_removed)
    ax.set(xlabel="time step", ylabel="weighted drive value", title="Fig. 10a: drives",
           ylim=(-0.02, 1.05), xlim=(xs[0], xs[-1]))
    ax.legend(loc="upper right", ncol=len(names), fontsize=8)
    paths.append(_save(fig, out_dir / "fig10a_drives.png"))

    achieved = [e for e in data["motivation_events"] if e["kind"] == "goal_achieved"]
    goals = sorted({e["goal_id"] for e in achieved}, key=_goal_order)
    fig, ax = plt.subplots(figsize=(12, 3.5))
    for i, g in enumerate(goals):
        ts = [e["tick"] for e in achieved if e["goal_id"] == g]
        ax.scatter(ts, [i] * len(ts), marker="|", s=200)
    _shade(ax, ticks, button_removed)
    ax.set_yticks(range(len(goals)), goals)
    ax.set(xlabel="time step", title="Fig. 10b: goals achieved", xlim=(xs[0], xs[-1]))
    paths.append(_save(fig, out_dir / "fig10b_goals.png"))

    runs = _policy_runs(ticks)
    policies = sorted({p for p, _, _ in runs})
    fig, ax = plt.subplots(figsize=(12, 3.5))
    for p, a, b in runs:
        ax.broken_barh([(a, b - a)], (policies.index(p) - 0.35, 0.7))
    _shade(ax, ticks, button_removed)
    ax.set_yticks(range(len(policies)), policies)
    ax.set(xlabel="time step", title="Fig. 10c: policies used", xlim=(xs[0], xs[-1]))
    paths.append(_save(fig, out_dir / "fig10c_policies.png"))
    return paths


def _goal_order(g: str) -> tuple[int, str]:
    digits = "".join(c for c in g if c.isdigit())
    return (int(digits) if digits else 999, g)


def _policy_runs(ticks: list[dict[str, Any]]) -> list[tuple[str, int, int]]:
    runs: list[tuple[str, int, int]] = []
    cur, start = "", 0
    for t in ticks:
        p = t["policy"] if t["policy_result"] == "running" or t["policy"] else ""
        if p != cur:
            if cur:
                runs.append((cur, start, t["tick"]))
            cur, start = p, t["tick"]
    if cur:
        runs.append((cur, start, ticks[-1]["tick"] + 1))
    return runs


def plot_fig9(rows: list[dict[str, Any]], out: Path) -> Path:
    """Fig. 9: assembled (left) and verified (right) parts per case and scenario."""
    cases = sorted({r["case"] for r in rows})
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=False)
    width = 0.8 / max(1, len(cases))
    for ax, metric in zip(axes, ("assembled", "verified"), strict=True):
        for i, c in enumerate(cases):
            vals = [next((r[metric] for r in rows if r["case"] == c and r["scenario"] == s), 0)
                    for s in scenarios]
            ax.bar([j + i * width for j in range(len(scenarios))], vals, width, label=f"case {c}")
        ax.set_xticks([j + 0.4 - width / 2 for j in range(len(scenarios))], scenarios)
        ax.set(title=f"{metric} parts", ylabel="count")
    axes[1].legend(fontsize=8)
    fig.suptitle("Fig. 9: coefficient study (400 steps)")
    return _save(fig, out)


def plot_utility_surfaces(
    models: Sequence[tuple[str, Callable[[Any, Any], Any]]],
    out: Path,
    distance_max: float = 0.3,
    speed_max: float = 0.3,
) -> Path:
    """Fig. 7: expected utility over (distance to object, gripper speed) for each model."""
    import numpy as np

    d = np.linspace(0, distance_max, 40)
    v = np.linspace(0, speed_max, 40)
    dd, vv = np.meshgrid(d, v)
    fig = plt.figure(figsize=(6 * len(models), 4.5))
    for i, (name, fn) in enumerate(models):
        ax = fig.add_subplot(1, len(models), i + 1, projection="3d")
        zz = fn(dd, vv)
        ax.plot_surface(dd, vv, zz, cmap="viridis")
        ax.set(xlabel="distance (m)", ylabel="gripper speed (m/s)", zlabel="expected utility",
               title=name)
    fig.suptitle("Fig. 7: learnt utility models")
    return _save(fig, out)


def plot_timeline(data: dict[str, Any], out: Path) -> Path:
    """Drives and selected goal over time (the bootstrap run)."""
    ticks = data["ticks"]
    xs = [t["tick"] for t in ticks]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(12, 5), sharex=True)
    for n in sorted({n for t in ticks for n in t["drives"]}):
        ax1.plot(xs, [t["drives"].get(n, float("nan")) for t in ticks], label=n,
                 color=DRIVE_COLOURS.get(n))
    ax1.legend(fontsize=8)
    ax1.set(ylabel="weighted drive")
    goals = sorted({t["selected_goal"] for t in ticks if t["selected_goal"]}, key=_goal_order)
    ax2.scatter(xs, [goals.index(t["selected_goal"]) if t["selected_goal"] in goals else -1
                     for t in ticks], s=4)
    ax2.set_yticks(range(len(goals)), goals)
    ax2.set(xlabel="time step", ylabel="selected goal")
    return _save(fig, out)


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
