"""agents/pair_features.py: point-pair features, their table and the poses they propose."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from agents.pair_features import (
    PairTable,
    pair_feature_poses,
    pair_features,
    pair_frames,
    pair_table,
)
from agents.touch_model import Surface


@pytest.fixture(scope="module")
def box():
    return trimesh.creation.box(extents=(0.12, 0.08, 0.05))


def _table(mesh, n: int) -> PairTable:
    points, faces = trimesh.sample.sample_surface_even(mesh, n, seed=0)
    return PairTable(points, mesh.face_normals[faces])


def _pose(seed: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = np.random.default_rng(seed).uniform(-0.1, 0.1, 3)
    return T


def test_the_feature_is_invariant_to_a_rigid_motion_and_to_nothing_else():
    rng = np.random.default_rng(0)
    p1, p2 = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    n1, n2 = (x / np.linalg.norm(x, axis=1, keepdims=True) for x in rng.normal(size=(2, 5, 3)))
    T = _pose(1)
    R, t = T[:3, :3], T[:3, 3]
    moved = pair_features(p1 @ R.T + t, n1 @ R.T, p2 @ R.T + t, n2 @ R.T)
    np.testing.assert_allclose(moved, pair_features(p1, n1, p2, n2), atol=1e-12)
    swapped = pair_features(p2, n2, p1, n1)  # an ordered pair: swapping changes the angles
    assert not np.allclose(swapped[1], pair_features(p1, n1, p2, n2)[1])


def test_frames_are_rotations_with_the_normal_first():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(4, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    F = pair_frames(n, rng.normal(size=(4, 3)))
    np.testing.assert_allclose(
        F @ np.transpose(F, (0, 2, 1)), np.tile(np.eye(3), (4, 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(F), 1.0, atol=1e-12)
    np.testing.assert_allclose(F[:, :, 0], n, atol=1e-12)


def test_noise_free_contacts_propose_their_own_pose(box):
    table = _table(box, 400)
    samples = table.points[[0, 57, 130, 222, 301]]  # contacts on table samples: exact matches
    normals = table.normals[[0, 57, 130, 222, 301]]
    for seed in range(3):
        T = _pose(seed)
        P, N = samples @ T[:3, :3].T + T[:3, 3], normals @ T[:3, :3].T
        props = pair_feature_poses(P, N, table, 100_000, np.random.default_rng(0))
        err = np.linalg.norm(props[:, :3, 3] - T[:3, 3], axis=1)
        turn = np.arccos(
            np.clip((np.einsum("nij,ij->n", props[:, :3, :3], T[:3, :3]) - 1) / 2, -1, 1)
        )
        assert np.min(err + turn) < 1e-6  # the pose itself (arccos near 1: ~1e-8 rad)


def test_at_most_n_poses_and_none_without_a_pair_far_enough(box):
    table = _table(box, 300)
    rng = np.random.default_rng(2)
    T = _pose(4)
    P = table.points[:6] @ T[:3, :3].T + T[:3, 3]
    N = table.normals[:6] @ T[:3, :3].T
    assert len(pair_feature_poses(P, N, table, 25, rng)) <= 25
    close = np.array([[0.0, 0.0, 0.0], [0.005, 0.0, 0.0]])  # 5 mm apart: under min_distance
    assert pair_feature_poses(close, np.tile([0.0, 0.0, 1.0], (2, 1)), table, 25, rng).shape == (
        0,
        4,
        4,
    )
    assert pair_feature_poses(P[:1], N[:1], table, 25, rng).shape == (0, 4, 4)
    with pytest.raises(ValueError, match="distance_step"):
        PairTable(table.points, table.normals, distance_step=0.0)


def test_the_surfaces_table_is_built_once_per_process(box):
    surface = Surface(box, n_points=2000)
    first = pair_table(surface)
    assert pair_table(surface) is first and len(first.points) == 600
    assert pair_table(Surface(box, n_points=2000)) is first  # the same samples: the same table
