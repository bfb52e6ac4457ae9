"""docs/examples/thin_walls.py: how often a contact's nearest sample faces the other way."""

from __future__ import annotations

from _examples import load_example


def _module():
    return load_example("thin_walls")


def test_on_a_thick_object_no_contact_is_scored_on_the_far_side():
    r = _module().facing_away("bunny", "standard", episodes=1, touches=12)
    assert r["contacts"] >= 3
    assert r["oriented"] == 0.0 and r["nearest_true"] == 0.0  # the bunny has no thin walls
    assert 0.0 <= r["nearest"] <= 0.1
