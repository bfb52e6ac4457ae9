"""The table task's planar states and moves (agents.table_prior, agents.table_moves): the
hypotheses stay on the table, the coordinates round-trip, a stable-pose jump's acceptance is the
likelihood ratio. A box mesh with three hand-made stable poses (no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from agents.belief import PoseBelief, SensorModel
from agents.geometry import RayCaster
from agents.table_moves import TableMoveKernel
from agents.table_prior import TablePrior

MESH = trimesh.creation.box(extents=(0.10, 0.06, 0.04))
HEIGHT = 0.1


def _stable(rotvec, z):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, :3] *= 1.0 - 7e-10  # not orthonormal to round-off, as trimesh's stable poses
    T[2, 3] = z
    return T


TABLE = {
    "height": HEIGHT,
    "transforms": [
        _stable([0, 0, 0], 0.02).tolist(),  # on the 10 x 6 face
        _stable([np.pi / 2, 0, 0], 0.03).tolist(),  # on the 10 x 4 face
        _stable([0, np.pi / 2, 0], 0.05).tolist(),  # on the 6 x 4 face
    ],
    "probabilities": [0.6, 0.3, 0.1],
}
PRIOR = np.eye(4)
PRIOR[:3, 3] = [0.02, -0.01, HEIGHT + 0.02]


def _lowest(poses):
    """(P,) lowest vertex z (m) of the box at poses (P, 4, 4)."""
    return (MESH.vertices @ np.transpose(poses[:, :3, :3], (0, 2, 1)) + poses[:, None, :3, 3])[
        ..., 2
    ].min(axis=1)


def test_planar_coordinates_round_trip_and_the_support():
    table = TablePrior(TABLE, 0.05)
    q = table.draw(PRIOR, 300, np.random.default_rng(0))
    poses = table.poses(q)
    back, angle, height = table.coordinates(poses)
    np.testing.assert_array_equal(back[:, 0], q[:, 0])  # the stable pose
    np.testing.assert_allclose(back[:, 1:], q[:, 1:], atol=1e-9)  # x, y, ψ
    assert angle.max() < 1e-8 and height.max() < 1e-12
    np.testing.assert_allclose(_lowest(poses), HEIGHT, atol=1e-9)
    assert table.contains(PRIOR, poses).all()
    tilted = poses.copy()
    tilted[:, :3, :3] = Rotation.from_rotvec([0.05, 0.0, 0.0]).as_matrix() @ poses[:, :3, :3]
    assert not table.contains(PRIOR, tilted).any()  # off the table: outside the support
    np.testing.assert_allclose(table.project(tilted)[:, :3, 3], poses[:, :3, 3], atol=1e-12)
    assert table.contains(PRIOR, table.project(tilted)).all()
    far = poses.copy()
    far[:, 0, 3] = PRIOR[0, 3] + 0.06
    assert not table.contains(PRIOR, far).any()


def test_moves_stay_on_the_table():
    table = TablePrior(TABLE, 0.05)
    belief = PoseBelief(
        RayCaster(MESH), SensorModel(), 100, translation_range=0.05, rotation_range=np.pi
    )
    rng = np.random.default_rng(1)
    belief.reset(PRIOR, rng, table)
    assert isinstance(belief.kernel, TableMoveKernel)
    ray = np.array([0.02, -0.01, 0.4, 0.0, 0.0, -1.0])  # straight down at the prior
    belief.update(ray, True, np.array([0.02, -0.01, HEIGHT + 0.04]), np.zeros(3), rng)
    belief._move(30, 1.0, rng)
    np.testing.assert_allclose(_lowest(belief.poses), HEIGHT, atol=1e-3)  # within 1 mm
    assert belief.in_support(belief.poses).all()
    np.testing.assert_allclose(belief.poses, table.poses(belief.planar), atol=1e-12)
    assert np.all(np.isfinite(belief.log_posterior(belief.poses)))
    assert len(np.unique(belief.planar[:, 3])) > 10  # the walk moved them
    mode = table.poses(np.array([[2.0, 0.03, 0.0, 1.0]]))[0]  # a mode on another stable pose
    belief.transplant(mode, rng)
    assert belief.in_support(belief.poses).all()  # the copies are on the table too
    np.testing.assert_allclose(belief.poses, table.poses(belief.planar), atol=1e-12)


def test_a_stable_pose_jump_is_accepted_by_the_likelihood_ratio():
    table = TablePrior(TABLE, 0.05)
    kernel = TableMoveKernel(PRIOR, table, p_jump=1.0)
    K = 20000
    q = np.zeros((K, 4))
    q[:, 1:3] = PRIOR[:2, 3]

    def score(poses, touches):  # log L = −1 on the stable pose 1, 0 on the others
        on_1 = np.abs(poses[:, 2, 3] - (HEIGHT + 0.03)) < 1e-9
        return np.where(on_1, -1.0, 0.0)[:, None] * np.ones(len(touches))

    ll = np.zeros((K, 1))
    rng = np.random.default_rng(2)
    out, new_ll, accept = kernel.sweep(q, ll, np.ones(1), np.zeros(3), score, rng, True)
    share = np.bincount(out[:, 0].astype(int), minlength=3) / K
    expect_1 = 0.3 * np.exp(-1.0)  # proposed with p_1, accepted with L_1 / L_0
    assert share[1] == pytest.approx(expect_1, abs=0.01)
    assert share[2] == pytest.approx(0.1, abs=0.01)  # L_2 / L_0 = 1: always accepted
    np.testing.assert_array_equal(out[:, 1:], q[:, 1:])  # x, y, ψ kept
    np.testing.assert_allclose(new_ll[:, 0], np.where(out[:, 0] == 1, -1.0, 0.0))
