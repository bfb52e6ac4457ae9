"""touch_information: I(Z; K) over hit/miss and binned travel."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr

from agents.information import touch_information

SIGMA = 0.005


def _brute_force(travel, w, sigma):
    """Exact discrete MI with bins aligned like touch_information's (at the smallest hit)."""
    w = w / w.sum()
    K, C = travel.shape
    out = np.zeros(C)
    lo = np.nanmin(travel)
    edges = lo + sigma * np.arange(-10, int((np.nanmax(travel) - lo) / sigma) + 12)
    for c in range(C):
        mix, cond = np.zeros(len(edges) - 1), 0.0
        miss = w[np.isnan(travel[:, c])].sum()
        for k in range(K):
            if np.isnan(travel[k, c]):
                continue
            m = ndtr((edges[1:] - travel[k, c]) / sigma) - ndtr((edges[:-1] - travel[k, c]) / sigma)
            m[np.abs(edges[:-1] + sigma / 2 - travel[k, c]) > 3.5 * sigma] = 0.0  # the ±3σ stencil
            m /= m.sum()
            mix += w[k] * m
            cond -= w[k] * np.sum(m[m > 0] * np.log(m[m > 0]))
        p = np.append(mix, miss)
        p = p[p > 0]
        out[c] = -np.sum(p * np.log(p)) - cond
    return out


def test_agreement_scores_zero_and_a_clean_split_scores_ln2():
    t = np.array([[0.10, 0.10, np.nan], [0.10, np.nan, np.nan]])
    info = touch_information(t, np.array([0.5, 0.5]), SIGMA)
    np.testing.assert_allclose(info, [0.0, np.log(2.0), 0.0], atol=1e-12)


def test_travels_far_apart_are_as_informative_as_hit_or_miss():
    t = np.array([[0.10, 0.10, 0.10], [0.20, 0.102, 0.11]])
    info = touch_information(t, np.ones(2), SIGMA)
    assert info[0] == pytest.approx(np.log(2.0), abs=1e-9)  # 20 σ apart: distinguishable
    assert info[1] < 0.05 < info[2] < info[0]  # 0.4 σ apart: nearly nothing; 2 σ: some


def test_matches_the_exact_discrete_mutual_information():
    rng = np.random.default_rng(0)
    t = rng.uniform(0.1, 0.16, (12, 20))
    t[rng.uniform(size=t.shape) < 0.3] = np.nan
    w = rng.uniform(0.1, 1.0, 12)
    np.testing.assert_allclose(touch_information(t, w, SIGMA), _brute_force(t, w, SIGMA), atol=5e-3)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 8),
    st.integers(1, 6),
    st.floats(0.0, 1.0),
    st.integers(0, 2**31 - 1),
)
def test_bounded_by_zero_and_the_entropy_of_the_hypotheses(k, c, p_miss, seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, 0.3, (k, c))
    t[rng.uniform(size=t.shape) < p_miss] = np.nan
    w = rng.uniform(0.01, 1.0, k)
    info = touch_information(t, w, SIGMA)
    wn = w / w.sum()
    assert info.shape == (c,) and np.all(np.isfinite(info))
    assert np.all(info >= 0.0)
    assert np.all(info <= -np.sum(wn * np.log(wn)) + 1e-9)  # I(Z; K) <= H(K)


def test_bad_input_raises():
    with pytest.raises(ValueError, match="sigma"):
        touch_information(np.zeros((2, 3)), np.ones(2), 0.0)
    with pytest.raises(ValueError, match="weights"):
        touch_information(np.zeros((2, 3)), np.ones(3), SIGMA)
