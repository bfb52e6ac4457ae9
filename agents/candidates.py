"""Candidate touch actions: rays through the faces of the object's bounding box (paper §II-B).

The paper samples "uniformly along the faces of a bounding box on the current estimate of the
object pose". Here the box is the axis-aligned bounding box of the reference mesh *in the object
frame*, so it turns and moves with the estimate ``T_world_object``. A point p is drawn uniformly on
the box surface (faces chosen with probability proportional to their area) and the ray points along
that face's inward normal d (optionally tilted by a small random angle): the paper's line. Only its
start is moved back along the line, to where the line enters the *safety sphere*: centred on the
estimated object origin, radius = (farthest box corner from the object origin) + ``margin``.

Why this start: a touch should start in free space. The env executes every action in its space
(an origin inside or touching the object is a *blocked start*: the finger meets the surface on
its way to the origin, see ``envs.probe``), so nothing here relies on the env rejecting a ray; but
a blocked start measures the object from behind the commanded origin, which no planner here
models. Every point of the object lies within the corner radius of its true origin, and every
origin lies at least corner radius + margin from the estimated origin, so an origin can only be
inside (or within the tip radius of) the true object if the estimate's translation is off by more
than ``margin`` minus the tip radius, whatever its rotation error. With the paper's prior (±50 mm
per axis, at most 87 mm in norm) the default :data:`DEFAULT_MARGIN` = 0.12 m rules it out for the
prior and for any later estimate within 0.11 m; for the bunny the origins lie within 0.27 m + |t̂|
of the world origin, well inside the ±0.5 m workspace.

The workspace is never clipped. A start point outside the workspace cube is moved *forward along
its own ray* (same line) to just inside the cube, never past its box face; a ray for which that is
impossible is replaced by a fresh sample. Both keep every action valid without changing the set of
lines the planner chooses from.
"""

from __future__ import annotations

import numpy as np

DEFAULT_MARGIN = 0.12
"""Default clearance of the safety sphere beyond the box corners (m); see the module docstring."""

WORKSPACE_HALF = 0.5
"""Half side of the env's workspace cube [-0.5, 0.5]³ (m)."""

_INSIDE_TOL = 1e-6  # m; origins are kept this far inside the workspace faces
_MAX_RESAMPLE_ROUNDS = 100


