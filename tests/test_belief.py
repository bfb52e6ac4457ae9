"""PoseBelief and its touch likelihood, on the bundled bunny with synthetic touches (no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.belief import PoseBelief, SensorModel, offsets_to_poses, touch_log_likelihood
from agents.geometry import RayCaster
from envs.objects import resolve_object

MESH = resolve_object("bunny").reference_mesh


@pytest.fixture(scope="module")
def caster():
    return RayCaster(MESH)


def _belief(caster, k=200, seed=0, **kwargs):
    b = PoseBelief(caster, SensorModel(), n_hypotheses=k, **kwargs)
    b.reset(np.eye(4), np.random.default_rng(seed))
    return b


def test_offsets_to_poses_inverts_the_envs_prior_offset():
    from scipy.spatial.transform import Rotation

    prior = np.eye(4)
    prior[:3, :3] = Rotation.from_euler("xyz", [0.1, -0.2, 0.3]).as_matrix()
    prior[:3, 3] = [0.01, -0.02, 0.03]
    theta = np.array([[0.01, 0.02, -0.03, 0.2, -0.1, 0.05]])
    T = offsets_to_poses(prior, theta)[0]
    # the env: R_prior = R(e) R_true, t_prior = t_true + d
    R_e = Rotation.from_euler("xyz", theta[0, 3:]).as_matrix()
    np.testing.assert_allclose(R_e @ T[:3, :3], prior[:3, :3], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3] + theta[0, :3], prior[:3, 3], atol=1e-15)


def test_hypotheses_fill_the_priors_support(caster):
    b = PoseBelief(caster, SensorModel(), 400, translation_range=0.03, rotation_range=0.4)
    b.reset(np.eye(4), np.random.default_rng(1))
    assert np.all(np.abs(b.theta[:, :3]) <= 0.03) and np.all(np.abs(b.theta[:, 3:]) <= 0.4)
    assert np.abs(b.theta[:, :3]).max() > 0.025  # uniform over the box, not concentrated
    np.testing.assert_allclose(b.weights.sum(), 1.0)


def test_a_miss_removes_the_hypotheses_the_ray_would_hit(caster):
    b = _belief(caster, refill=False)  # reweighting (the refill's test is below)
    ray = np.array([0.0, 0.0, 0.5, 0.0, 0.0, -1.0])  # straight down through the origin
    d, _ = caster.cast_poses_travel(ray[None], b.poses)
    hit = np.isfinite(d[:, 0])
    assert hit.any() and (~hit).any()
    w0 = b.weights.copy()
    b.update(ray, False, np.zeros(3), np.zeros(3), np.random.default_rng(0))
    eps = b.sensor.miss_eps
    if b.resamples == 0:
        ratio = b.weights / w0
        np.testing.assert_allclose(ratio[hit] / ratio[~hit][0], eps, rtol=1e-9)
    # whatever was resampled: the hypotheses the ray hits keep at most ~eps of the mass
    d_after, _ = caster.cast_poses_travel(ray[None], b.poses)
    mass_hit = b.weights[np.isfinite(d_after[:, 0])].sum()
    assert mass_hit < 10 * eps * hit.mean() / max(1 - hit.mean(), 1e-3)
    assert np.all(np.isfinite(b.weights)) and np.isclose(b.weights.sum(), 1.0)


def test_misses_before_any_contact_refill_with_exact_draws(caster):
    # the posterior of misses alone is the box restricted by them: after two misses the fresh
    # hypotheses cross a ray at the rate eps·h / (eps·h + 1 − h) of rejection sampling
    b = _belief(caster, k=1000, translation_range=0.1, rotation_range=np.pi)
    rays = np.array([[0.0, 0.0, 0.5, 0.0, 0.0, -1.0], [0.5, 0.02, 0.0, -1.0, 0.0, 0.0]])
    prior_hit = [
        np.isfinite(caster.cast_poses_travel(r[None], b.poses)[0][:, 0]).mean() for r in rays
    ]
    rng = np.random.default_rng(3)
    for ray in rays:
        b.update(ray, False, np.zeros(3), np.zeros(3), rng)
    assert np.all(np.abs(b.theta) <= b.half * (1 + 1e-9)) and len(np.unique(b.theta[:, 0])) > 900
    np.testing.assert_allclose(b.weights, 1e-3)
    eps = b.sensor.miss_eps
    for ray, h in zip(rays, prior_hit, strict=True):
        crossed = np.isfinite(caster.cast_poses_travel(ray[None], b.poses)[0][:, 0]).mean()
        assert 0.05 < h and crossed < 5 * eps * h / (eps * h + 1 - h) + 0.01
    np.testing.assert_allclose(b.ll.sum(axis=1), b.log_lik)  # the cache holds both misses
    assert b.ll.shape == (1000, 2)


def test_a_contact_far_from_a_surface_lowers_that_hypothesis(caster):
    poses = offsets_to_poses(
        np.eye(4), np.array([[0.0] * 6, [0, 0.03, 0, 0, 0, 0]])
    )  # 3 cm along y
    ray = np.array([[0.0, -0.5, 0.0, 0.0, 1.0, 0.0]])
    d, _ = caster.cast_poses_travel(ray, poses[:1])
    point = ray[0, :3] + d[0, 0] * ray[0, 3:]  # on the surface of pose 0
    ll = touch_log_likelihood(
        caster,
        _belief(caster).surface,
        ray,
        np.array([True]),
        point[None],
        np.zeros((1, 3)),
        poses,
        SensorModel(),
    )
    assert ll[0, 0] > ll[1, 0] + 5.0  # pose 1 is 3 cm back along the ray: its surface is far


def test_likelihood_of_many_touches_is_the_sum_of_single_ones(caster):
    b = _belief(caster, k=50)
    rng = np.random.default_rng(3)
    rays = np.array([[0, 0, 0.5, 0, 0, -1.0], [0.5, 0, 0.02, -1.0, 0, 0], [0, 0.5, 0.3, 0, -1, 0]])
    contact = np.array([True, True, False])
    points = np.array([[0, 0, 0.09], [0.07, 0, 0.02], [0, 0, 0]]) + rng.normal(0, 0.001, (3, 3))
    normals = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 0, 0]])
    args = (caster, b.surface)
    joint = touch_log_likelihood(*args, rays, contact, points, normals, b.poses, b.sensor)
    for j in range(3):
        one = touch_log_likelihood(
            *args,
            rays[j : j + 1],
            contact[j : j + 1],
            points[j : j + 1],
            normals[j : j + 1],
            b.poses,
            b.sensor,
        )
        np.testing.assert_allclose(joint[:, j], one[:, 0])
    assert np.all(np.isfinite(joint))


@pytest.mark.slow
def test_updates_are_seeded_and_keep_weights_normalized(caster):
    truth = offsets_to_poses(np.eye(4), np.array([[0.02, -0.01, 0.01, 0.2, 0.1, -0.2]]))[0]
    rays = np.array(
        [
            [0, 0, 0.5, 0, 0, -1.0],
            [0.5, 0.01, 0.02, -1, 0, 0],
            [0.01, 0.5, 0, 0, -1, 0],
            [-0.5, 0, 0.03, 1, 0, 0],
            [0, -0.5, 0.01, 0, 1, 0],
        ]
    )

    def run(seed):
        b = _belief(caster, k=150, seed=seed)
        rng = np.random.default_rng(seed + 1)
        for ray in rays:
            d, cos = caster.cast_poses_travel(ray[None], truth[None])
            hit = bool(np.isfinite(d[0, 0]))
            p = ray[:3] + d[0, 0] * ray[3:] if hit else np.zeros(3)
            b.update(ray, hit, p + rng.normal(0, 0.005, 3), np.zeros(3), rng)
            assert np.all(np.isfinite(b.log_w)) and np.isclose(b.weights.sum(), 1.0)
        return b

    a, b = run(0), run(0)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.log_w, b.log_w)
    assert not np.array_equal(run(5).theta, a.theta)
    assert a.resamples > 0  # five contacts concentrate the belief: resample-move ran
    err = np.linalg.norm(a.mode_mean()[:3, 3] - truth[:3, 3])
    assert err < 0.02  # translation of the mode within 2 cm after five noisy contacts


def test_bad_arguments_raise(caster):
    with pytest.raises(ValueError, match="n_hypotheses"):
        PoseBelief(caster, SensorModel(), n_hypotheses=1)
    with pytest.raises(ValueError, match="miss_eps"):
        SensorModel(miss_eps=0.0)
    with pytest.raises(ValueError, match="rotation_range"):
        PoseBelief(caster, SensorModel(), rotation_range=4.0)


def _touch_truth(caster, truth, ray, rng):
    d, _ = caster.cast_poses_travel(ray[None], truth[None])
    hit = bool(np.isfinite(d[0, 0]))
    p = ray[:3] + d[0, 0] * ray[3:] if hit else np.zeros(3)
    return hit, p + rng.normal(0, 0.005, 3)


def test_the_likelihood_cache_follows_resampling_and_moves(caster):
    truth = offsets_to_poses(np.eye(4), np.array([[0.01, -0.01, 0.01, 0.3, 0.1, -0.2]]))[0]
    b = PoseBelief(caster, SensorModel(), 150, translation_range=0.1, rotation_range=np.pi)
    rng = np.random.default_rng(7)
    b.reset(np.eye(4), rng)
    rays = np.array(
        [[0, 0, 0.5, 0, 0, -1.0], [0.5, 0.01, 0.02, -1, 0, 0], [0.01, 0.5, 0, 0, -1, 0]]
        + [[-0.5, 0, 0.03, 1, 0, 0]]
    )
    for ray in rays:
        hit, p = _touch_truth(caster, truth, ray, rng)
        b.update(ray, hit, p, np.zeros(3), rng)
    assert b.ll.shape == (150, 4) and b.resamples > 0 and max(b.stages) > 1  # tempered
    np.testing.assert_allclose(b.ll, b._score(b.poses, np.arange(4)), atol=1e-9)
    np.testing.assert_allclose(b.poses, offsets_to_poses(b.prior, b.theta), atol=1e-12)
    assert 0.0 <= b.confidence(b.best()) <= 1.0
    assert b.confidence(b.best(), radius=1.0) == pytest.approx(1.0)  # every pose within 1 m
    for r in (0.01, 0.03, 0.1):  # ADD-S <= ADD: at least as much mass within any radius
        assert b.confidence(b.best(), r, symmetric=True) >= b.confidence(b.best(), r) - 1e-12


def test_new_options_are_checked(caster):
    with pytest.raises(ValueError, match="temper_stages"):
        PoseBelief(caster, SensorModel(), temper_stages=0)
    with pytest.raises(ValueError, match="p_jump"):
        PoseBelief(caster, SensorModel(), p_jump=1.5)
    with pytest.raises(ValueError, match="normal_outlier"):
        SensorModel(normal_outlier=1.0)


def test_the_mode_mean_averages_rotations_not_euler_offsets(caster):
    # a tight cluster of poses about a rotation with β = 89° (xyz Euler offsets of such poses
    # scatter over ±180° in α and γ) averages to the cluster's centre, not far from it
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(5)
    b = _belief(caster, k=300, translation_range=0.1, rotation_range=np.pi)
    centre = np.eye(4)
    centre[:3, :3] = Rotation.from_euler("xyz", [0.4, np.deg2rad(89.0), -0.3]).as_matrix()
    centre[:3, 3] = [0.01, -0.02, 0.03]
    jitter = Rotation.from_rotvec(rng.normal(0.0, np.deg2rad(2.0), (300, 3))).as_matrix()
    b.poses = np.repeat(centre[None], 300, axis=0)
    b.poses[:, :3, :3] = centre[:3, :3] @ jitter
    b.poses[:, :3, 3] += rng.normal(0.0, 0.002, (300, 3))
    b.ll = np.zeros((300, 1))
    mean = b.mode_mean()
    angle = Rotation.from_matrix(mean[:3, :3].T @ centre[:3, :3]).magnitude()
    assert np.degrees(angle) < 0.5 and np.linalg.norm(mean[:3, 3] - centre[:3, 3]) < 0.001


@pytest.mark.parametrize("name", ["bunny", "block"])
def test_the_surface_tree_answers_as_a_default_tree(name):
    from scipy.spatial import cKDTree

    from agents.touch_model import Surface

    surface = Surface(resolve_object(name).reference_mesh)
    rng = np.random.default_rng(0)
    near = surface.points + rng.normal(scale=0.005, size=surface.points.shape)
    far = rng.uniform(-0.3, 0.3, (3000, 3))
    for query in (near, far):
        d, i = surface.tree.query(query)
        d0, i0 = cKDTree(surface.points).query(query)
        np.testing.assert_array_equal(d, d0)
        np.testing.assert_array_equal(i, i0)
