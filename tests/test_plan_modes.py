"""agents.plan_modes: the information between the planning hypotheses' modes and within them."""

from __future__ import annotations

import numpy as np
import pytest

from agents.belief_moves import offsets_to_poses
from agents.config import BeliefAgentConfig
from agents.information import touch_information
from agents.plan_modes import mode_score, plan_modes, within_modes

POINTS = np.random.default_rng(0).uniform(-0.05, 0.05, (200, 3))  # an object 10 cm across
SIGMA = 0.005


def _info(travel, w):
    return lambda i: touch_information(travel[i], w[i], SIGMA)


def test_poses_within_the_radius_of_a_modes_first_pose_share_its_label():
    near = offsets_to_poses(np.eye(4), np.array([[0, 0, 0, 0, 0, 0], [0.002, 0, 0, 0, 0, 0.01]]))
    turned = offsets_to_poses(np.eye(4), np.array([[0, 0, 0, 0, 0, np.pi / 2]] * 2))
    turned[1, 0, 3] += 0.003
    poses = np.concatenate([near[:1], turned[:1], near[1:], turned[1:]])
    assert plan_modes(poses, POINTS, 0.02).tolist() == [0, 1, 0, 1]
    assert plan_modes(poses, POINTS, 1e-4).tolist() == [0, 1, 2, 3]  # each its own mode
    with pytest.raises(ValueError, match="radius=0.0"):
        plan_modes(poses, POINTS, 0.0)


def test_a_ray_between_modes_keeps_its_score_and_a_ray_within_them_is_discounted():
    # Two modes {0, 1} and {2, 3}. Ray 0: mode 0 touches, mode 1 misses (between the modes);
    # ray 1: each mode's two hypotheses 10 σ apart, the modes alike (within them). Both tell
    # ln 2 nats about K; only ray 0 tells anything about the mode.
    travel = np.array([[0.10, 0.10], [0.10, 0.15], [np.nan, 0.10], [np.nan, 0.15]])
    w = np.full(4, 0.25)
    labels = np.array([0, 0, 1, 1])
    full = touch_information(travel, w, SIGMA)
    assert full == pytest.approx([np.log(2.0)] * 2)
    within = within_modes(labels, w, _info(travel, w))  # I(Z; K | C)
    assert within == pytest.approx([0.0, np.log(2.0)])
    for beta in (0.0, 0.1, 0.5):
        score = mode_score(full, labels, w, _info(travel, w), beta)
        assert score == pytest.approx([np.log(2.0), beta * np.log(2.0)])
    assert mode_score(full, labels, w, None, 1.0) is full  # β = 1: I(Z; K), nothing computed


@pytest.mark.parametrize("seed", range(5))
def test_the_split_is_the_chain_rule(seed):
    rng = np.random.default_rng(seed)
    K, C = 12, 30
    travel = rng.uniform(0.0, 0.05, (K, C))
    travel[rng.random((K, C)) < 0.3] = np.nan  # misses
    w = rng.uniform(0.1, 1.0, K)
    labels = rng.integers(3, size=K)
    full = touch_information(travel, w, SIGMA)
    between = mode_score(full, labels, w, _info(travel, w), 0.0)  # I(Z; C)
    assert np.all(between >= -1e-12) and np.all(between <= full + 1e-12)  # data processing
    one = mode_score(full, np.zeros(K, int), w, _info(travel, w), 0.3)
    assert one == pytest.approx(0.3 * full)  # a single mode: β I(Z; K), the same argmax
    each = mode_score(full, np.arange(K), w, _info(travel, w), 0.3)
    assert np.array_equal(each, full)  # every hypothesis its own mode: nothing within


def test_the_settings_are_checked_and_default_to_i_z_k():
    assert BeliefAgentConfig().plan_within == 1.0
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="plan_within"):
            BeliefAgentConfig(plan_within=bad)
    with pytest.raises(ValueError, match="plan_mode_radius"):
        BeliefAgentConfig(plan_mode_radius=0.0)
