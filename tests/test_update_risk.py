"""update_risk: the expected ADD risk a touch removes, under the update's own likelihood."""

from __future__ import annotations

import numpy as np
import pytest
from _planning_scene import poses_near_identity as _poses
from _planning_scene import rays_at_origin as _rays
from scipy.special import softmax

from agents import make_agent
from agents.belief import SensorModel, Surface, offsets_to_poses
from agents.geometry import RayCaster
from agents.update_information import predicted_log_likelihood
from agents.update_risk import add_matrix, bayes_risk, update_risk
from envs.objects import resolve_object
from tiqf import metrics

MESH = resolve_object("bunny").reference_mesh
SENSOR = SensorModel()
POINTS = Surface(MESH).points[::50]


@pytest.fixture(scope="module")
def model():
    return RayCaster(MESH), Surface(MESH)


def test_the_add_matrix_is_tiqfs_add_pair_by_pair():
    poses = _poses(4, np.random.default_rng(0), 0.5)
    D = add_matrix(poses, POINTS)
    expected = [[metrics.add(a, b, POINTS) for b in poses] for a in poses]
    np.testing.assert_allclose(D, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.diag(D), 0.0, atol=1e-12)


def test_the_bayes_risk_is_that_of_the_best_answer():
    """Three poses on a line at 0, 1, 3 cm: with the mass on the first two the answer is one of
    them (risk 0.5 cm); with all the mass on one, 0."""
    D = np.array([[0.0, 0.01, 0.03], [0.01, 0.0, 0.02], [0.03, 0.02, 0.0]])
    assert bayes_risk(D, np.array([0.5, 0.5, 0.0])) == pytest.approx(0.005)
    assert bayes_risk(D, np.array([0.0, 0.0, 1.0])) == pytest.approx(0.0)
    both = bayes_risk(D, np.array([[0.5, 0.0], [0.5, 0.0], [0.0, 1.0]]))  # (K, 2): two at once
    np.testing.assert_allclose(both, [0.005, 0.0])


def test_matches_the_sum_written_out(model):
    caster, surface = model
    rng = np.random.default_rng(1)
    rays, poses, w = _rays(6, rng), _poses(5, rng, 0.5), rng.uniform(0.2, 1.0, 5)
    w = w / w.sum()
    D = np.minimum(add_matrix(poses, POINTS), 0.02)
    ll = predicted_log_likelihood(caster, surface, SENSOR, rays, poses)  # (K, J, C)
    expected = np.empty(len(rays))
    for c in range(len(rays)):
        after = 0.0
        for j in range(len(poses)):
            post = softmax(np.log(w) + ll[:, j, c])
            after += w[j] * min(D[i] @ post for i in range(len(poses)))
        expected[c] = min(D[i] @ w for i in range(len(poses))) - after
    got = update_risk(caster, surface, SENSOR, rays, poses, w, POINTS, cap=0.02)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)


def test_a_touch_that_tells_far_poses_apart_removes_more_risk(model):
    """Two pairs of poses: 1 mm apart within a pair, 30 cm between the pairs. A ray that one pair
    hits and the other misses removes the risk between them; a ray hitting only one pair tells
    nothing about the far pair."""
    caster, surface = model
    x = np.array([0.0, 0.001, 0.3, 0.301])  # m, the four poses' shifts along x
    poses = offsets_to_poses(np.eye(4), np.column_stack([x, np.zeros((4, 5))]))
    tells = np.array([0.0, -0.4, 0.0, 0.0, 1.0, 0.0])  # along +y through the first pair only
    misses = np.array([0.0, -0.4, 0.5, 0.0, 1.0, 0.0])  # past both pairs
    rays = np.stack([tells, misses])
    risk = update_risk(caster, surface, SENSOR, rays, poses, np.ones(4), POINTS)
    assert risk[0] > 0.1  # about half of the 30 cm between the pairs
    assert risk[1] == pytest.approx(0.0, abs=1e-12)


def test_bad_caps_and_weights_are_refused(model):
    poses = _poses(3, np.random.default_rng(2), 0.3)
    rays = _rays(2, np.random.default_rng(3))
    with pytest.raises(ValueError, match="cap"):
        update_risk(*model, SENSOR, rays, poses, np.ones(3), POINTS, cap=0.0)
    with pytest.raises(ValueError, match="weights"):
        update_risk(*model, SENSOR, rays, poses, np.ones(2), POINTS)


def test_mi_keeps_information_as_its_default_and_refuses_bad_risk_settings():
    """The risk score is an option (its play: tests/test_belief_agent.py's plan_check test)."""
    agent = make_agent("mi", MESH, np.random.default_rng(0))
    assert agent.config.plan_check_score == "information"
    assert agent.replace(plan_check_score="risk").config.plan_check_score == "risk"
    with pytest.raises(ValueError, match="plan_check_score"):
        agent.replace(plan_check_score="nats")
    with pytest.raises(ValueError, match="plan_risk_cap"):
        agent.replace(plan_risk_cap=-0.01)
