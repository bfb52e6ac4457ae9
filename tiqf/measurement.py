"""The TIQF pseudo-measurement model: corrected H_ji, Choukroun noise, tangent-space algebra.

Symbols follow the paper (§II-A) and docs/math.md §2. For a pair of correspondences with world
difference ``s_ji`` and object-frame difference ``o_ji``, the Hamilton-product identity
``s̃_ji ⊗ x = x ⊗ õ_ji`` is linear in the rotation quaternion x (paper eq. 5-7, typos corrected)::

    H_ji = L(s̃_ji) - R(õ_ji) = [[ 0,             -(s_ji - o_ji)ᵀ ],
                                [ s_ji - o_ji,    [s_ji + o_ji]×  ]],     H_ji x = 0.

H_ji is skew-symmetric, so ``xᵀ H x = 0`` for every x: the pseudo-measurement never informs the
norm of x (nor its own component along x). The filter therefore works in the tangent space of the
unit sphere at the estimate x̄, with the orthonormal basis ``B = L(x̄)[:, 1:]`` (4x3):
``x ≈ x̄ + B δ`` with δ (3,) half the body-frame rotation vector. In that basis the Choukroun noise
``Bᵀ Σh B`` (paper eq. 12) has the closed form of :func:`tangent_noise`.
"""

from __future__ import annotations

import numpy as np

from tiqf.quaternion import left_matrix

_I3 = np.eye(3)
_I3.setflags(write=False)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices [v]× (..., 3, 3) of vectors (..., 3): [v]× w = v × w."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1] = -v[..., 2]
    S[..., 0, 2] = v[..., 1]
    S[..., 1, 0] = v[..., 2]
    S[..., 1, 2] = -v[..., 0]
    S[..., 2, 0] = -v[..., 1]
    S[..., 2, 1] = v[..., 0]
    return S


def pseudo_measurement(s_ji: np.ndarray, o_ji: np.ndarray) -> np.ndarray:
    """Corrected H_ji (..., 4, 4) of pair differences s_ji (world) and o_ji (object), both (..., 3).

    ``H_ji x = 0`` for the true rotation quaternion x when s_ji = R o_ji (docs/math.md §2.2; the
    paper's eq. 7 prints ``[s_j + s_i + o_j + o_i]×`` and ``o_ij``, which are not translation
    invariant).
    """
    d = s_ji - o_ji
    H = np.zeros(d.shape[:-1] + (4, 4))
    H[..., 0, 1:] = -d  # -(s_ji - o_ji)ᵀ
    H[..., 1:, 0] = d  # s_ji - o_ji
    H[..., 1:, 1:] = skew(s_ji + o_ji)  # [s_ji + o_ji]×
    return H


def tangent_basis(x: np.ndarray) -> np.ndarray:
    """Orthonormal tangent basis B (..., 4, 3) at unit quaternions x (..., 4): columns x ⊗ (0, e_k).

    Columns 1..3 of the left-multiplication matrix L(x); ``L(x)`` is orthogonal with first column x.
    """
    return left_matrix(x)[..., 1:]


def tangent_noise(var: float, cov_t: np.ndarray, radial: np.ndarray) -> np.ndarray:
    """Tangent block Bᵀ Σh B (..., 3, 3) of the Choukroun noise (paper eq. 12) at the belief x̄, Σ̄.

    With ``Σ̄ = B cov_t Bᵀ + radial x̄ x̄ᵀ`` the matrix ``P = x̄x̄ᵀ + Σ̄`` is ``diag(1 + radial, cov_t)``
    in the basis [x̄, B], so ``Σh = ρ/4 [tr(P) I - P]`` has the tangent block below (ρ/4 = ``var``).

    Args:
        var: ρ/4, the per-axis variance (m²) of the pair vectors fed to the filter.
        cov_t: (..., 3, 3) tangent covariance; radial: (...,) radial variance of the belief.
    """
    cov_t = np.asarray(cov_t)
    trace_p = 1.0 + radial + cov_t.trace(axis1=-2, axis2=-1)  # tr(x̄x̄ᵀ + Σ̄)
    return var * (trace_p[..., None, None] * _I3 - cov_t)  # ρ/4 [tr(P) I - P], tangent block


def sym3_inv(A: np.ndarray) -> np.ndarray:
    """Inverse of symmetric positive-definite 3x3 matrices (..., 3, 3) by cofactors (symmetric).

    Vectorized closed form: about 10x faster than ``np.linalg.inv`` on a stack of a thousand 3x3
    matrices. The caller guarantees positive definiteness (a sum of a PD and a PSD matrix).
    """
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 1], A[..., 1, 2], A[..., 2, 2]
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    det = a * c00 + b * c01 + c * c02
    inv = np.empty_like(A)
    inv[..., 0, 0] = c00
    inv[..., 0, 1] = inv[..., 1, 0] = c01
    inv[..., 0, 2] = inv[..., 2, 0] = c02
    inv[..., 1, 1] = a * f - c * c
    inv[..., 1, 2] = inv[..., 2, 1] = b * c - a * e
    inv[..., 2, 2] = a * d - b * b
    return inv / det[..., None, None]


def embed_covariance(x: np.ndarray, cov_t: np.ndarray, radial: np.ndarray) -> np.ndarray:
    """Full covariances ``Σ̄ = B cov_t Bᵀ + radial x̄ x̄ᵀ`` (..., 4, 4) from the tangent block."""
    B = tangent_basis(x)
    cov = B @ cov_t @ np.swapaxes(B, -1, -2)
    cov += np.asarray(radial)[..., None, None] * (x[..., :, None] * x[..., None, :])
    return 0.5 * (cov + np.swapaxes(cov, -1, -2))  # exact symmetry


def inv3(A: np.ndarray) -> np.ndarray:
    """Inverse of a few symmetric PD 3x3 matrices (K, 3, 3) by LAPACK, exactly symmetrized."""
    inv = np.linalg.inv(A)
    return 0.5 * (inv + np.swapaxes(inv, -1, -2))
