"""The posterior mass near a pose (agents.pose_mass): ADD / ADD-S and the kept moved samples."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from agents.pose_mass import PoseMass


def _poses(rng, k: int, spread: float) -> np.ndarray:
    T = np.repeat(np.eye(4)[None], k, axis=0)
    T[:, :3, :3] = Rotation.from_rotvec(rng.normal(scale=spread, size=(k, 3))).as_matrix()
    T[:, :3, 3] = rng.normal(scale=0.01 * spread, size=(k, 3))
    return T


def _reference(points, poses, weights, T_ref, radius, symmetric) -> float:
    """The mass written out plainly (np.linalg.norm, a fresh tree)."""
    pts = np.einsum("kij,mj->kmi", poses[:, :3, :3], points) + poses[:, None, :3, 3]
    if symmetric:
        local = (pts - T_ref[:3, 3]) @ T_ref[:3, :3]
        dist = cKDTree(points).query(local.reshape(-1, 3))[0].reshape(len(poses), -1)
    else:
        ref = points @ T_ref[:3, :3].T + T_ref[:3, 3]
        dist = np.linalg.norm(pts - ref[None], axis=2)
    return float(weights @ (dist.mean(axis=1) < radius))


@pytest.mark.parametrize("symmetric", [False, True])
def test_mass_is_the_weighted_share_within_the_radius(symmetric):
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.05, 0.05, (200, 3))[::2]  # a strided view, as the belief passes
    poses, w = _poses(rng, 60, 0.3), rng.dirichlet(np.ones(60))
    mass = PoseMass(points)
    for radius in (0.002, 0.01, 0.05):
        got = mass.mass(poses, w, poses[0], radius, symmetric)
        want = _reference(points, poses, w, poses[0], radius, symmetric)
        assert got == pytest.approx(want, rel=1e-12)  # the same sums (another CPU may round apart)
    assert mass.mass(poses, w, poses[0], 1.0, symmetric) == pytest.approx(1.0)
    assert 0.0 < mass.mass(poses, w, poses[0], 0.01, symmetric) < 1.0


def test_the_moved_samples_follow_changes_in_place():
    rng = np.random.default_rng(1)
    points = rng.uniform(-0.05, 0.05, (50, 3))
    poses = _poses(rng, 20, 0.5)
    mass = PoseMass(points)
    first = mass.moved(poses).copy()
    assert mass.moved(poses) is mass.moved(poses)  # kept while the poses stay the same
    poses[3, 2, 3] += 0.02  # moved in place: the kept samples are stale
    again = mass.moved(poses)
    np.testing.assert_array_equal(np.delete(again, 3, axis=0), np.delete(first, 3, axis=0))
    np.testing.assert_allclose(again[3] - first[3], np.tile([0.0, 0.0, 0.02], (50, 1)), atol=1e-12)
    assert mass.moved(poses[:5]).shape == (5, 50, 3)  # fewer poses: computed afresh
