"""Unit quaternions (w, x, y, z), Hamilton product, as MuJoCo; poses [x, y, z, qw, qx, qy, qz].

Every function broadcasts over leading batch dimensions ``...`` and validates the trailing shape;
a bad shape or a non-finite value raises ``ValueError`` showing what was given. ``q`` and ``-q`` are
the same rotation: :func:`from_matrix` returns the representative with ``w >= 0``, and
:func:`angle_between` is sign-blind.

Matrix forms of the product (paper eq. 5, Arun 2019): ``multiply(p, q) == left_matrix(p) @ q ==
right_matrix(q) @ p``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

_ROTATION_ATOL = 1e-6  # tolerance on R^T R = I and det R = 1 for inputs claimed to be rotations
# L(q) = q[_LEFT_INDEX] * _LEFT_SIGN:
# rows [w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]
_LEFT_INDEX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_LEFT_SIGN = np.array([[1, -1, -1, -1], [1, 1, -1, 1], [1, 1, 1, -1], [1, -1, 1, 1]], dtype=float)
# R(q) likewise: rows [w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]
_RIGHT_INDEX = _LEFT_INDEX
_RIGHT_SIGN = np.array([[1, -1, -1, -1], [1, 1, 1, -1], [1, -1, 1, 1], [1, 1, -1, 1]], dtype=float)


def _as_array(value, tail: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a finite float64 array with trailing shape ``tail``, else ValueError."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape[arr.ndim - len(tail) :] != tail or arr.ndim < len(tail):
        want = "(..., " + ", ".join(map(str, tail)) + ")"
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr


def multiply(p, q) -> np.ndarray:
    """Hamilton product p ⊗ q of quaternions (..., 4) -> (..., 4) (rotation q first, then p)."""
    p = _as_array(p, (4,), "p")
    q = _as_array(q, (4,), "q")
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def conjugate(q) -> np.ndarray:
    """Conjugate q* = (w, -x, -y, -z) of quaternions (..., 4); the inverse of a unit quaternion."""
    q = _as_array(q, (4,), "q")
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q) -> np.ndarray:
    """q / ‖q‖ for quaternions (..., 4); a zero quaternion raises ValueError (no rotation)."""
    q = _as_array(q, (4,), "q")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise ValueError(f"cannot normalize a zero quaternion, got {q!r}")
    return q / norm


def left_matrix(q) -> np.ndarray:
    """L(q) (..., 4, 4) with q ⊗ p = L(q) p; orthogonal for unit q, L(q)^T = L(q*)."""
    return fast_left_matrix(_as_array(q, (4,), "q"))


def right_matrix(q) -> np.ndarray:
    """R(q) (..., 4, 4) with p ⊗ q = R(q) p; L and R matrices commute."""
    q = _as_array(q, (4,), "q")
    return np.take(q, _RIGHT_INDEX, axis=-1) * _RIGHT_SIGN  # C-contiguous (..., 4, 4)


def to_matrix(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4), normalized first; q and -q agree."""
    w, x, y, z = np.moveaxis(normalize(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )


def check_rotation(R, name: str = "R") -> np.ndarray:
    """``R`` as float64 (..., 3, 3) if all are rotations (RᵀR = I, det R = +1), else ValueError."""
    R = _as_array(R, (3, 3), name)
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(R)
    if np.any(err > _ROTATION_ATOL) or np.any(np.abs(det - 1.0) > _ROTATION_ATOL):
        raise ValueError(
            f"{name} must be rotation matrices (R^T R = I, det = 1 within {_ROTATION_ATOL}); got "
            f"max |R^T R - I| = {np.max(err):.3g}, det = {det!r}"
        )
    return R


def from_matrix(R) -> np.ndarray:
    """Unit quaternions (..., 4) with w >= 0 of rotation matrices (..., 3, 3) (validated)."""
    R = check_rotation(R)
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    q = np.where(q[:, :1] < 0.0, -q, q)  # canonical sign: q and -q are one rotation
    return q.reshape(R.shape[:-2] + (4,))


def angle_between(p, q) -> np.ndarray:
    """Rotation angle (rad, in [0, π]) taking q to p: 2·acos|⟨p̂, q̂⟩|, computed stably with atan2."""
    p = normalize(p)
    q = normalize(q)
    rel = multiply(conjugate(q), p)
    return 2.0 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))


