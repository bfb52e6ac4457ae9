"""update_information: the expected information of a touch under the update's own likelihood."""

from __future__ import annotations

import numpy as np
import pytest
from _planning_scene import poses_near_identity as _poses
from _planning_scene import rays_at_origin as _rays
from scipy.special import logsumexp

from agents.belief import SensorModel, Surface, offsets_to_poses, touch_log_likelihood
from agents.geometry import RayCaster
from agents.update_information import predicted_touches, update_information
from envs.objects import resolve_object

MESH = resolve_object("bunny").reference_mesh
SENSOR = SensorModel()


@pytest.fixture(scope="module")
def model():
    return RayCaster(MESH), Surface(MESH)


def test_hypotheses_that_agree_tell_nothing(model):
    rng = np.random.default_rng(0)
    poses = np.repeat(_poses(1, rng, 0.3), 4, axis=0)
    info = update_information(*model, SENSOR, _rays(30, rng), poses, np.ones(4))
    np.testing.assert_allclose(info, 0.0, atol=1e-9)


def test_a_ray_that_one_hypothesis_hits_and_the_other_misses():
    """Pose 0 hits, pose 1 (30 cm away) misses: the contact rules out pose 1 (≈ ln 2), the miss
    leaves it weight 1 against ε: -ln((1 + ε) / 2); the mean of the two."""
    caster, surface = RayCaster(MESH), Surface(MESH)
    poses = offsets_to_poses(np.eye(4), np.array([[0.0] * 6, [0.3, 0, 0, 0, 0, 0]]))
    ray = np.array([[0.0, -0.4, 0.0, 0.0, 1.0, 0.0]])
    info = update_information(caster, surface, SENSOR, ray, poses, np.ones(2))
    eps = SENSOR.miss_eps
    assert info[0] == pytest.approx(0.5 * np.log(2.0) - 0.5 * np.log((1 + eps) / 2), abs=0.01)


@pytest.mark.parametrize("with_normals", [True, False])
def test_matches_the_sum_written_out_one_touch_and_one_pose_at_a_time(model, with_normals):
    caster, surface = model
    rng = np.random.default_rng(1)
    rays, poses, w = _rays(7, rng), _poses(5, rng, 0.5), rng.uniform(0.2, 1.0, 5)
    contact, points, normals = predicted_touches(caster, surface, rays, poses, SENSOR.tip_radius)
    assert contact.any() and not contact.all()
    normals = normals if with_normals else np.zeros_like(normals)  # zero: no normal factor
    w = w / w.sum()
    expected = np.zeros(len(rays))
    for c in range(len(rays)):
        for j in range(len(poses)):
            one = slice(c, c + 1)
            z = (rays[one], contact[j, one], points[j, one], normals[j, one])
            ll = touch_log_likelihood(caster, surface, *z, poses, SENSOR)[:, 0]  # (K,)
            expected[c] += w[j] * (ll[j] - logsumexp(np.log(w) + ll))
    got = update_information(caster, surface, SENSOR, rays, poses, w, normals=with_normals)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert np.all(got >= -1e-12)


def test_each_pose_explains_its_own_predicted_contact(model):
    """The predicted touch is where the tip meets the surface: on the surface, with the free
    space before it, so the pose's own likelihood is the noise-free maximum."""
    caster, surface = model
    rng = np.random.default_rng(2)
    rays, poses = _rays(40, rng), _poses(3, rng, 1.0)
    contact, points, normals = predicted_touches(caster, surface, rays, poses, SENSOR.tip_radius)
    j, c = np.nonzero(contact)
    assert len(j) > 20
    R, t = poses[j, :3, :3], poses[j, :3, 3]
    p_obj = np.einsum("hba,hb->ha", R, points[j, c] - t)  # Rᵀ(p − t)
    dist, _ = surface.nearest(p_obj)
    assert np.median(dist) < 1e-3  # a tip radius off the ray, on the surface
    np.testing.assert_allclose(np.linalg.norm(normals[j, c], axis=1), 1.0, atol=1e-9)
    assert np.all(points[~contact] == 0.0) and np.all(normals[~contact] == 0.0)


def test_bad_weights_raise(model):
    poses = _poses(2, np.random.default_rng(3), 0.1)
    rays = _rays(3, np.random.default_rng(3))
    for w in (np.ones(3), np.array([1.0, -1.0]), np.zeros(2)):
        with pytest.raises(ValueError, match="weights: expected 2 non-negative"):
            update_information(*model, SENSOR, rays, poses, w)
