"""tiqf.quaternion against MuJoCo's own quaternion routines, plus identities and input checks."""

import re

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tiqf import quaternion as Q

finite = st.floats(-10.0, 10.0, allow_nan=False, width=64)
quats = arrays(np.float64, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 1e-3)
FAST = settings(max_examples=25, deadline=None)


def unit(q):
    return q / np.linalg.norm(q)


@FAST
@given(quats, quats)
def test_multiply_matches_mujoco(p, q):
    expected = np.zeros(4)
    mujoco.mju_mulQuat(expected, p, q)
    np.testing.assert_allclose(Q.multiply(p, q), expected, atol=1e-12)


@FAST
@given(quats)
def test_to_matrix_matches_mujoco(q):
    q = unit(q)
    expected = np.zeros(9)
    mujoco.mju_quat2Mat(expected, q)
    np.testing.assert_allclose(Q.to_matrix(q), expected.reshape(3, 3), atol=1e-12)


@FAST
@given(quats)
def test_from_matrix_inverts_to_matrix_and_matches_mujoco(q):
    q = unit(q)
    back = Q.from_matrix(Q.to_matrix(q))
    assert back[0] >= 0.0
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9  # q or -q
    ours = np.zeros(4)
    mujoco.mju_mat2Quat(ours, Q.to_matrix(q).ravel())
    assert Q.angle_between(back, ours) < 1e-7  # same rotation, whatever sign MuJoCo picks


@FAST
@given(quats, quats)
def test_multiplication_matrices(p, q):
    pq = Q.multiply(p, q)
    np.testing.assert_allclose(Q.left_matrix(p) @ q, pq, atol=1e-12)
    np.testing.assert_allclose(Q.right_matrix(q) @ p, pq, atol=1e-12)
    L, R = Q.left_matrix(unit(p)), Q.right_matrix(unit(q))
    np.testing.assert_allclose(L @ R, R @ L, atol=1e-12)  # left and right products commute
    np.testing.assert_allclose(L.T @ L, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(L.T, Q.left_matrix(Q.conjugate(unit(p))), atol=1e-12)


@FAST
@given(quats, arrays(np.float64, 3, elements=finite))
def test_rotation_by_conjugation_and_composition(q, v):
    q = unit(q)
    rotated = Q.multiply(Q.multiply(q, np.r_[0.0, v]), Q.conjugate(q))  # x ⊗ ṽ ⊗ x*
    np.testing.assert_allclose(rotated[1:], Q.to_matrix(q) @ v, atol=1e-9)
    np.testing.assert_allclose(Q.multiply(q, Q.conjugate(q)), [1, 0, 0, 0], atol=1e-12)


def test_sign_and_angle():
    rng = np.random.default_rng(0)
    q = unit(rng.normal(size=4))
    np.testing.assert_allclose(Q.to_matrix(q), Q.to_matrix(-q))
    assert Q.angle_between(q, -q) < 1e-7
    half = np.deg2rad(20.0) / 2
    r = Q.multiply(q, [np.cos(half), 0.0, 0.0, np.sin(half)])
    np.testing.assert_allclose(Q.angle_between(r, q), np.deg2rad(20.0), atol=1e-12)
    np.testing.assert_allclose(Q.angle_between(-r, q), np.deg2rad(20.0), atol=1e-12)


def test_batches_broadcast():
    rng = np.random.default_rng(1)
    p = Q.normalize(rng.normal(size=(2, 5, 4)))
    q = Q.normalize(rng.normal(size=4))
    out = Q.multiply(p, q)
    assert out.shape == (2, 5, 4)
    np.testing.assert_allclose(out[1, 3], Q.multiply(p[1, 3], q))
    assert Q.to_matrix(p).shape == (2, 5, 3, 3)
    assert Q.left_matrix(p).shape == (2, 5, 4, 4)
    np.testing.assert_allclose(Q.from_matrix(Q.to_matrix(p)), p * np.sign(p[..., :1]), atol=1e-9)


def test_pose_round_trip():
    rng = np.random.default_rng(2)
    poses = np.concatenate([rng.normal(size=(6, 3)), Q.normalize(rng.normal(size=(6, 4)))], axis=1)
    poses[:, 3:] *= np.sign(poses[:, 3:4])
    T = Q.pose_to_matrix(poses)
    assert T.shape == (6, 4, 4)
    np.testing.assert_allclose(T[:, 3], np.tile([0, 0, 0, 1.0], (6, 1)))
    np.testing.assert_allclose(Q.matrix_to_pose(T), poses, atol=1e-9)
    np.testing.assert_allclose(Q.pose_to_matrix(poses[0])[:3, 3], poses[0, :3])


@pytest.mark.parametrize(
    ("call", "text"),
    [
        (lambda: Q.multiply(np.zeros(3), np.ones(4)), "(3,)"),
        (lambda: Q.to_matrix(np.ones((2, 5))), "(2, 5)"),
        (lambda: Q.conjugate([1.0, np.nan, 0.0, 0.0]), "finite"),
        (lambda: Q.normalize(np.zeros(4)), "zero quaternion"),
        (lambda: Q.from_matrix(np.ones((3, 3))), "rotation"),
        (lambda: Q.from_matrix(-np.eye(3)), "det"),
        (lambda: Q.pose_to_matrix(np.zeros(6)), "(6,)"),
        (lambda: Q.matrix_to_pose(np.ones((4, 4))), "last row"),
        (lambda: Q.left_matrix(np.ones((4, 3))), "(4, 3)"),
    ],
)
def test_bad_input_raises_value_error_naming_it(call, text):
    with pytest.raises(ValueError, match=re.escape(text)):
        call()


def test_align_signs_and_the_unchecked_hot_paths():
    rng = np.random.default_rng(5)
    q = rng.normal(size=(20, 4))
    ref = unit(rng.normal(size=4))
    out = Q.align_signs(q, ref)
    assert np.all(out @ ref >= 0) and np.array_equal(np.abs(out), np.abs(q))
    with pytest.raises(ValueError, match=re.escape("(5, 3)")):
        Q.align_signs(np.zeros((5, 3)), ref)
    with pytest.raises(ValueError, match=re.escape("means (C, 4) and reference (4,)")):
        Q.align_signs(ref, ref)
    u = q / np.linalg.norm(q, axis=1, keepdims=True)
    np.testing.assert_array_equal(Q.fast_left_matrix(u), Q.left_matrix(u))
    np.testing.assert_allclose(Q.fast_multiply(u, u[::-1]), Q.multiply(u, u[::-1]), atol=1e-15)
    np.testing.assert_allclose(Q.fast_rotation_matrices(u), Q.to_matrix(u), atol=1e-15)
