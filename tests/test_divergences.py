"""Closed-form Gaussian divergences against Monte Carlo / independent formulas, plus properties."""

import re

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from tiqf import divergences as D

FAST = settings(max_examples=30, deadline=None)


def spd(rng, d=4, scale=1.0):
    A = rng.normal(size=(d, d))
    return scale * (A @ A.T / d + 0.2 * np.eye(d))


@pytest.fixture(scope="module")
def pair():
    rng = np.random.default_rng(0)
    return rng.normal(size=4) * 0.5, spd(rng), rng.normal(size=4) * 0.5, spd(rng)


@pytest.fixture(scope="module")
def samples(pair):
    mu_p, cov_p, mu_q, cov_q = pair
    x = np.random.default_rng(1).multivariate_normal(mu_p, cov_p, size=400_000)
    log_p = multivariate_normal(mu_p, cov_p).logpdf(x)
    log_q = multivariate_normal(mu_q, cov_q).logpdf(x)
    return x, log_p, log_q


def test_kl_monte_carlo(pair, samples):
    _, log_p, log_q = samples
    mc = np.mean(log_p - log_q)  # E_p[ln p - ln q]
    np.testing.assert_allclose(D.kl(*pair), mc, rtol=0.02)


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.8])
def test_renyi_monte_carlo(pair, samples, alpha):
    _, log_p, log_q = samples
    mc = np.log(np.mean(np.exp((alpha - 1.0) * (log_p - log_q)))) / (alpha - 1.0)
    np.testing.assert_allclose(D.renyi(*pair, alpha=alpha), mc, rtol=0.02)


def test_bhattacharyya_monte_carlo(pair, samples):
    _, log_p, log_q = samples
    mc = -np.log(np.mean(np.exp(0.5 * (log_q - log_p))))  # -ln ∫ sqrt(p q)
    np.testing.assert_allclose(D.bhattacharyya(*pair), mc, rtol=0.02)


def test_fisher_monte_carlo(pair, samples):
    mu_p, cov_p, mu_q, cov_q = pair
    x = samples[0]
    grad_p = -np.linalg.solve(cov_p, (x - mu_p).T).T
    grad_q = -np.linalg.solve(cov_q, (x - mu_q).T).T
    mc = np.mean(np.sum((grad_p - grad_q) ** 2, axis=1))
    np.testing.assert_allclose(D.fisher(*pair), mc, rtol=0.02)
    # the paper's (expanded) form agrees with the PSD form used here
    P, Qi = np.linalg.inv(cov_p), np.linalg.inv(cov_q)
    delta = mu_p - mu_q
    paper = np.sum((Qi @ delta) ** 2) + np.trace(Qi @ Qi @ cov_p - 2 * Qi + P)
    np.testing.assert_allclose(D.fisher(*pair), paper, rtol=1e-9)


def test_wasserstein_independent_formulas(pair):
    mu_p, cov_p, mu_q, cov_q = pair
    root = scipy.linalg.sqrtm(cov_p)
    ref = np.sum((mu_p - mu_q) ** 2) + np.trace(
        cov_p + cov_q - 2 * np.real(scipy.linalg.sqrtm(root @ cov_q @ root))
    )  # Table I with the roles of p and q swapped: W2 is symmetric
    np.testing.assert_allclose(D.wasserstein2(*pair), ref, rtol=1e-8)
    a, b = np.array([1.0, 2.0, 0.5, 3.0]), np.array([0.2, 2.0, 4.0, 1.0])  # commuting case
    np.testing.assert_allclose(
        D.wasserstein2(mu_p, np.diag(a), mu_q, np.diag(b)),
        np.sum((mu_p - mu_q) ** 2) + np.sum((np.sqrt(a) - np.sqrt(b)) ** 2),
        rtol=1e-12,
    )


def test_eig_is_entropy_difference(pair):
    mu_p, cov_p, mu_q, cov_q = pair
    ref = multivariate_normal(mu_q, cov_q).entropy() - multivariate_normal(mu_p, cov_p).entropy()
    np.testing.assert_allclose(D.expected_information_gain(*pair), ref, rtol=1e-10)


def test_renyi_limits_and_bhattacharyya(pair):
    kl = D.kl(*pair)
    assert abs(D.renyi(*pair, alpha=1 - 1e-6) - kl) < 1e-4 * kl
    assert abs(D.renyi(*pair, alpha=1 + 1e-6) - kl) < 1e-4 * kl
    assert D.renyi(*pair, alpha=1.0) == kl
    np.testing.assert_allclose(2 * D.bhattacharyya(*pair), D.renyi(*pair, alpha=0.5), rtol=1e-12)


@pytest.mark.parametrize("name", sorted(D.DIVERGENCES))
def test_zero_for_identical_inputs(pair, name):
    mu, cov = pair[0], pair[1]
    assert abs(D.DIVERGENCES[name](mu, cov, mu, cov)) < 1e-10


