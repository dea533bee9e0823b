"""Fig. 9's law at the level of the motivation: with the operational design (drives.yaml,
Fig. 8 graph, drive_first selection) which drive takes control depends only on the order of
the coefficients, for any values with that order (no stack; percepts built by hand)."""

from __future__ import annotations

import random

import pytest

from tests.motivation.helpers import Runner, motivation

ORDERS = [("task", "human", "energy"), ("task", "energy", "human"), ("human", "task", "energy"),
          ("human", "energy", "task"), ("energy", "task", "human"), ("energy", "human", "task")]


def _coefficients(order: tuple[str, ...], rng: random.Random) -> dict[str, float]:
    """Values in [0.62, 1.0] (above c_novelty 0.6, as in the paper) with ``order`` (strongest
    first), at least 0.02 apart."""
    while True:
        vals = sorted((rng.uniform(0.62, 1.0) for _ in order), reverse=True)
        if min(a - b for a, b in zip(vals, vals[1:], strict=False)) >= 0.02:
            return dict(zip(order, vals, strict=True))


def _selected(coeffs: dict[str, float], **situation: float) -> str:
    r = Runner(motivation(coefficients=coeffs, selection="drive_first"))
    r.steps(3, **situation)  # the first step has no previous percept
    return r.step().state.selected_drive


@pytest.mark.parametrize("order", ORDERS, ids="-".join)
def test_the_strongest_coefficient_among_unmet_needs_takes_control(order) -> None:
    rng = random.Random(ORDERS.index(order))
    # light below the drive limit (0.35), the verifier waiting, bricks on the table
    waiting = dict(light=0.3, human_present=1.0, verifier_present=1.0, pieces_in_storage=1.0)
    for _ in range(6):
        c = _coefficients(order, rng)
        assert _selected(c, **waiting) == order[0], c
        # the task against the light alone (nobody there)
        dark = dict(light=0.3)
        expect = "energy" if c["energy"] > c["task"] else "task"
        assert _selected(c, **dark) == expect, c
        # the task against the verifier alone (full light)
        verifier = dict(human_present=1.0, verifier_present=1.0, pieces_in_storage=1.0)
        expect = "human" if c["human"] > c["task"] else "task"
        assert _selected(c, **verifier) == expect, c


def test_a_dimming_light_wins_while_the_robot_still_sees_only_if_energy_outranks_task() -> None:
    """c_energy > c_task: the switch is chosen above light 0.35 (the cameras still work);
    c_task > c_energy: never while the task has an available goal, even in the dark."""
    for c_e, c_t in ((1.0, 0.85), (0.75, 0.7), (0.95, 1.0), (0.7, 0.75)):
        c = {"energy": c_e, "task": c_t, "human": 0.65}
        r = Runner(motivation(coefficients=c, selection="drive_first"))
        first, goal = None, None
        for k in range(70):
            light = 1.0 - 0.015 * k
            s = r.step(light=max(0.0, light)).state
            if s.selected_drive == "energy" and first is None:
                first, goal = light, s.selected_goal
        if c_e > c_t:
            assert first is not None and first >= 0.35, (c, first)
            assert goal == "G4", (c, goal)
        else:
            assert first is None, (c, first)


def test_without_bricks_the_task_passes_control_to_novelty_whatever_its_coefficient() -> None:
    for c_t in (0.65, 0.85, 1.0):
        c = {"task": c_t, "human": 0.95, "energy": 1.0}
        s = _selected(c, brick_to_assemble=0.0, bricks_on_table=0.0)
        assert s == "novelty", c
