"""One-step lookahead: score candidate rays by the information gain of their hypothetical touch.

Paper §II-B, eq. (argmax): for every candidate action â the hypothetical measurement ẑ is the
ray-mesh intersection with the object *at the current estimate*; the one-step posterior p(x |
z_1:t-1, ẑ) comes from :meth:`tiqf.TIQF.lookahead`, and the chosen action is

    a* = argmax_â D( p(x | z_1:t-1, ẑ) ‖ p(x | z_1:t-1) )

with D one of :data:`tiqf.divergences.CRITERIA` (p = posterior, q = current belief). Rays that miss
the estimated object get score −inf. ``np.argmax`` returns the first maximum, so ties go to the
lowest candidate index (deterministic for a given candidate order).

:func:`expected_scores` is an option (not the agents' default, see :mod:`agents.agent` for its
measured effect): the same criterion averaged over poses drawn from the belief, where a pose that
the ray misses contributes D = 0.
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from tiqf.divergences import CRITERIA


class RayCaster:
    """First hits of world-frame rays on a mesh placed at a pose (embree through trimesh).

    The intersector (embree BVH) is built once; rays are moved into the object frame instead of
    moving the mesh, so nothing is rebuilt when the pose changes.

    Args:
        mesh: the object's reference surface in its own frame (m).
    """

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise ValueError(f"mesh must be a non-empty trimesh.Trimesh, got {mesh!r}")
        self.mesh = mesh
        self._intersector = RayMeshIntersector(mesh)
        self._face_normals = np.array(mesh.face_normals)  # (F, 3) object frame, read once

    def cast(self, rays: np.ndarray, T_world_object: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Intersect rays with the mesh at ``T_world_object``.

        Args:
            rays: (C, 6) ``[origin (3) world m, direction (3) nonzero]``.
            T_world_object: (4, 4) pose of the mesh.

        Returns:
            points: (C, 3) first hit points in the world frame (m), NaN rows for rays that miss.
            normals: (C, 3) unit outward normals of the hit faces (world), NaN rows for misses.
        """
        rays = np.asarray(rays, dtype=np.float64)
        if rays.ndim != 2 or rays.shape[1] != 6:
            raise ValueError(f"rays must have shape (C, 6), got {rays.shape}")
        T = np.asarray(T_world_object, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"T_world_object must be 4x4, got shape {T.shape}")
        R, t = T[:3, :3], T[:3, 3]
        points = np.full((len(rays), 3), np.nan)
        normals = np.full((len(rays), 3), np.nan)
        if len(rays) == 0:
            return points, normals
        origin_obj = (rays[:, :3] - t) @ R  # o = Rᵀ (s − t), row form
        direction_obj = rays[:, 3:] @ R  # d_obj = Rᵀ d
        loc, index_ray, index_tri = self._intersector.intersects_location(
            origin_obj, direction_obj, multiple_hits=False
        )
        points[index_ray] = loc @ R.T + t  # s = R o + t
        normals[index_ray] = self._face_normals[index_tri] @ R.T
        return points, normals

    def cast_poses(self, rays: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Intersect the same world rays with the mesh at each of K poses, in one embree call.

        Args:
            rays: (C, 6) ``[origin (3) world m, unit direction (3)]``.
            poses: (K, 4, 4) T_world_object.

        Returns:
            points: (K, C, 3) first hits in the *object* frame (m), NaN rows for misses.
            cos_incidence: (K, C) −n·d of the hit faces (1 = head-on), NaN for misses.
        """
        rays = np.asarray(rays, dtype=np.float64)
        R, t = poses[:, :3, :3], poses[:, :3, 3]  # (K, 3, 3), (K, 3)
        K, C = len(poses), len(rays)
        origin_obj = np.einsum("kcj,kji->kci", rays[None, :, :3] - t[:, None], R)  # Rᵀ(s − t)
        direction_obj = np.einsum("cj,kji->kci", rays[:, 3:], R)  # Rᵀ d
        points = np.full((K * C, 3), np.nan)
        cos_inc = np.full(K * C, np.nan)
        if K * C == 0:
            return points.reshape(K, C, 3), cos_inc.reshape(K, C)
        d = direction_obj.reshape(-1, 3)
        loc, index_ray, index_tri = self._intersector.intersects_location(
            origin_obj.reshape(-1, 3), d, multiple_hits=False
        )
        points[index_ray] = loc
        cos_inc[index_ray] = -np.einsum("ij,ij->i", self._face_normals[index_tri], d[index_ray])
        return points.reshape(K, C, 3), cos_inc.reshape(K, C)


def perpendicular_frames(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (C, 3) each, orthogonal to each other and to the directions (C, 3)."""
    d = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    helper = np.where(np.abs(d[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])  # not parallel
    u = np.cross(d, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(d, u)


def robust_hits(
    caster: RayCaster, rays: np.ndarray, T_world_object: np.ndarray, offset: float
) -> np.ndarray:
    """Which rays (C, 6) still hit the mesh at ``T_world_object`` when shifted sideways.

    Each ray is also cast shifted by ``offset`` (m) along ±u and ±v, two axes perpendicular to it.

    Returns:
        (C,) bool, True where all four shifted rays hit.
    """
    u, v = perpendicular_frames(rays[:, 3:])
    shifted = np.tile(rays, (4, 1))
    shifted[:, :3] += offset * np.concatenate([u, -u, v, -v])  # (4C, 3) origins moved sideways
    points, _ = caster.cast(shifted, T_world_object)
    return np.isfinite(points[:, 0]).reshape(4, len(rays)).all(axis=0)


def hypothetical_contacts(
    caster: RayCaster,
    rays: np.ndarray,
    T_world_object: np.ndarray,
    min_incidence_cos: float = 0.0,
    hit_offset: float = 0.0,
) -> np.ndarray:
    """Contacts (C, 3) world m that the rays (C, 6) would make on the object at the estimate.

    NaN rows for rays that miss, and for hits a small estimate error would likely turn into misses:
    the information gain is largest near the silhouette of the estimated object (long lever arms),
    exactly where a touch of the true object misses. A hit is kept only if the ray meets the surface
    with cos(incidence) >= ``min_incidence_cos`` (not grazing) and, for ``hit_offset`` > 0 m, the
    same ray shifted by ``hit_offset`` along ±u, ±v (perpendicular to it) hits as well.
    """
    points, normals = caster.cast(rays, T_world_object)
    d = rays[:, 3:] / np.linalg.norm(rays[:, 3:], axis=1, keepdims=True)
    cos_incidence = -np.einsum("ij,ij->i", normals, d)  # NaN for misses
    points[~(cos_incidence >= min_incidence_cos)] = np.nan
    if hit_offset > 0.0:
        ok = np.flatnonzero(np.isfinite(points[:, 0]))
        points[ok[~robust_hits(caster, rays[ok], T_world_object, hit_offset)]] = np.nan
    return points


def align_signs(means: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Flip quaternions (C, 4) onto the hemisphere of ``reference`` (4,): q, −q are one rotation."""
    sign = np.where(means @ reference < 0.0, -1.0, 1.0)  # (C,)
    return means * sign[:, None]


def score_posteriors(
    means: np.ndarray,
    covs: np.ndarray,
    mean: np.ndarray,
    cov: np.ndarray,
    criterion: str,
) -> np.ndarray:
    """Information gain D(posterior_c ‖ current) of C hypothetical posteriors.

    Args:
        means: (C, 4) posterior quaternion means; covs: (C, 4, 4) posterior covariances.
        mean: (4,) current mean; cov: (4, 4) current covariance.
        criterion: a key of :data:`tiqf.divergences.CRITERIA`.

    Returns:
        (C,) scores; non-finite values (a numerically degenerate posterior) become −inf so they
        never win.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {sorted(CRITERIA)}, got {criterion!r}")
    mu_p = align_signs(np.asarray(means, dtype=np.float64), mean)
    scores = np.asarray(CRITERIA[criterion](mu_p, covs, mean[None], cov[None]), dtype=np.float64)
    return np.where(np.isfinite(scores), scores, -np.inf)


def lookahead_scores(filt, points: np.ndarray, criterion: str) -> np.ndarray:
    """Score hypothetical contacts (C, 3) world (NaN = miss) against the filter's belief.

    Args:
        filt: a :class:`tiqf.TIQF` (only ``lookahead``, ``mean`` and ``cov`` are used; unchanged).
        points: (C, 3) hypothetical world contacts, NaN rows for rays that miss.
        criterion: a key of :data:`tiqf.divergences.CRITERIA`.

    Returns:
        (C,) scores, −inf for misses.
    """
    hit = np.flatnonzero(np.isfinite(points).all(axis=1))
    scores = np.full(len(points), -np.inf)
    if hit.size:
        means, covs = filt.lookahead(points[hit])
        scores[hit] = score_posteriors(means, covs, filt.mean, filt.cov, criterion)
    return scores


def expected_scores(
    filt,
    caster: RayCaster,
    rays: np.ndarray,
    poses: np.ndarray,
    criterion: str,
    min_incidence_cos: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Information gain of candidate rays averaged over K poses drawn from the belief.

    The paper scores the touch the ray would make on the object *at the estimate*. Here the
    hypothetical measurement ẑ is predicted on each of K poses T_k (``filt.sample_poses``): its
    surface point o_k = T_k⁻¹ ẑ_k has the known correspondence, and its posterior is
    ``filt.lookahead`` of the same model point at the estimate, T̂ o_k. A ray that misses T_k (or
    grazes it, cos(incidence) < ``min_incidence_cos``) yields no update, i.e. D = 0, so the score
    is the Monte-Carlo expectation E_k[D(p(x | z, ẑ_k) ‖ p(x | z))] over the predictive
    distribution of the outcome, hit or miss.

    Args:
        filt: a :class:`tiqf.TIQF` (``lookahead``, ``pose``, ``mean``, ``cov``; unchanged).
        caster: ray caster of the object mesh.
        rays: (C, 6) candidate rays (world). poses: (K, 4, 4) pose samples, e.g. pose 0 = T̂.
        criterion: a key of :data:`tiqf.divergences.CRITERIA`.

    Returns:
        scores (C,): mean gain, −inf for rays that miss every pose; hit_rate (C,) share of the
        poses hit.
    """
    o, cos_inc = caster.cast_poses(rays, poses)  # (K, C, 3) object frame, (K, C)
    hit = cos_inc >= min_incidence_cos  # (K, C); NaN (miss) compares False
    T = filt.pose
    gains = np.zeros(hit.shape)
    if hit.any():
        p = o[hit] @ T[:3, :3].T + T[:3, 3]  # the same model points at the estimate, T̂ o_k
        means, covs = filt.lookahead(p)
        gains[hit] = np.maximum(score_posteriors(means, covs, filt.mean, filt.cov, criterion), 0.0)
    hit_rate = hit.mean(axis=0)
    scores = np.where(hit_rate > 0.0, gains.mean(axis=0), -np.inf)  # E_k[D], miss -> D = 0
    return scores, hit_rate
