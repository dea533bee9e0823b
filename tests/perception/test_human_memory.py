"""Humans hidden for a frame or two stay present (services/perception/humans.py)."""

from __future__ import annotations

import pytest

from services.perception.humans import Human, PresenceMemory


def _collector(thumbs: bool = False) -> Human:
    return Human(2, "collector", thumbs, 60.0, 120.0, 40.0)


def test_a_badge_hidden_for_up_to_keep_frames_stays_present_then_is_forgotten() -> None:
    m = PresenceMemory(keep=2)
    assert [h.role for h in m.update([_collector()])] == ["collector"]
    assert [h.role for h in m.update([])] == ["collector"]  # the arm passes in front
    assert [h.role for h in m.update([])] == ["collector"]
    assert m.update([]) == []  # gone for good
    assert m.update([]) == []


def test_every_other_frame_is_no_flicker_and_the_last_thumbs_up_is_kept() -> None:
    m = PresenceMemory(keep=2)
    seen = [m.update([_collector(thumbs=True)] if k % 2 == 0 else []) for k in range(8)]
    assert all(len(s) == 1 and s[0].thumbs_up for s in seen)


def test_others_seen_and_unknown_cards_are_not_remembered() -> None:
    m = PresenceMemory(keep=3)
    card = Human(-1, "unknown", True, 200.0, 90.0, 30.0)
    m.update([_collector(), card])
    helper = Human(3, "helper", False, 160.0, 120.0, 40.0)
    now = m.update([helper])
    assert sorted(h.role for h in now) == ["collector", "helper"]
    assert PresenceMemory(keep=0).update([]) == []
    with pytest.raises(ValueError, match="keep_frames"):
        PresenceMemory(keep=-1)
