"""docs/examples/search_bound.py: the coverage bound on a first contact under a wide prior."""

from __future__ import annotations

import numpy as np
from _examples import load_example


def _module():
    return load_example("search_bound")


def test_greedy_coverage_grows_and_stays_under_the_single_ray_bound():
    best, shares = _module().coverage("bracket", 0.1, 180.0, poses=400, rays=300, touches=6)
    assert 0.0 < best < 0.5 and len(shares) == 6
    assert np.all(np.diff(shares) >= 0.0) and shares[0] == best  # the first ray is the best one
    assert shares[-1] > 2.0 * shares[0]  # later rays reach poses the first one did not
    assert all(s <= min(1.0, (n + 1) * best) + 1e-12 for n, s in enumerate(shares))
