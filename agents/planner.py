"""One-step lookahead: score candidate rays by the information gain of their hypothetical touch.

Paper §II-B, eq. (argmax): for every candidate action â the hypothetical measurement ẑ is the
ray-mesh intersection with the object *at the current estimate*; the one-step posterior p(x |
z_1:t-1, ẑ) comes from :meth:`tiqf.TIQF.lookahead`, and the chosen action is

    a* = argmax_â D( p(x | z_1:t-1, ẑ) ‖ p(x | z_1:t-1) )

with D one of :data:`tiqf.divergences.DIVERGENCES` (p = posterior, q = current belief). Rays that
miss the estimated object get score −inf. ``np.argmax`` returns the first maximum, so ties go to the
lowest candidate index (deterministic for a given candidate order).

:func:`drop_edge_hits` applies the agents' ``hit_offset`` safeguard lazily, in score order (same
choices: 0 of 4200 result rows changed); decision with 1000 candidates after 30 touches
(``scripts/_bench_agents.py``): median 2.0-3.6 ms per criterion on a shared 2-core machine in the
helper's run, 2.1-3.0 ms in ``bench_results.json`` (was 3.0-6.3 ms when every hit was checked).

:func:`expected_scores` is an option (not the agents' default, ``pose_samples`` = K > 1 of
:class:`agents.agent.TouchAgent`): the same criterion averaged over the estimate and K - 1 poses
drawn from the belief (:func:`sample_poses`), where a pose that the ray misses contributes D = 0:
the expectation over the outcome. It favours long shots (high gain, 30-70 % predicted hits) on an
overconfident belief: KL, K = 8, 4x inflated covariance, 30 paired runs x 20 touches (500
candidates): 15.0 contacts, 6.1 mm median ADI at touch 15, 70 % success (16x: 15.5, 6.7 mm, 67 %;
the default: 17.3 contacts, 5.3 mm, 90 %).
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from tiqf import quaternion
from tiqf.divergences import DIVERGENCES
from tiqf.measurement import tangent_basis
from tiqf.quaternion import align_signs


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
        self._v0 = np.array(mesh.triangles[:, 0])  # (F, 3) first vertex of each face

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

    def robust_hits_object_frame(
        self, origins: np.ndarray, directions: np.ndarray, offset: float, min_cos: float
    ) -> np.ndarray:
        """(n,) whether object-frame rays (origins (n, 3), unit directions (n, 3)) hit the mesh
        with cos(incidence) >= ``min_cos`` and still hit when shifted by ``offset`` (m) along
        ±u, ±v perpendicular to them (the test of :func:`robust_hits`, per ray in its own frame).
        """
        tri = self._intersector.intersects_first(origins, directions)  # -1: miss
        ok = tri >= 0
        cos = -np.einsum("ij,ij->i", self._face_normals[np.maximum(tri, 0)], directions)
        ok &= cos >= min_cos
        if offset > 0.0 and ok.any():
            u, v = perpendicular_frames(directions[ok])
            shifted = origins[ok][None] + offset * np.stack([u, -u, v, -v])  # (4, m, 3)
            d = np.broadcast_to(directions[ok], shifted.shape).reshape(-1, 3)
            side = self._intersector.intersects_first(shifted.reshape(-1, 3), d) >= 0
            ok[ok] = side.reshape(4, -1).all(axis=0)
        return ok

    def cast_poses_travel(
        self, rays: np.ndarray, poses: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance along each of C world rays to its first hit on the mesh at each of K poses.

        The fast path of the planners: embree's first-hit triangle only
        (``intersects_first``), then the ray–plane distance s = (v₀ − o)·n / (d·n) of that
        triangle, all in the object frame (a rigid motion keeps distances).

        Args:
            rays: (C, 6) ``[origin (3) world m, unit direction (3)]``. poses: (K, 4, 4).

        Returns:
            distance (K, C) m from the origin to the hit (NaN: miss), cos_incidence (K, C) −n·d.
        """
        rays = np.asarray(rays, dtype=np.float64)
        R, t = poses[:, :3, :3], poses[:, :3, 3]  # (K, 3, 3), (K, 3)
        K, C = len(poses), len(rays)
        origin_obj = ((rays[None, :, :3] - t[:, None]) @ R).reshape(-1, 3)  # Rᵀ(s − t), rows
        direction_obj = (rays[None, :, 3:] @ R).reshape(-1, 3)  # Rᵀ d
        distance = np.full(K * C, np.nan)
        cos_inc = np.full(K * C, np.nan)
        if K * C:
            tri = self._intersector.intersects_first(origin_obj, direction_obj)  # -1: miss
            hit = np.flatnonzero(tri >= 0)
            n = self._face_normals[tri[hit]]
            d = direction_obj[hit]
            dn = np.einsum("ij,ij->i", d, n)
            v0 = self._v0[tri[hit]]
            distance[hit] = np.einsum("ij,ij->i", v0 - origin_obj[hit], n) / dn  # ray–plane
            cos_inc[hit] = -dn
        return distance.reshape(K, C), cos_inc.reshape(K, C)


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


