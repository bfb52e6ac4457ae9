"""docs/examples/search_bound.py: the coverage bound on a first contact under a wide prior."""

from __future__ import annotations

import numpy as np
import pytest
from _examples import load_example


def _module():
    return load_example("search_bound")


@pytest.mark.slow
def test_greedy_coverage_grows_and_stays_under_the_single_ray_bound():
    m = _module()
    hit, _ = m.hit_matrix("bracket", 0.1, 180.0, poses=400, rays=300, tip=0.004)
    best, shares = hit.mean(axis=0).max(), m.greedy_shares(hit, 6)
    assert 0.0 < best < 0.5 and len(shares) == 6
    assert np.all(np.diff(shares) >= 0.0) and shares[0] == best  # the first ray is the best one
    assert shares[-1] > 2.0 * shares[0]  # later rays reach poses the first one did not
    assert all(s <= min(1.0, (n + 1) * best) + 1e-12 for n, s in enumerate(shares))


@pytest.mark.slow
def test_held_out_poses_count_the_greedy_rays_apart_from_their_choice():
    m = _module()
    hit, held_out = m.hit_matrix("bracket", 0.1, 180.0, poses=400, rays=300, tip=0.004)
    best, shares = hit.mean(axis=0).max(), m.greedy_shares(hit, 6, held_out)
    assert held_out.shape == hit.shape and not np.array_equal(held_out, hit)
    assert np.all(np.diff(shares) >= 0.0) and 0.0 < shares[0] <= best  # chosen on the others


@pytest.mark.slow
def test_the_tip_hits_what_its_ray_hits_and_more():
    m = _module()
    ray, _ = m.hit_matrix("bracket", 0.1, 180.0, poses=300, rays=200, tip=0.0)
    tip, _ = m.hit_matrix("bracket", 0.1, 180.0, poses=300, rays=200, tip=0.004)
    assert np.all(tip[ray])  # the bundle holds the ray itself
    assert tip.sum() > 1.1 * ray.sum()  # a 4 mm tip on a 6 cm object: a wider swath


@pytest.mark.slow
def test_the_lp_bound_lies_between_the_greedy_share_and_n_single_rays():
    m = _module()
    hit, _ = m.hit_matrix("bracket", 0.1, 180.0, poses=300, rays=200, tip=0.004)
    shares, best = m.greedy_shares(hit, 5), hit.mean(axis=0).max()
    for n in (1, 3, 5):
        bound = m.coverage_lp_bound(hit, n)
        assert shares[n - 1] - 1e-6 <= bound <= min(1.0, n * best) + 1e-6
    assert m.coverage_lp_bound(hit, 1) == pytest.approx(best, abs=1e-6)  # one ray: exact


def test_the_lp_bound_is_exact_on_a_toy_cover():
    hit = np.array([[1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1]], dtype=bool)  # 4 poses, 3 rays
    assert _module().coverage_lp_bound(hit, 2) == pytest.approx(0.75, abs=1e-6)  # rays 0, 1


def test_the_mean_first_contact_counts_the_touches_before_it():
    mean = _module().first_contact_mean
    assert mean([1.0, 1.0]) == 1.0  # touched at touch 1
    assert mean([0.0, 0.0]) == 3.0  # never by 2: counted as T + 1
    assert mean([0.5, 1.0]) == 1.5  # half at 1, half at 2
