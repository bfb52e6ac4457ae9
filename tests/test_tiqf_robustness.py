"""TIQF under bad input: far outliers, non-real dtypes; updates are transactional."""

import numpy as np
import pytest
from _bunny_points import bunny_points, touch_trial

from tiqf import TIQF
from tiqf.validation import POINT_RANGE_MARGIN, POINT_RANGE_RADII

MODEL = bunny_points(5_000, seed=1)


def snapshot(f):
    return f.pose, f.mean, f.cov, f.points, f.residual, f.iterations


def assert_same(a, b):
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.fixture()
def registered():
    _, prior, pts = touch_trial(np.random.default_rng(3), 10, 0.005)
    f = TIQF(MODEL, prior, noise_std=0.005)
    f.update(pts)
    return f


def test_point_range_is_ten_radii_plus_a_metre():
    f = TIQF(MODEL, np.eye(4))
    radius = np.linalg.norm(MODEL, axis=1).max()
    assert f.point_range == pytest.approx(POINT_RANGE_RADII * radius + POINT_RANGE_MARGIN)
    f.update(np.array([[0.0, 0.0, 0.99 * f.point_range]]))  # just inside: accepted
    with pytest.raises(ValueError, match="expected within"):
        TIQF(MODEL, np.eye(4)).update(np.array([[0.0, 0.0, 1.01 * f.point_range]]))


@pytest.mark.parametrize("far", [1e8, 1e150, 1e300, -1.7e308])
@pytest.mark.parametrize("chunk", ["alone", "among_good"])
def test_far_outlier_raises_and_leaves_the_filter_unchanged(registered, far, chunk):
    f = registered
    before = snapshot(f)
    bad = np.array([[far, 0.0, 0.0]])
    if chunk == "among_good":
        bad = np.vstack([f.points[:3] + 1e-3, bad])
    with pytest.raises(ValueError, match=r"points\[\d\] = .* expected within"):
        f.update(bad)
    assert_same(before, snapshot(f))
    with pytest.raises(ValueError, match="expected within"):
        f.lookahead(bad)
    f.update(f.points[:2] + 1e-3)  # later updates work: nothing bad was stored
    assert len(f.points) == len(before[3]) + 2 and np.all(np.isfinite(f.cov))


@pytest.mark.parametrize(
    "points, text",
    [
        (np.zeros((1, 3), complex), "complex"),
        (np.array([["0.1", "0", "0"]]), "<U3"),
        (np.ones((1, 3), bool), "bool"),
        ([[0.1, 0.0], [0.0]], "expected real numbers"),
        ([[0.0, np.nan, 0.0]], "finite"),
    ],
)
def test_non_real_points_raise_and_leave_the_filter_unchanged(registered, points, text):
    before = snapshot(registered)
    for call in (registered.update, registered.lookahead):
        with pytest.raises(ValueError, match=text):
            call(points)
    assert_same(before, snapshot(registered))


def test_failing_penalty_leaves_the_filter_unchanged():
    _, prior, pts = touch_trial(np.random.default_rng(4), 12, 0.005)
    calls = []

    def penalty(poses):
        calls.append(1)
        if len(calls) > 1:
            raise RuntimeError("penalty failed")
        return np.zeros(len(poses))

    f = TIQF(MODEL, prior, noise_std=0.005, penalty=penalty)
    f.update(pts[:6])
    before = snapshot(f)
    with pytest.raises(RuntimeError, match="penalty failed"):
        f.update(pts[6:])
    assert_same(before, snapshot(f))


def test_non_finite_lookahead_output_raises(registered, monkeypatch):
    import tiqf.filter

    monkeypatch.setattr(tiqf.filter, "sym3_inv", lambda m: np.full(m.shape, np.nan))
    with pytest.raises(ValueError, match="lookahead gave non-finite covs"):
        registered.lookahead(registered.points[:2])