def pose_to_matrix(pose) -> np.ndarray:
    """Transforms (..., 4, 4) T_world_object of poses (..., 7) [x, y, z, qw, qx, qy, qz] (m)."""
    pose = _as_array(pose, (7,), "pose")
    T = np.zeros(pose.shape[:-1] + (4, 4))
    T[..., :3, :3] = to_matrix(pose[..., 3:])
    T[..., :3, 3] = pose[..., :3]
    T[..., 3, 3] = 1.0
    return T


def check_transform(T, name: str = "T") -> np.ndarray:
    """``T`` as float64 (..., 4, 4) if it is a rigid transform [[R, t], [0, 1]], else ValueError."""
    T = _as_array(T, (4, 4), name)
    if np.any(np.abs(T[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0])) > _ROTATION_ATOL):
        raise ValueError(f"{name} must have last row [0, 0, 0, 1], got {T[..., 3, :]!r}")
    check_rotation(T[..., :3, :3], f"{name}[:3, :3]")
    return T


def matrix_to_pose(T) -> np.ndarray:
    """Poses (..., 7) [x, y, z, qw, qx, qy, qz] (m, w >= 0) of rigid transforms (..., 4, 4)."""
    T = check_transform(T)
    return np.concatenate([T[..., :3, 3], from_matrix(T[..., :3, :3])], axis=-1)


def align_signs(means, reference) -> np.ndarray:
    """Flip quaternions (C, 4) onto the hemisphere of ``reference`` (4,): q, −q are one rotation."""
    means = _as_array(means, (4,), "means")
    reference = _as_array(reference, (4,), "reference")
    if means.ndim != 2 or reference.ndim != 1:
        shapes = f"{means.shape} and {reference.shape}"
        raise ValueError(f"means (C, 4) and reference (4,) expected, got shapes {shapes}")
    sign = np.where(means @ reference < 0.0, -1.0, 1.0)  # (C,)
    return means * sign[:, None]


# ------------------------------------------------------------------ hot paths (no input checks)
# The filter's inner loop calls these thousands of times per update: unit quaternions (K, 4) the
# caller guarantees, no validation. They compute the same quantities as the checked functions
# above as one matmul each (the results can differ from those in the last bit).


def fast_left_matrix(q: np.ndarray) -> np.ndarray:
    """L(q) (..., 4, 4) of quaternions (..., 4), without checks (a gather and a sign flip)."""
    return np.take(q, _LEFT_INDEX, axis=-1) * _LEFT_SIGN  # C-contiguous (..., 4, 4)


L_TENSOR = fast_left_matrix(np.eye(4))  # (4, 4, 4): L(x) = Σ_a x_a L(e_a)
_MUL = L_TENSOR.transpose(0, 2, 1).reshape(16, 4)  # x ⊗ y = (x yᵀ).ravel() @ _MUL
_ROT = np.einsum(  # (16, 9): R(x) = (x xᵀ).ravel() @ _ROT, from x ⊗ ṽ ⊗ x* = L(x) R(x)ᵀ ṽ
    "aij,bkj->abik", L_TENSOR, np.eye(4)[:, _RIGHT_INDEX] * _RIGHT_SIGN
)[:, :, 1:, 1:].reshape(16, 9)


def fast_rotation_matrices(x: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) of unit quaternions (K, 4) (hot path of :func:`to_matrix`)."""
    return ((x[:, :, None] * x[:, None, :]).reshape(-1, 16) @ _ROT).reshape(-1, 3, 3)


def fast_multiply(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Hamilton products x ⊗ y of (K, 4) quaternions (hot path of :func:`multiply`)."""
    return (x[:, :, None] * y[:, None, :]).reshape(-1, 16) @ _MUL