def _check_pose(T: np.ndarray, name: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{name} must be a finite 4x4 transform, got shape {T.shape}")
    return T


def tilt_in_cap(
    direction: np.ndarray, helper: np.ndarray, cap: float, rng: np.random.Generator
) -> np.ndarray:
    """Unit vectors (n, 3) drawn uniformly (by area) over the spherical caps of half-angle
    ``cap`` (rad) about unit vectors ``direction`` (n, 3); ``helper`` (n, 3): vectors not
    parallel to them, which fix the caps' tangent frames e1 = d × h / |d × h|, e2 = d × e1."""
    n = len(direction)
    cos_t = rng.uniform(np.cos(cap), 1.0, size=n)  # uniform area on the cap
    sin_t = np.sqrt(1.0 - cos_t**2)
    phi = rng.uniform(0.0, 2.0 * np.pi, size=n)
    e1 = np.cross(direction, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(direction, e1)
    return (
        cos_t[:, None] * direction
        + (sin_t * np.cos(phi))[:, None] * e1
        + (sin_t * np.sin(phi))[:, None] * e2
    )


def back_to_sphere(point: np.ndarray, direction: np.ndarray, radius: float) -> np.ndarray:
    """(n,) distance back along unit ``direction`` (n, 3) from ``point`` (n, 3) (m, inside the
    sphere |x| = ``radius`` about the origin) to where the line enters the sphere: the root
    −s >= 0 of s² + 2 (p·d) s + |p|² − r² = 0."""
    pd = np.einsum("ij,ij->i", point, direction)
    return pd + np.sqrt(pd**2 - np.einsum("ij,ij->i", point, point) + radius**2)


class BoxRaySampler:
    """Sample inward rays through the faces of a box that is fixed in the object frame.

    Args:
        bounds: (2, 3) object-frame axis-aligned box [min, max] (m), e.g. ``mesh.bounds``.
        margin: clearance of the safety sphere (ray starts) beyond the farthest box corner
            (m), >= 0.
        jitter: maximal tilt of a ray away from the inward face normal (rad), in [0, pi/2).
        workspace_half: half side of the workspace cube centred at the world origin (m).
    """

    def __init__(
        self,
        bounds: np.ndarray,
        margin: float = DEFAULT_MARGIN,
        jitter: float = 0.0,
        workspace_half: float = WORKSPACE_HALF,
    ) -> None:
        bounds = np.asarray(bounds, dtype=np.float64)
        if bounds.shape != (2, 3) or not np.all(np.isfinite(bounds)):
            raise ValueError(f"bounds must be a finite (2, 3) [min, max] array, got {bounds!r}")
        if np.any(bounds[1] <= bounds[0]):
            raise ValueError(f"bounds must have max > min on every axis, got {bounds.tolist()}")
        if not (np.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin must be a finite length >= 0 m, got {margin!r}")
        if not (np.isfinite(jitter) and 0.0 <= jitter < np.pi / 2):
            raise ValueError(f"jitter must be an angle in [0, pi/2) rad, got {jitter!r}")
        if not (np.isfinite(workspace_half) and workspace_half > 0.0):
            raise ValueError(f"workspace_half must be > 0 m, got {workspace_half!r}")
        self.bounds = bounds
        self.margin = float(margin)
        self.jitter = float(jitter)
        self.workspace_half = float(workspace_half)
        self.center = bounds.mean(axis=0)  # (3,) object frame, m
        self.half = 0.5 * (bounds[1] - bounds[0])  # (3,) box half extents, m
        corners = np.stack(np.meshgrid(*bounds.T, indexing="ij"), axis=-1).reshape(-1, 3)
        self.radius = float(np.linalg.norm(corners, axis=1).max()) + self.margin  # safety sphere, m
        # Face f = 2 * axis + side: outward normal = (+/-) e_axis; its two tangent axes.
        axes = np.repeat(np.arange(3), 2)  # (6,)
        sides = np.tile([-1.0, 1.0], 3)  # (6,)
        self._axis = axes
        self._side = sides
        self._tangent_axes = np.array([[(a + 1) % 3, (a + 2) % 3] for a in axes])  # (6, 2)
        area = 4.0 * self.half[self._tangent_axes].prod(axis=1)  # (6,) face areas, m²
        self._face_p = area / area.sum()

    def sample_object_frame(
        self, n: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Draw ``n`` rays in the object frame.

        Returns:
            origins (n, 3) m on the safety sphere, unit directions (n, 3), and (n,) the distance
            along each ray from its origin to its box-face point p (m).
        """
        face = rng.choice(6, size=n, p=self._face_p)  # (n,) faces, probability ∝ area
        uv = rng.uniform(-1.0, 1.0, size=(n, 2))  # (n, 2) face coordinates
        rows = np.arange(n)
        axis = self._axis[face]
        side = self._side[face]
        point = np.tile(self.center, (n, 1))  # (n, 3) p on the box surface
        point[rows, axis] += side * self.half[axis]
        for k in range(2):
            t_axis = self._tangent_axes[face, k]
            point[rows, t_axis] += uv[:, k] * self.half[t_axis]
        direction = np.zeros((n, 3))
        direction[rows, axis] = -side  # inward face normal
        if self.jitter > 0.0:
            direction = self._tilt(direction, rng)
        back = back_to_sphere(point, direction, self.radius)  # to the safety sphere
        return point - back[:, None] * direction, direction, back

    def _tilt(self, direction: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Tilt unit vectors (n, 3) uniformly over the spherical cap of half-angle jitter."""
        # Any unit vector orthogonal to the axis-aligned direction: pick a non-parallel helper.
        helper = np.roll(np.abs(direction), 1, axis=1)  # (n, 3), orthogonal for axis-aligned dirs
        return tilt_in_cap(direction, helper, self.jitter, rng)

    def sample(self, T_world_object: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """Sample ``n`` valid candidate actions for the box placed at ``T_world_object``.

        Args:
            T_world_object: (4, 4) current pose estimate.
            n: number of candidates, >= 1.
            rng: the caller's generator (the only source of randomness).

        Returns:
            (n, 6) float64 actions ``[origin (3) world m, unit direction (3)]``; every ray passes
            through a face of the box at the estimate, every origin lies strictly inside the
            workspace cube and on the safety sphere (or, near the workspace walls, between the
            sphere and the box face).
        """
        T = _check_pose(T_world_object, "T_world_object")
        if not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer number of candidates, got {n!r}")
        out = np.empty((n, 6))
        todo = np.arange(n)
        for _ in range(_MAX_RESAMPLE_ROUNDS):
            o_obj, d_obj, back = self.sample_object_frame(len(todo), rng)
            origin = o_obj @ T[:3, :3].T + T[:3, 3]  # s = R o + t, world m
            direction = d_obj @ T[:3, :3].T  # world unit vectors
            advance = self._advance_into_workspace(origin, direction)  # (m,) m, inf = impossible
            ok = advance <= back  # never advance past the box face
            origin = origin + np.where(ok, advance, 0.0)[:, None] * direction  # same line
            out[todo[ok], :3] = origin[ok]
            out[todo[ok], 3:] = direction[ok]
            todo = todo[~ok]
            if todo.size == 0:
                return out
        raise ValueError(
            f"could not place candidate rays inside the workspace cube of half side "
            f"{self.workspace_half} m around the box at translation {T[:3, 3].tolist()}: the "
            f"estimate is too close to the workspace boundary for margin {self.margin} m"
        )

    def sample_at(
        self, poses: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One candidate per pose: ray i passes through a face of the box placed at ``poses[i]``
        (e.g. pose hypotheses drawn from a belief, so the rays go where the object may be).

        Args:
            poses: (n, 4, 4) T_world_object, n >= 1. rng: the caller's generator.

        Returns:
            rays (n, 6) world ``[origin, unit direction]`` placed like :meth:`sample`'s, and the
            same lines in each pose's object frame: origins (n, 3), directions (n, 3) (m).
        """
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4) or not np.all(np.isfinite(poses)):
            raise ValueError(f"poses must be finite (n, 4, 4) transforms, got {poses.shape}")
        n = len(poses)
        rays, o_all, d_all = np.empty((n, 6)), np.empty((n, 3)), np.empty((n, 3))
        todo = np.arange(n)
        for _ in range(_MAX_RESAMPLE_ROUNDS):
            o_obj, d_obj, back = self.sample_object_frame(len(todo), rng)
            R, t = poses[todo, :3, :3], poses[todo, :3, 3]
            origin = np.einsum("nij,nj->ni", R, o_obj) + t  # s = R o + t, world m
            direction = np.einsum("nij,nj->ni", R, d_obj)
            advance = self._advance_into_workspace(origin, direction)
            ok = advance <= back  # never past the box face; same line
            rays[todo[ok], :3] = origin[ok] + advance[ok, None] * direction[ok]
            rays[todo[ok], 3:] = direction[ok]
            o_all[todo[ok]] = o_obj[ok] + advance[ok, None] * d_obj[ok]
            d_all[todo[ok]] = d_obj[ok]
            todo = todo[~ok]
            if todo.size == 0:
                return rays, o_all, d_all
        raise ValueError(
            f"could not place candidate rays inside the workspace cube at {todo.size} poses "
            f"(half side {self.workspace_half} m, margin {self.margin} m)"
        )

    def _advance_into_workspace(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Smallest s >= 0 with origin + s * direction strictly inside the cube (slab method).

        Returns (n,) distances in m; ``inf`` where the ray never enters the cube.
        """
        lim = self.workspace_half - _INSIDE_TOL
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-lim - origin) / direction  # (n, 3)
            t2 = (lim - origin) / direction
        inside_slab = np.abs(origin) < lim  # (n, 3), for direction components that are zero
        t_near = np.where(
            direction == 0.0, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2)
        )
        t_far = np.where(
            direction == 0.0, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2)
        )
        enter = np.maximum(t_near.max(axis=1), 0.0)  # (n,)
        leave = t_far.min(axis=1)
        return np.where(enter < leave, enter, np.inf)


SURFACE_CAP = np.radians(60.0)
"""Largest tilt (rad) of a surface-aimed ray away from the sample's inward normal."""


class SurfaceAim:
    """Rays aimed at surface samples of their pose instead of a box face (half of the belief
    agents' candidates, ``BeliefAgentConfig.surface_share``): a small or thin feature (a mug's
    handle, a scissors' blade) takes few box-face rays, but as many surface-aimed rays as its
    share of the area.

    For pose i (R, t) and a random sample (q, n) of the surface: the direction is −n tilted
    uniformly over a cap of half-angle ``cap`` (and, with a table, its world z made <= 0, so
    that no ray starts below the table top), and the origin is where the line through R q + t
    enters the sampler's safety sphere about t. A ray whose origin is below the sampler's
    ``floor`` (a table's) or outside the workspace keeps its box-face ray.

    Args:
        points, normals: (M, 3) object-frame surface samples (m) and outward unit normals.
        cap: the tilt's half-angle (rad), in [0, pi/2).
    """

    def __init__(self, points: np.ndarray, normals: np.ndarray, cap: float = SURFACE_CAP):
        if not (np.isfinite(cap) and 0.0 <= cap < np.pi / 2):
            raise ValueError(f"cap={cap!r}: expected an angle in [0, pi/2) rad")
        self.points, self.normals, self.cap = points, normals, float(cap)

    def _tilt(self, d: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Unit vectors (n, 3) drawn uniformly over the caps about unit vectors d (n, 3)."""
        helper = np.where(np.abs(d[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        return tilt_in_cap(d, helper, self.cap, rng)

    def apply(self, sampler, poses, rays, o_obj, d_obj, share: float, rng: np.random.Generator):
        """``sampler.sample_at``'s rays (n, 6) and object-frame lines (n, 3), (n, 3) for
        ``poses`` (n, 4, 4), each replaced, in place, with probability ``share`` by a
        surface-aimed ray (class docstring); returns them."""
        pick = np.flatnonzero(rng.random(len(poses)) < share)
        if pick.size == 0:
            return rays, o_obj, d_obj
        R, t = poses[pick, :3, :3], poses[pick, :3, 3]
        j = rng.integers(len(self.points), size=pick.size)
        target = np.einsum("nij,nj->ni", R, self.points[j])  # R q, about t
        d = np.einsum("nij,nj->ni", R, self._tilt(-self.normals[j], rng))  # world unit vectors
        floor = getattr(sampler, "floor", -np.inf)
        if np.isfinite(floor):
            d[:, 2] = -np.abs(d[:, 2])  # never up from below the table top
        back = back_to_sphere(target, d, sampler.radius)  # to the safety sphere about t
        origin = t + target - back[:, None] * d
        lim = sampler.workspace_half - _INSIDE_TOL
        ok = (origin[:, 2] >= floor) & np.all(np.abs(origin) < lim, axis=1)
        k = pick[ok]
        rays[k, :3], rays[k, 3:] = origin[ok], d[ok]
        o_obj[k] = np.einsum("nji,nj->ni", R[ok], origin[ok] - t[ok])  # Rᵀ(o − t)
        d_obj[k] = np.einsum("nji,nj->ni", R[ok], d[ok])  # Rᵀ d
        return rays, o_obj, d_obj


REACHABLE_CHUNK = 16
"""Candidates asked about at a time by :func:`reachable_choice` (most rays are settled by the
first few: the filter is an IK solve per ray)."""


def reachable_choice(
    candidates: np.ndarray,
    scores: np.ndarray,
    chosen: int,
    hits: np.ndarray | None,
    ray_filter,
    rng: np.random.Generator,
) -> int:
    """The index of the ray to take when only the rays that ``ray_filter`` accepts can be made.

    ``ray_filter`` maps rays (N, 6) to (N,) bool (e.g. the arm env's ``reachable``). The agent's
    own choice ``chosen`` stands if it passes (nothing changes, nothing drawn). Else the
    candidates are asked in order of score (highest first), among equal scores those with a
    predicted contact (``hits`` (C, 3), finite rows) first, ties in a random order from
    ``rng``: the best-scored ray that passes, or for a random choice (all scores -inf) a random
    passing ray that would hit. If none passes, ``chosen`` stands.

    Args:
        candidates: (C, 6) rays [origin world m, unit direction].
        scores: (C,) the choice rule's scores (-inf where not scored).
        chosen: the agent's choice, an index into ``candidates``.
        hits: (C, 3) hypothetical contacts (NaN = miss), or None.
        ray_filter: callable (N, 6) -> (N,) bool.
        rng: the agent's generator.
    """
    if bool(np.asarray(ray_filter(candidates[chosen : chosen + 1]))[0]):
        return chosen
    hit = np.zeros(len(candidates)) if hits is None else np.isfinite(hits[:, 0]).astype(float)
    order = np.lexsort((rng.random(len(candidates)), -hit, -np.asarray(scores, dtype=float)))
    order = order[order != chosen]
    for start in range(0, len(order), REACHABLE_CHUNK):
        block = order[start : start + REACHABLE_CHUNK]
        ok = np.asarray(ray_filter(candidates[block]), dtype=bool)
        if ok.any():
            return int(block[np.argmax(ok)])
    return chosen
