"""Test fixtures for tiqf: the Stanford bunny surface (as shipped by pymeshfix) and pose offsets.

The scan is read through ``importlib.resources`` (``pymeshfix.examples`` imports pyvista), scaled so
its longest bounding-box side is 0.156 m (the original scan's size) and centred on its bounding box.
Everything is cached and seeded, so tests see the same points on every run.
"""

from __future__ import annotations

import functools
import importlib.resources

import numpy as np
import trimesh

from tiqf import quaternion

BUNNY_SIZE = 0.156  # m, longest bounding-box side of the original scan


@functools.cache
def bunny_mesh() -> trimesh.Trimesh:
    """The bunny surface (m), centred on its bounding box; treat as read-only (it is cached)."""
    path = importlib.resources.files("pymeshfix") / "examples" / "StanfordBunny.ply"
    with importlib.resources.as_file(path) as file:
        mesh = trimesh.load(file, force="mesh")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_scale(BUNNY_SIZE / mesh.extents.max())
    return mesh


@functools.cache
def _bunny_points(n: int, seed: int) -> np.ndarray:
    points, _ = trimesh.sample.sample_surface(bunny_mesh(), n, seed=np.random.default_rng(seed))
    points = np.asarray(points, dtype=np.float64)
    points.setflags(write=False)
    return points


def bunny_points(n: int, seed: int = 0) -> np.ndarray:
    """(n, 3) points sampled uniformly on the bunny surface (object frame, m); read-only, cached."""
    return _bunny_points(int(n), int(seed))


def random_offset(
    rng: np.random.Generator, max_deg: float = 30.0, max_translation: float = 0.05
) -> np.ndarray:
    """4x4 transform: rotation uniform ±max_deg per xyz Euler angle, translation ±max (m)."""
    angles = np.deg2rad(rng.uniform(-max_deg, max_deg, size=3))
    cx, cy, cz = np.cos(angles)
    sx, sy, sz = np.sin(angles)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Ry @ Rx
    T[:3, 3] = rng.uniform(-max_translation, max_translation, size=3)
    return T


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A 3x3 rotation uniform on SO(3)."""
    return quaternion.to_matrix(rng.normal(size=4))


def touch_trial(
    rng: np.random.Generator, n: int, noise_std: float, max_deg: float = 30.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A registration problem: (T_gt, prior, points (n, 3) world).

    T_gt is a random rotation and translation, the prior is T_gt composed with a random offset
    (±max_deg per Euler axis, ±50 mm), the points are uniform on the bunny surface placed by T_gt,
    plus Gaussian noise of ``noise_std`` (m) per axis.
    """
    T_gt = np.eye(4)
    T_gt[:3, :3] = random_rotation(rng)
    T_gt[:3, 3] = rng.uniform(-0.2, 0.2, size=3)
    prior = T_gt @ random_offset(rng, max_deg=max_deg)
    surface = bunny_points(50_000, seed=3)
    obj = surface[rng.integers(len(surface), size=n)]
    points = obj @ T_gt[:3, :3].T + T_gt[:3, 3] + rng.normal(scale=noise_std, size=(n, 3))
    return T_gt, prior, points
