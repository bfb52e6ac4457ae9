"""The benchmark's shortcut check (agents.harness.no_touch): ignoring the touches scores nothing."""

import gymnasium
import pytest

import envs  # noqa: F401  (registers TactilePose-v0)
from agents.harness.no_touch import GUESSES, no_touch_success


@pytest.mark.slow
@pytest.mark.parametrize("obj, symmetric", [("bunny", False), ("bottle", True)])
def test_no_estimator_that_ignores_the_touches_scores_on_the_default_task(obj, symmetric):
    """The issue's target: <= 3 % success (ADD(-S) < 1 cm) over 200 seeds for the prior, the
    origin upright with the prior's yaw, and the mean truth of the earlier resets (measured:
    0-1 % on the bunny and the bottle, on standard, wide and global alike)."""
    env = gymnasium.make("TactilePose-v0", object=obj)
    rates = no_touch_success(env, 200, symmetric)
    env.close()
    assert set(rates) == set(GUESSES)
    assert max(rates.values()) <= 0.03, rates


@pytest.mark.slow
def test_the_paper_protocol_keeps_its_shortcut():
    """The seed's protocol (truth upright at the origin) is kept for the reproduction only: there
    the origin-upright guess with the prior's yaw succeeds often (measured: 37.5 % by ADD on the
    bunny over 200 seeds; 100 % by ADD-S on the bottle)."""
    env = gymnasium.make("TactilePose-v0", task="paper")
    rates = no_touch_success(env, 100, symmetric=False)
    env.close()
    assert rates["origin_upright"] > 0.2 and rates["prior"] < 0.03
    with pytest.raises(ValueError, match="resets must be an integer >= 1"):
        no_touch_success(env, 0, symmetric=False)
