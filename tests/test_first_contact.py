"""docs/examples/first_contact.py: paired episodes played until the first contact."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from _examples import load_example

import envs  # noqa: F401  (registers TactilePose-v0)


def _module():
    return load_example("first_contact")


@pytest.mark.slow
def test_first_contacts_are_touch_indices_and_repeat_per_seed():
    m = _module()
    env = gymnasium.make("TactilePose-v0", object="bracket", task="global")
    try:
        first = m.first_contacts(env, "random", [3, 4, 5], touches=4)
        again = m.first_contacts(env, "random", [3, 4, 5], touches=4)
    finally:
        env.close()
    assert first.shape == (3,) and np.all((first >= 1) & (first <= 5))  # 5: none by touch 4
    np.testing.assert_array_equal(first, again)  # same seed, same episode


@pytest.mark.slow
def test_mi_touches_the_bunny_at_once_on_the_standard_task():
    m = _module()
    env = gymnasium.make("TactilePose-v0", object="bunny", task="standard")
    try:
        first = m.first_contacts(env, "mi", [0, 1], touches=3)
    finally:
        env.close()
    assert np.all(first <= 2)  # a ±50 mm prior: the object fills most rays aimed at it


def test_the_summary_counts_shares_and_pairs_against_the_first_agent():
    lines = _module().summary({"a": np.array([1, 5, 11]), "b": np.array([2, 21, 11])}, 20)
    assert lines[0].startswith("a: touched by touch 1: 0.33 5: 0.67 10: 0.67 15: 1.00 20: 1.00")
    assert "mean first contact 5.67" in lines[0] and "paired" not in lines[0]
    assert "20: 0.67; mean first contact 11.33 (paired against a: Wilcoxon p =" in lines[1]


def test_the_cli_refuses_no_episodes():
    with pytest.raises(SystemExit) as exc:
        _module().main(["--episodes", "0"])
    assert exc.value.code == 2
