"""The shipped operational scenario (Fig. 10): choices the stages depend on."""

from __future__ import annotations

from services.sim_baxter.scenario import load_scenario, scenario_path


def test_the_helper_brings_one_pair_at_a_time() -> None:
    """A helper called for light just as the bricks ran out refills the table at once; two
    pairs lasted to step 400 at the robot's 20-30 steps a piece (runs h1-d-8s, h1-e-2s: the
    table never ran empty again, G3 -> G8 was never learned); one pair is used up in time
    for the bricks to run out, novelty to explore and a request to bring the refill."""
    sc = load_scenario(scenario_path("operational"))
    assert sc.supply.helper_refill == 1
    assert sc.supply.run_out == "clear"
