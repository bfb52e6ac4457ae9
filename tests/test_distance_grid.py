"""DistanceGrid: the Surface's distance tabulated for the planner, and the grid likelihood."""

from __future__ import annotations

import numpy as np
import pytest

from agents.belief import SensorModel, Surface, offsets_to_poses, touch_log_likelihood
from agents.distance_grid import DistanceGrid, distance_grid
from agents.geometry import RayCaster
from agents.update_information import grid_log_likelihood, predicted_touches
from envs.objects import resolve_object

MESH = resolve_object("bunny").reference_mesh


@pytest.fixture(scope="module")
def surface():
    return Surface(MESH)


@pytest.mark.slow  # the default grid: ~2 s to build
def test_the_grid_answers_the_surface_distance_to_a_millimetre_near_the_surface(surface):
    grid = distance_grid(surface)
    rng = np.random.default_rng(0)
    i = rng.integers(len(surface.points), size=5000)
    along = surface.normals[i] * rng.normal(0.0, 0.01, (5000, 1))
    p = surface.points[i] + along + rng.normal(0.0, 0.003, (5000, 3))
    exact, _ = surface.nearest(p)
    err = np.abs(grid.distance(p) - exact)
    assert np.median(err) < 3e-4 and np.percentile(err, 99) < 2e-3
    assert err.max() <= np.sqrt(3) / 2 * grid.spacing + 1e-6  # 1-Lipschitz between nodes
    np.testing.assert_allclose(grid.distance(grid.origin[None] + 0.0), grid.values[0, 0, 0])


def test_a_point_outside_the_grid_is_at_least_as_far_as_the_box(surface):
    grid = distance_grid(surface, spacing=0.01, margin=0.01)
    far = surface.points.max(axis=0) + np.array([[0.3, 0.0, 0.0], [0.0, 1.0, 0.0]])
    d = grid.distance(far)
    assert d[0] >= 0.3 - 1e-12 and d[1] >= 1.0 - 1e-12
    assert np.all(d <= surface.nearest(far)[0] + 1e-9)  # never beyond the true distance


def test_one_grid_per_surface_samples_and_spacing(surface):
    coarse = distance_grid(surface, spacing=0.01, margin=0.01)
    assert coarse is distance_grid(Surface(MESH), spacing=0.01, margin=0.01)  # the same samples
    assert distance_grid(surface, spacing=0.012, margin=0.01) is not coarse
    with pytest.raises(ValueError, match="spacing"):
        DistanceGrid(surface, spacing=0.0)


@pytest.mark.slow  # the default grid
def test_the_grid_likelihood_is_the_updates_without_normals_to_rounding_of_the_distance(surface):
    caster, sensor = RayCaster(MESH), SensorModel()
    rng = np.random.default_rng(1)
    start = rng.normal(size=(9, 3))
    start *= 0.3 / np.linalg.norm(start, axis=1, keepdims=True)
    aim = rng.uniform(-0.08, 0.08, (9, 3))  # some rays pass the bunny
    d = (aim - start) / np.linalg.norm(aim - start, axis=1, keepdims=True)
    rays = np.hstack([start, d])
    theta = rng.uniform(-1.0, 1.0, (6, 6)) * np.array([0.02, 0.02, 0.02, 0.5, 0.5, 0.5])
    poses = offsets_to_poses(np.eye(4), theta)
    contact, points, _ = predicted_touches(caster, surface, rays, poses, sensor.tip_radius)
    assert contact.any() and not contact.all()
    J, C = contact.shape
    touches = np.broadcast_to(rays[None], (J, C, 6)).reshape(-1, 6)
    args = (contact.reshape(-1), points.reshape(-1, 3), np.zeros((J * C, 3)), poses, sensor)
    exact = touch_log_likelihood(caster, surface, touches, *args).reshape(len(poses), J, C)
    got = grid_log_likelihood(caster, distance_grid(surface), sensor, rays, contact, points, poses)
    np.testing.assert_array_equal(got[:, ~contact], exact[:, ~contact])  # misses: exact
    diff = np.abs(got - exact)[:, contact]
    assert np.median(diff) < 0.05 and diff.max() < 1.0  # nats
