"""ICP baseline: ICP of the touches against the model, from the same prior as TIQF.

Correspondences: for each touch p, the nearest of dense surface samples m of the mesh (a KD-tree
built once per estimator, queried in the object frame), then the foot of p on the tangent plane at
m (point-to-plane targets; plain nearest samples leave a discretisation floor of several degrees
on 40 noise-free bunny touches, measured). Each iteration solves the rigid Procrustes problem with
:func:`trimesh.registration.procrustes` (no scale, no reflection).

``update`` adds touches and re-runs ICP on all of them *from the prior*, like TIQF's registration.
Warm-starting from the previous estimate was worse: an early ICP on 4-5 touches drifts into a wrong
basin and stays there (20 bunny episodes, 30 noise-free touches from the paper's prior: median
rotation error 51° warm-started, 6.9° from the prior; TIQF 6.1°). With fewer than ``min_points``
touches the estimate stays the prior (three points are the least that fix a rotation).
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree


class IcpEstimator:
    """ICP pose estimator fed touches one by one (point-to-plane targets, restarts from the prior).

    Args:
        object_mesh: reference surface in the object frame (m).
        n_model_points: surface samples used as ICP targets.
        max_iterations: ICP iterations per update.
        tolerance: stop when the mean correspondence distance changes by less than this (m).
        min_points: touches needed before ICP runs (>= 3; default 4, when TIQF starts too).
        rng: generator for the surface samples (None: ``np.random.default_rng(0)``, so two
            estimators on one mesh use the same samples).
    """

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        n_model_points: int = 10000,
        max_iterations: int = 50,
        tolerance: float = 1e-7,
        min_points: int = 4,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not isinstance(object_mesh, trimesh.Trimesh):
            raise ValueError(f"object_mesh must be a trimesh.Trimesh, got {type(object_mesh)!r}")
        if not isinstance(min_points, int | np.integer) or min_points < 3:
            raise ValueError(f"min_points must be an integer >= 3, got {min_points!r}")
        if not isinstance(max_iterations, int | np.integer) or max_iterations < 1:
            raise ValueError(f"max_iterations must be a positive integer, got {max_iterations!r}")
        if not (np.isfinite(tolerance) and tolerance >= 0.0):
            raise ValueError(f"tolerance must be a finite length >= 0 m, got {tolerance!r}")
        rng = np.random.default_rng(0) if rng is None else rng
        samples, face = trimesh.sample.sample_surface_even(object_mesh, n_model_points, seed=rng)
        self.model_points = np.asarray(samples)  # (M, 3) object frame, m
        self.model_normals = np.asarray(object_mesh.face_normals[face])  # (M, 3) unit, outward
        self._tree = cKDTree(self.model_points)
        self.max_iterations = int(max_iterations)
        self.tolerance = float(tolerance)
        self.min_points = int(min_points)
        self._points = np.empty((0, 3))
        self._prior: np.ndarray | None = None
        self._pose: np.ndarray | None = None

    def reset(self, prior: np.ndarray) -> None:
        """Start from the prior (4, 4) T_world_object and forget all touches."""
        prior = np.asarray(prior, dtype=np.float64)
        if prior.shape != (4, 4) or not np.all(np.isfinite(prior)):
            raise ValueError(f"prior must be a finite 4x4 transform, got shape {prior.shape}")
        self._prior = prior.copy()
        self._pose = prior.copy()
        self._points = np.empty((0, 3))

    def update(self, points: np.ndarray) -> np.ndarray:
        """Add world touches (k, 3) m, re-run ICP, return the (4, 4) estimate T_world_object."""
        if self._pose is None:
            raise ValueError("call reset(prior) before update(points)")
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(points)):
            raise ValueError(f"points must be finite world coordinates (k, 3) m, got {points!r}")
        self._points = np.vstack([self._points, points])
        if len(self._points) >= self.min_points:
            self._pose = self._icp(self._prior)
        return self.pose

    def _icp(self, T_world_object: np.ndarray) -> np.ndarray:
        # M = T_object_world maps the touches into the object frame, where the tree lives.
        M = np.linalg.inv(T_world_object)
        previous = np.inf
        for _ in range(self.max_iterations):
            moved = self._points @ M[:3, :3].T + M[:3, 3]  # touches in the object frame
            _, index = self._tree.query(moved)  # nearest model sample m per touch p
            m, n = self.model_points[index], self.model_normals[index]
            along = np.einsum("ij,ij->i", moved - m, n)  # (p − m)·n, signed plane distance
            target = moved - along[:, None] * n  # foot of p on the tangent plane at m
            step = trimesh.registration.procrustes(
                moved, target, reflection=False, scale=False, return_cost=False
            )
            M = step @ M
            cost = float(np.abs(along).mean())
            if previous - cost < self.tolerance:
                break
            previous = cost
        return np.linalg.inv(M)

    @property
    def pose(self) -> np.ndarray:
        """Current (4, 4) estimate T_world_object (the prior until ``min_points`` touches)."""
        if self._pose is None:
            raise ValueError("call reset(prior) before reading pose")
        return self._pose.copy()

    @property
    def points(self) -> np.ndarray:
        """(k, 3) touches so far (world, m)."""
        return self._points.copy()
