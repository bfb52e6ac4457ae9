"""The Kalman step of the TIQF, in filterpy's symbols (docs/math.md §2.4-§2.5, §2.8).

filterpy's ``KalmanFilter.update`` reads, for a state x with covariance P and a measurement
z = H x + v, v ~ N(0, R)::

    y = z - H x              innovation
    S = H P Hᵀ + R           innovation covariance
    K = P Hᵀ S⁻¹             gain
    x⁺ = x + K y,  P⁺ = (I - K H) P

Here the state is the rotation quaternion, z = 0 is the pseudo-measurement of every centroid pair
(``H_i x = 0`` at the true rotation, :func:`tiqf.measurement.pseudo_measurement`), and the N pairs
are fused at once in information form, which is the same posterior with a 4x4 solve instead of
the 3N x 3N inverse of S:

    P⁺⁻¹ = P⁻¹ + Hᵀ R⁻¹ H,   x⁺ = P⁺ P⁻¹ x   (= x + K y with K = P⁺ Hᵀ R⁻¹, y = -H x).

:func:`update` works in each hypothesis' body frame, where the prior mean is the identity
x = e0 and the prior covariance P = Σ0 = σ0 I4 (every step restarts from Σ0, docs/math.md §2.6);
only rows 1-3 of each H_i are used (row 0 of H_i e0 is 0 and the tangent block of R is the only
part that informs the rotation, §2.5). :func:`innovation` and :func:`innovation_covariance` give
y and S of such a step for diagnostics; the filter never forms them.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from tiqf.measurement import inv3, pseudo_measurement, tangent_noise
from tiqf.quaternion import fast_left_matrix, fast_multiply

_E0 = np.array([[1.0], [0.0], [0.0], [0.0]])  # identity quaternion (column): the body-frame x
# Rows 1-3 of the body-frame H_i (§2.2): [a_i - b_i | [a_i + b_i]×] = [a_i, b_i] @ _JAC
_JAC = pseudo_measurement(np.eye(6)[:, :3], np.eye(6)[:, 3:])[:, 1:, :].reshape(6, 12)


class Step(NamedTuple):
    """Result of :func:`update` for K hypotheses and N pairs.

    x: (K, 4) posterior mean x̄ ⊗ x⁺ (world frame, unit); P_inv: (K, 3, 3) tangent information
    Λ_t = Bᵀ P⁺⁻¹ B at it; P: (K, 3, 3) tangent covariance C_t = Λ_t⁻¹ (rad² of the half rotation
    vector); H: (K, N, 3, 4) measurement rows (m); R: (K, 3, 3) per-pair measurement noise (m²).
    """

    x: np.ndarray
    P_inv: np.ndarray
    P: np.ndarray
    H: np.ndarray
    R: np.ndarray


def update(a, b, x_bar, P_bar, radial, pair_var: float, sigma0: float) -> Step:
    """One stacked Kalman update of K hypotheses from P = σ0 I4, centred at x̄ = ``x_bar``.

    Args:
        a: (K, N, 3) body-frame world pairs R̄ᵀ(s_i - s̄) (m); b: (K, N, 3) pairs o_i - ō (m).
        x_bar: (K, 4) unit quaternions x̄ (the estimate the body frame is taken at).
        P_bar, radial: (K, 3, 3) tangent covariance and (K,) radial variance of the belief at
            which Choukroun's noise R is evaluated (docs/math.md §2.4, §2.5).
        pair_var: ρ/4 of the pairs (m², per axis); sigma0: prior variance σ0 (> 0).
    Returns:
        :class:`Step` (new x̄ ⊗ x⁺, its tangent information and covariance, H, R).
    """
    K, N = b.shape[:2]
    P0_inv, P0_inv_x = _prior(sigma0)
    H = (np.concatenate([a, b], axis=-1) @ _JAC).reshape(K, N, 3, 4)  # H_i rows 1-3 (§2.2)
    R = tangent_noise(pair_var, P_bar, radial)  # R = Bᵀ Σh B, Choukroun at the belief (§2.5)
    R_inv = inv3(R)  # R⁻¹ (same for every pair)
    R_inv_H = (R_inv[:, None] @ H).reshape(K, 3 * N, 4)  # R⁻¹ H, all pairs stacked
    P_inv = H.reshape(K, 3 * N, 4).transpose(0, 2, 1) @ R_inv_H  # Hᵀ R⁻¹ H
    P_inv += P0_inv  # P⁺⁻¹ = P⁻¹ + Hᵀ R⁻¹ H, P = σ0 I (§2.4, information form)
    x = np.linalg.solve(P_inv, P0_inv_x)[..., 0]  # x⁺ = P⁺ P⁻¹ x = x + K y, y = z - H x = -H x
    x /= np.sqrt(np.add.reduce(x * x, axis=-1, keepdims=True))  # x⁺ / ‖x⁺‖ (§2.5); x⁺·e0 > 0
    B = fast_left_matrix(x)[..., 1:]  # tangent basis at x⁺, (K, 4, 3) (§2.5)
    P_inv_t = B.transpose(0, 2, 1) @ P_inv @ B  # Λ_t = Bᵀ P⁺⁻¹ B (§2.5)
    P_inv_t = 0.5 * (P_inv_t + P_inv_t.transpose(0, 2, 1))  # exact symmetry
    return Step(fast_multiply(x_bar, x), P_inv_t, inv3(P_inv_t), H, R)  # x̄ ⊗ x⁺, Λ_t, C_t = Λ_t⁻¹


@functools.lru_cache(maxsize=16)
def _prior(sigma0: float) -> tuple[np.ndarray, np.ndarray]:
    """P⁻¹ = I4 / σ0 (4, 4) and P⁻¹ x = e0 / σ0 (1, 4, 1) of the body-frame prior (read-only)."""
    P0_inv, P0_inv_x = np.eye(4) / sigma0, (_E0 / sigma0)[None]
    P0_inv.setflags(write=False)
    P0_inv_x.setflags(write=False)
    return P0_inv, P0_inv_x


def add_pairs(P_inv: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Tangent information after one more pair each, P'⁻¹ = P⁻¹ + Hᵀ R⁻¹ H (§2.8), (C, 3, 3).

    Args:
        P_inv: (1, 3, 3) tangent information of the belief; H: (C, 3, 3) tangent blocks of the
            pairs' rows (their innovation is 0, so only P changes); R: (1, 3, 3) pair noise (m²).
    """
    return P_inv + np.swapaxes(H, 1, 2) @ inv3(R) @ H  # P'⁻¹ = P⁻¹ + Hᵀ R⁻¹ H (a PD sum)


def innovation(H: np.ndarray) -> np.ndarray:
    """Innovation y = z - H x (3N,) (m) of a body-frame step, x = e0, z = 0, from H (N, 3, 4)."""
    return -H[:, :, 0].reshape(-1)  # y = z - H x = -(a_i - b_i) stacked


def innovation_covariance(H: np.ndarray, R: np.ndarray, sigma0: float) -> np.ndarray:
    """Innovation covariance S = H P Hᵀ + R (3N, 3N) (m²) of a body-frame step, P = σ0 I4.

    Args:
        H: (N, 3, 4) measurement rows; R: (3, 3) per-pair noise (block diagonal over the pairs).
    """
    H = H.reshape(-1, 4)
    N = len(H) // 3
    return sigma0 * (H @ H.T) + np.kron(np.eye(N), R)  # S = H P Hᵀ + R
