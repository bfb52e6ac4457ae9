"""agents.samples: cached even surface samples equal the direct trimesh call, per mesh and seed."""

import numpy as np
import trimesh

from agents.samples import _CACHE, _CACHE_SIZE, even_samples


def direct(mesh, count, seed):
    points, faces = trimesh.sample.sample_surface_even(
        mesh, count, seed=np.random.default_rng(seed)
    )
    return np.asarray(points), np.asarray(faces)


def test_equal_to_the_direct_call_and_cached():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    for seed in (0, 7):
        want = direct(mesh, 500, seed)
        for _ in range(2):  # computed, then from the cache
            got = even_samples(mesh, 500, seed)
            np.testing.assert_array_equal(got[0], want[0], strict=True)
            np.testing.assert_array_equal(got[1], want[1], strict=True)


def test_copies_are_independent_and_meshes_are_told_apart():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    points, _ = even_samples(sphere, 300, 0)
    points[:] = 0.0  # the caller's copy only
    again, _ = even_samples(sphere, 300, 0)
    np.testing.assert_array_equal(again, direct(sphere, 300, 0)[0])
    bigger = sphere.copy()
    bigger.apply_scale(2.0)  # same faces, other vertices: another key
    np.testing.assert_array_equal(even_samples(bigger, 300, 0)[0], direct(bigger, 300, 0)[0])
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    np.testing.assert_array_equal(even_samples(box, 300, 0)[0], direct(box, 300, 0)[0])


def test_the_cache_stays_bounded():
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    for seed in range(_CACHE_SIZE + 3):
        even_samples(mesh, 50, seed)
    assert len(_CACHE) == _CACHE_SIZE
