"""tiqf.kalman: the information-form step equals filterpy's gain form; the filter's diagnostics."""

import numpy as np
from _bunny_points import bunny_points, touch_trial

from tiqf import TIQF, kalman
from tiqf import quaternion as Q
from tiqf.measurement import tangent_basis

MODEL = bunny_points(5_000, seed=1)


def test_information_form_equals_the_gain_form():
    """x⁺ = x + K y, P⁺ = (I - K H) P with S = H P Hᵀ + R, K = P Hᵀ S⁻¹ (filterpy's update)."""
    rng = np.random.default_rng(0)
    N, sigma0 = 7, 3.0  # a small σ0, so the prior matters and the comparison is well conditioned
    b = rng.normal(size=(1, N, 3)) * 0.05
    a = b @ Q.to_matrix(Q.normalize(rng.normal(size=4))).T + rng.normal(size=(1, N, 3)) * 1e-3
    A = rng.normal(size=(3, 3))
    P_bar, radial = (A @ A.T)[None] * 1e-2, np.array([0.02])
    e0 = np.array([[1.0, 0.0, 0.0, 0.0]])
    step = kalman.update(a, b, e0, P_bar, radial, 2.5e-5, sigma0)
    H, R = step.H[0], step.R[0]
    y = kalman.innovation(H)
    S = kalman.innovation_covariance(H, R, sigma0)
    Hs = H.reshape(-1, 4)
    np.testing.assert_allclose(y, -Hs @ e0[0], atol=0)  # y = z - H x, z = 0
    np.testing.assert_allclose(S, S.T, atol=0)
    K = sigma0 * Hs.T @ np.linalg.inv(S)  # K = P Hᵀ S⁻¹
    x = e0[0] + K @ y  # x⁺ = x + K y
    P = (np.eye(4) - K @ Hs) * sigma0  # P⁺ = (I - K H) P
    np.testing.assert_allclose(step.x[0], x / np.linalg.norm(x), rtol=1e-9, atol=1e-12)
    B = tangent_basis(step.x[0])
    np.testing.assert_allclose(step.P_inv[0], B.T @ np.linalg.inv(P) @ B, rtol=1e-6)
    np.testing.assert_allclose(step.P[0], np.linalg.inv(step.P_inv[0]), rtol=1e-12)


def test_add_pairs_is_a_positive_definite_sum():
    rng = np.random.default_rng(1)
    P_inv = np.eye(3)[None] * 4.0
    H = rng.normal(size=(5, 3, 3))
    R = np.eye(3)[None] * 0.5
    out = kalman.add_pairs(P_inv, H, R)
    np.testing.assert_allclose(out, P_inv + 2.0 * np.swapaxes(H, 1, 2) @ H, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(out - P_inv) > -1e-12)


def test_filter_diagnostics_tangent_cov_innovation_and_its_covariance():
    _, prior, pts = touch_trial(np.random.default_rng(2), 12, 0.005)
    f = TIQF(MODEL, prior, noise_std=0.005)
    assert f.y.shape == (0,) and f.S.shape == (0, 0)  # no Kalman step yet
    np.testing.assert_allclose(f.tangent_cov, f.sigma0 * np.eye(3))
    f.update(pts)
    B = tangent_basis(f.mean)
    np.testing.assert_allclose(f.tangent_cov, B.T @ f.cov @ B, rtol=1e-9, atol=1e-20)
    radial = f.mean @ f.cov @ f.mean  # the nominal fourth eigenvalue: tr(C_t)/3
    np.testing.assert_allclose(radial, np.trace(f.tangent_cov) / 3, rtol=1e-9)
    assert f.y.shape == (36,) and f.S.shape == (36, 36)
    assert np.linalg.eigvalsh(f.S).min() > 0
    # the innovation is the (negated) body-frame pair residual: a few mm at 5 mm noise
    assert 1e-4 < np.sqrt(np.mean(f.y**2)) < 0.05
    f.tangent_cov[0, 0] = 1.0  # a copy: the belief does not change
    assert f.tangent_cov[0, 0] != 1.0
