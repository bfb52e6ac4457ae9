"""docs/examples/thin_walls.py: how often a contact's nearest sample faces the other way."""

from __future__ import annotations

import importlib.util
import pathlib

PATH = pathlib.Path(__file__).resolve().parents[1] / "docs" / "examples" / "thin_walls.py"


def _module():
    spec = importlib.util.spec_from_file_location("thin_walls", PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_on_a_thick_object_no_contact_is_scored_on_the_far_side():
    r = _module().facing_away("bunny", "standard", episodes=1, touches=12)
    assert r["contacts"] >= 3
    assert r["oriented"] == 0.0 and r["nearest_true"] == 0.0  # the bunny has no thin walls
    assert 0.0 <= r["nearest"] <= 0.1
