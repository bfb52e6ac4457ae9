"""ICP baseline: recovers a pose from surface touches, waits for enough touches, checks inputs."""

import numpy as np
import pytest
from _bunny_points import bunny_mesh, bunny_points, random_offset

from agents.icp import IcpEstimator


def _rotation_deg(A, B):
    cos = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.fixture(scope="module")
def icp():
    return IcpEstimator(bunny_mesh())


def test_icp_recovers_the_pose_from_noise_free_touches(icp):
    rng = np.random.default_rng(0)
    for _ in range(4):
        T_true = random_offset(rng, max_deg=180.0, max_translation=0.1)
        prior = T_true @ random_offset(rng, max_deg=8.0, max_translation=0.01)
        touches = bunny_points(40, seed=int(rng.integers(1000))) @ T_true[:3, :3].T + T_true[:3, 3]
        icp.reset(prior)
        T = icp.update(touches)
        assert _rotation_deg(prior, T_true) > 3.0  # the test starts visibly off
        assert np.linalg.norm(T[:3, 3] - T_true[:3, 3]) < 0.001  # measured <= 0.2 mm
        assert _rotation_deg(T, T_true) < 1.0  # measured <= 0.3 deg


def test_icp_keeps_the_prior_until_min_points_then_moves(icp):
    T_true = random_offset(np.random.default_rng(1), max_deg=30.0)
    prior = T_true @ random_offset(np.random.default_rng(2), max_deg=5.0, max_translation=0.01)
    touches = bunny_points(6, seed=3) @ T_true[:3, :3].T + T_true[:3, 3]
    icp.reset(prior)
    for k in range(icp.min_points - 1):
        np.testing.assert_array_equal(icp.update(touches[k]), prior)
    assert not np.allclose(icp.update(touches[icp.min_points - 1]), prior)
    assert len(icp.points) == icp.min_points
    icp.reset(prior)
    assert len(icp.points) == 0 and np.array_equal(icp.pose, prior)


def test_icp_rejects_bad_input():
    icp = IcpEstimator(bunny_mesh(), n_model_points=200)
    with pytest.raises(ValueError, match="reset"):
        icp.update(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="4x4"):
        icp.reset(np.eye(3))
    icp.reset(np.eye(4))
    with pytest.raises(ValueError, match="finite"):
        icp.update(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="min_points"):
        IcpEstimator(bunny_mesh(), min_points=2)