def drop_edge_hits(
    caster: RayCaster,
    rays: np.ndarray,
    T_world_object: np.ndarray,
    hits: np.ndarray,
    scores: np.ndarray,
    offset: float,
    chunk: int = 32,
) -> None:
    """Apply the ``offset`` check of :func:`robust_hits` in descending score order, in place.

    Candidates are examined best first (ties by index), ``chunk`` at a time, until one passes;
    those that fail get score −inf and a NaN hit. The choice (first argmax) is the same as checking
    every hit first, but only ~``chunk`` candidates are cast 4 more times instead of all of them;
    unexamined candidates keep their score and hit.

    Args:
        caster: ray caster of the object mesh. rays: (C, 6) candidate rays (world).
        T_world_object: (4, 4) the estimate. offset: sideways shift (m); <= 0 does nothing.
        hits: (C, 3) hypothetical contacts (world m, NaN = miss), modified in place.
        scores: (C,) scores (−inf = not a candidate), modified in place.
    """
    if offset <= 0.0:
        return
    order = np.argsort(-scores, kind="stable")  # best first, ties by index; -inf last
    order = order[np.isfinite(scores[order])]
    for start in range(0, len(order), chunk):
        part = order[start : start + chunk]
        ok = robust_hits(caster, rays[part], T_world_object, offset)
        scores[part[~ok]] = -np.inf
        hits[part[~ok]] = np.nan
        if ok.any():
            return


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
        criterion: a key of :data:`tiqf.divergences.DIVERGENCES`.

    Returns:
        (C,) scores; non-finite values (a numerically degenerate posterior) become −inf so they
        never win.
    """
    if criterion not in DIVERGENCES:
        raise ValueError(f"criterion must be one of {sorted(DIVERGENCES)}, got {criterion!r}")
    mu_p = align_signs(np.asarray(means, dtype=np.float64), mean)
    scores = np.asarray(DIVERGENCES[criterion](mu_p, covs, mean[None], cov[None]), dtype=np.float64)
    return np.where(np.isfinite(scores), scores, -np.inf)


def lookahead_scores(filt, points: np.ndarray, criterion: str) -> np.ndarray:
    """Score hypothetical contacts (C, 3) world (NaN = miss) against the filter's belief.

    Args:
        filt: a :class:`tiqf.TIQF` (only ``lookahead``, ``mean`` and ``cov`` are used; unchanged).
        points: (C, 3) hypothetical world contacts, NaN rows for rays that miss.
        criterion: a key of :data:`tiqf.divergences.DIVERGENCES`.

    Returns:
        (C,) scores, −inf for misses.
    """
    hit = np.flatnonzero(np.isfinite(points).all(axis=1))
    scores = np.full(len(points), -np.inf)
    if hit.size:
        means, covs = filt.lookahead(points[hit])
        scores[hit] = score_posteriors(means, covs, filt.mean, filt.cov, criterion)
    return scores


def sample_poses(filt, n: int, rng: np.random.Generator, inflation: float = 1.0) -> np.ndarray:
    """Poses (n, 4, 4) T_world_object drawn around a filter's belief; the first is the estimate.

    Rotations x̄ ⊗ [1, δ]/‖·‖ with δ ~ N(0, inflation · cov_t) in the tangent space at x̄ (δ is half
    the body-frame rotation vector), each turned about the data centroid, t_k = s̄ - R_k ō (eq. 14),
    so the measured points stay where they are on average. Before any update the draws are around
    the prior with Σ0 (so with the default σ0 every rotation is as likely), all with t_k = t̂.

    Built on the public API of :class:`tiqf.TIQF` only: cov_t = Bᵀ Σ̄ B with the tangent basis B
    at x̄ (exact: Σ̄ = B cov_t Bᵀ + radial x̄x̄ᵀ and Bᵀx̄ = 0), and ō = R̂ᵀ(s̄ - t̂) (the exact
    inverse of t̂ = s̄ - R̂ ō).

    Args:
        filt: a :class:`tiqf.TIQF` (``mean``, ``cov``, ``pose``, ``points``; unchanged).
        n: number of poses (>= 1); pose 0 is ``filt.pose`` itself, bit for bit.
        rng: the caller's generator (the only source of randomness).
        inflation: variance factor (> 0) on the tangent covariance; the ICP-style Σ̄ is
            overconfident (:mod:`tiqf.filter`: E[δᵀΣ⁻¹δ] ~12 instead of 3 at 5 mm).
    """
    if not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be a positive integer number of poses, got {n!r}")
    if not (np.isfinite(inflation) and inflation > 0.0):
        raise ValueError(f"inflation must be a finite variance factor > 0, got {inflation!r}")
    x_bar, T_hat, S = filt.mean, filt.pose, filt.points  # (4,), (4, 4), (N, 3)
    B = tangent_basis(x_bar)  # (4, 3)
    cov_t = B.T @ filt.cov @ B  # tangent block of Σ̄
    L = np.linalg.cholesky(inflation * cov_t)  # (3, 3), δ = L ε
    delta = rng.standard_normal((n - 1, 3)) @ L.T  # (n-1, 3) tangent draws
    y = np.concatenate([np.ones((n - 1, 1)), delta], axis=1)
    y /= np.linalg.norm(y, axis=1, keepdims=True)  # [1, δ]/‖·‖
    R = quaternion.to_matrix(quaternion.multiply(x_bar, y))  # (n-1, 3, 3) of x̄ ⊗ y
    if len(S):
        s_bar = S.mean(axis=0)
        o_bar = T_hat[:3, :3].T @ (s_bar - T_hat[:3, 3])  # ō = R̂ᵀ(s̄ - t̂)
        t = s_bar - R @ o_bar  # t_k = s̄ - R_k ō (eq. 14)
    else:
        t = np.broadcast_to(T_hat[:3, 3], (n - 1, 3))
    T = np.repeat(np.eye(4)[None], n, axis=0)
    T[1:, :3, :3], T[1:, :3, 3] = R, t
    T[0] = T_hat  # bit for bit the estimate
    return T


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
    hypothetical measurement ẑ is predicted on each of K poses T_k (:func:`sample_poses`): its
    surface point o_k = T_k⁻¹ ẑ_k has the known correspondence, and its posterior is
    ``filt.lookahead`` of the same model point at the estimate, T̂ o_k. A ray that misses T_k (or
    grazes it, cos(incidence) < ``min_incidence_cos``) yields no update, i.e. D = 0, so the score
    is the Monte-Carlo expectation E_k[D(p(x | z, ẑ_k) ‖ p(x | z))] over the predictive
    distribution of the outcome, hit or miss.

    Args:
        filt: a :class:`tiqf.TIQF` (``lookahead``, ``pose``, ``mean``, ``cov``; unchanged).
        caster: ray caster of the object mesh.
        rays: (C, 6) candidate rays (world). poses: (K, 4, 4) pose samples, e.g. pose 0 = T̂.
        criterion: a key of :data:`tiqf.divergences.DIVERGENCES`.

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