def test_criteria_names():
    assert set(D.DIVERGENCES) == {"kl", "renyi", "fisher", "bhattacharyya", "wasserstein", "eig"}
    assert D.DIVERGENCES["wasserstein"] is D.wasserstein2
    assert D.DIVERGENCES["eig"] is D.expected_information_gain


@pytest.mark.parametrize("name", sorted(D.DIVERGENCES))
def test_broadcasting_planner_shapes(name):
    rng = np.random.default_rng(3)
    C = 7
    mu_p, cov_p = rng.normal(size=(C, 4)), np.stack([spd(rng) for _ in range(C)])
    mu_q, cov_q = rng.normal(size=4), spd(rng)
    f = D.DIVERGENCES[name]
    batch = f(mu_p, cov_p, mu_q, cov_q)
    assert batch.shape == (C,)
    np.testing.assert_allclose(f(mu_p, cov_p, mu_q[None], cov_q[None]), batch, rtol=1e-12)
    one = [f(mu_p[c], cov_p[c], mu_q, cov_q) for c in range(C)]
    np.testing.assert_allclose(batch, one, rtol=1e-10)
    grid = f(mu_p[:, None], cov_p[:, None], mu_p[None], cov_p[None])  # all pairs (C, C)
    assert grid.shape == (C, C)


spd_seeds = st.integers(0, 2**32 - 1)
scales = st.floats(1e-4, 1e2)


@FAST
@given(spd_seeds, scales, scales)
def test_non_negative_and_w2_symmetric(seed, s_p, s_q):
    rng = np.random.default_rng(seed)
    mu_p, mu_q = rng.normal(size=4), rng.normal(size=4)
    cov_p, cov_q = spd(rng, scale=s_p), spd(rng, scale=s_q)
    for name in ("kl", "renyi", "fisher", "bhattacharyya", "wasserstein"):
        value = D.DIVERGENCES[name](mu_p, cov_p, mu_q, cov_q)
        assert np.isfinite(value) and value >= -1e-9 * (1 + abs(value)), name
    w_pq, w_qp = D.wasserstein2(mu_p, cov_p, mu_q, cov_q), D.wasserstein2(mu_q, cov_q, mu_p, cov_p)
    np.testing.assert_allclose(w_pq, w_qp, rtol=1e-7, atol=1e-12)
    b_pq, b_qp = (
        D.bhattacharyya(mu_p, cov_p, mu_q, cov_q),
        D.bhattacharyya(mu_q, cov_q, mu_p, cov_p),
    )
    np.testing.assert_allclose(b_pq, b_qp, rtol=1e-9, atol=1e-12)


def test_ill_conditioned_quaternion_like_covariances():
    """TIQF-like beliefs: tangent variances ~1e-8 and a shared large radial one stay finite."""
    rng = np.random.default_rng(4)
    V = np.linalg.qr(rng.normal(size=(4, 4)))[0]
    cov_q = V @ np.diag([1e-2, 3e-8, 2e-8, 1e-8]) @ V.T
    cov_p = V @ np.diag([1e-2, 2e-8, 2e-8, 0.5e-8]) @ V.T
    mu = V[:, 0]
    for name, f in D.DIVERGENCES.items():
        assert np.isfinite(f(mu, cov_p, mu, cov_q)), name
    ref = 0.5 * np.sum(np.array([1, 2 / 3, 1, 0.5]) - 1 - np.log([1, 2 / 3, 1, 0.5]))
    np.testing.assert_allclose(D.kl(mu, cov_p, mu, cov_q), ref, rtol=1e-6)


def test_renyi_above_one_is_infinite_where_undefined():
    cov_p, cov_q = np.diag([1.0, 1, 1, 1]), np.diag([0.1, 1, 1, 1])  # α Σq + (1-α) Σp < 0 at α=2
    assert D.renyi(np.zeros(4), cov_p, np.zeros(4), cov_q, alpha=2.0) == np.inf
    assert np.isfinite(D.renyi(np.zeros(4), cov_q, np.zeros(4), cov_p, alpha=2.0))


@pytest.mark.parametrize(
    ("args", "text"),
    [
        ((np.zeros(4), np.eye(3), np.zeros(4), np.eye(4)), "shapes (4,) and (3, 3)"),
        ((np.zeros(3), np.eye(3), np.zeros(4), np.eye(4)), "one dimension"),
        ((np.zeros(4), np.diag([1.0, 1, 1, -1]), np.zeros(4), np.eye(4)), "positive definite"),
        ((np.zeros(4), np.triu(np.ones((4, 4))), np.zeros(4), np.eye(4)), "symmetric"),
        ((np.full(4, np.nan), np.eye(4), np.zeros(4), np.eye(4)), "finite"),
    ],
)
@pytest.mark.parametrize("name", sorted(D.DIVERGENCES))
def test_bad_input_raises(name, args, text):
    with pytest.raises(ValueError, match=re.escape(text)):
        D.DIVERGENCES[name](*args)


def test_bad_alpha():
    with pytest.raises(ValueError, match="alpha"):
        D.renyi(np.zeros(4), np.eye(4), np.zeros(4), np.eye(4), alpha=-0.5)
