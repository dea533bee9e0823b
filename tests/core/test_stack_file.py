"""What a stack adds to its entries' command lines: a lockstep clock starts after the others."""

from __future__ import annotations

from motive.stack import REPO, load_stack, service_argv


def _sets(argv: list[str]) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]


def test_the_simulator_starts_tick_0_after_every_other_service_of_its_stack() -> None:
    stack = load_stack(REPO / "deploy" / "stack.yaml")
    sim = next(e for e in stack.services if e.service == "sim_baxter")
    sets = _sets(service_argv(sim, stack))
    assert sets[0] == "start_after=[ltm,perception,motivation,policies]"
    assert sets[1:] == sim.set  # the entry's own overrides come after, so they win
    for entry in stack.services:
        if entry is not sim:  # no other service gets it, and no stack: only the entry's own
            assert _sets(service_argv(entry, stack)) == entry.set
    assert _sets(service_argv(sim)) == sim.set
