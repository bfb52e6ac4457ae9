"""agents.touch_model.Surface: which surface sample a contact is scored against."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from agents.touch_model import NORMAL_SCALE, Surface

PLATE = trimesh.creation.box(extents=[0.1, 0.1, 0.002])  # a 2 mm wall, faces at z = ±1 mm
UP = np.array([[0.0, 0.0, 1.0]])


def test_a_point_pushed_through_a_thin_wall_is_scored_on_the_face_it_touched():
    surface = Surface(PLATE)
    p = np.array([[0.01, -0.02, -0.0025]])  # touched on top (normal +z), noise put it below
    d_plain, n_plain = surface.nearest(p)
    assert n_plain[0, 2] < -0.99  # the nearest sample: the bottom face, the wrong side
    assert d_plain[0] == pytest.approx(0.0015, abs=2e-4)
    d, n = surface.nearest(p, UP)
    assert n[0, 2] > 0.99  # the face whose normal the contact measured
    assert d[0] == pytest.approx(0.0035, abs=surface.gap)


def test_without_a_normal_the_lookup_is_the_nearest_sample():
    surface = Surface(PLATE)
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.06, 0.06, (200, 3))
    normals = np.where(rng.random((200, 1)) < 0.5, UP, 0.0)  # half without a normal
    d, n = surface.nearest(p, normals)
    d0, n0 = surface.nearest(p)
    none = ~normals.any(axis=1)
    np.testing.assert_array_equal(d[none], d0[none])
    np.testing.assert_array_equal(n[none], n0[none])
    d1, n1 = Surface(PLATE, normal_scale=0.0).nearest(p, normals)  # λ = 0: position only
    np.testing.assert_array_equal(d1, d0)
    assert NORMAL_SCALE > 0.0


def test_on_a_thick_surface_the_normal_changes_nothing_near_it():
    surface = Surface(trimesh.creation.icosphere(subdivisions=3, radius=0.05))
    rng = np.random.default_rng(1)
    q = surface.points[rng.integers(len(surface.points), size=300)]
    outward = q / np.linalg.norm(q, axis=1, keepdims=True)
    p = q + rng.normal(scale=0.005, size=q.shape)
    d, n = surface.nearest(p, outward)
    d0, n0 = surface.nearest(p)
    assert np.all(np.einsum("ij,ij->i", n, outward) > 0.9)
    assert np.median(np.abs(d - d0)) < 2e-4  # the same sample or a neighbour (m)


@pytest.mark.parametrize("bad", [-0.001, float("nan"), float("inf")])
def test_bad_normal_scale_is_refused(bad):
    with pytest.raises(ValueError, match="normal_scale"):
        Surface(PLATE, normal_scale=bad)
