"""The executive's LTM cache: caught up to a motivation state's ``ltm_seq``, its own writes at once."""

from __future__ import annotations

import pytest

from motive.ltm_client import LtmClient
from motive.messages.ltm import Model
from services.policies.knowledge import Knowledge

pytestmark = pytest.mark.multiprocess


@pytest.fixture
def ltm(stack, tmp_path):
    stack.start_service("ltm", "--set", f"db_path={tmp_path / 'ltm.sqlite'}")
    stack.wait_alive(["ltm"])
    return stack


def test_a_goal_written_by_motivation_is_known_once_caught_up_to_its_seq(ltm) -> None:
    with ltm.bus("policies") as bus, ltm.bus("motivation") as mbus:
        kn = Knowledge(bus)
        try:
            assert kn.loaded.wait(10)
            reply = LtmClient(mbus, writer="motivation").put_goal(
                id="V7", name="virtual_push_V7", predicate="objects_moved > 0.02", origin="virtual")
            assert kn.caught_up(reply.last_seq, 5.0)
            goal = kn.goal("V7")  # no waiting beyond the seq
            assert goal is not None and goal.origin == "virtual"
            assert [g.id for g in kn.virtual_goals()] == ["V7"]
            assert kn.late == 0
            assert not kn.caught_up(reply.last_seq + 100, 0.3) and kn.late == 1
        finally:
            kn.close()


def test_its_own_model_and_context_counts_are_there_before_the_ltm_has_them(ltm) -> None:
    with ltm.bus("policies") as bus, ltm.bus("motivation") as mbus:
        LtmClient(mbus, writer="motivation").put_goal(
            id="V7", name="virtual_push_V7", predicate="objects_moved > 0.02", origin="virtual")
        kn = Knowledge(bus)
        try:
            assert kn.loaded.wait(10)
            m = Model(id="um_V7", kind="utility", goal="V7", weights=b"\x01\x02")
            kn.put_model(m)
            assert kn.model("um_V7") is m  # queued write; the cache answers at once
            for success in (True, True, False):
                kn.record("V7", "um_V7", {"light_on": 1.0}, success, tick=3)
            assert kn.flush(10)
            stored = kn.client.get_model("um_V7")
            assert stored.weights == b"\x01\x02"
            # the feed's echo of our own writes does not set the counts back
            (ctx,) = kn.contexts_for("V7")
            assert (ctx.successes, ctx.failures) == (2, 1)
        finally:
            kn.close()
