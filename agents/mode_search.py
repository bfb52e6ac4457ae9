"""A global search for pose modes from the touches themselves, to re-seed a belief that collapsed.

A particle belief that has collapsed onto a wrong pose only explores near it: its moves are scaled
to its own spread, and the fixed mode jumps (180° / ±90° about the principal axes) land a few
degrees off a near-symmetric twin and are rejected. Measured on the ``global`` task before this
module, the truth was up to 20 nats more likely than the estimate in the failed runs while the
belief held no hypothesis near it. The touches say where to look: every contact puts a point of the
surface at the measured point, with the surface's normal along the measured normal.

* :func:`point_pair_poses`: S proposals, each one contact (p, m) matched to a surface sample
  (q, u) of the model: R u = m, turned uniformly about m, t = p − R q (the pose that puts q on p
  with matching normals; RANSAC-like, one correspondence, the spin free);
* optionally (``pair_share``) a share of the proposals from *pairs* of contacts matched to pairs
  of surface samples with the same point-pair feature (:mod:`agents.pair_features`): a matched
  pair fixes the turn about the normal that a single contact leaves free;
* :func:`refine_poses`: point-to-plane ICP of the contacts from each pose, all poses at once
  (batched Kabsch);
* :class:`ModeSearch`: proposals scored by the belief's log posterior (every touch, misses
  included); the best few, and the nine near-symmetric twins of the belief's best hypothesis
  (180° / ±90° about the principal axes), refined and scored again; the most likely of them
  that the belief holds less than ``represented`` of its mass within 1 cm of is a *new mode*
  when its log posterior is within ``margin`` nats of the belief's best hypothesis (or above).
  On the ``table`` task every proposal and refinement is projected onto the table first
  (:meth:`agents.belief.PoseBelief.project`: the nearest stable pose, its yaw and position).
* :func:`polish_pose`: a local scaling series on the log posterior from the belief's best
  hypothesis (the optional ``polish``, once the agent is converged): K hypotheses leave the
  posterior's peak between them, and a converged belief whose moves are scaled to its own small
  spread does not climb to a better pose ~1 cm away. When no other mode is found and the
  polished pose beats the best hypothesis by ``polish_gain`` nats, it is the new mode, however
  much mass lies within 1 cm.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from agents.belief_moves import flip_poses, offsets_to_poses
from agents.checks import check_integers
from agents.pair_features import pair_feature_poses, pair_table


def point_pair_poses(
    points: np.ndarray, normals: np.ndarray, surface, n: int, rng: np.random.Generator
) -> np.ndarray:
    """(n, 4, 4) poses that put a random surface sample on a random contact, normals aligned.

    Args:
        points, normals: (c, 3) contact points (world, m) and unit outward normals, c >= 1.
        surface: :class:`agents.touch_model.Surface` (``points``, ``normals``: object frame).
        n: proposals. rng: the generator.
    """
    i = rng.integers(len(points), size=n)  # contact per proposal
    j = rng.integers(len(surface.points), size=n)  # surface sample per proposal
    m, u = normals[i], surface.normals[j]
    align = _align(u, m)  # (n, 3, 3): R₁ u = m
    spin = Rotation.from_rotvec(m * rng.uniform(-np.pi, np.pi, n)[:, None]).as_matrix()
    R = spin @ align  # turned about m: R u = m still
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = points[i] - np.einsum("nij,nj->ni", R, surface.points[j])  # t = p − R q
    return T


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations taking unit vectors a (n, 3) onto unit vectors b (n, 3) (the shortest
    turn; anti-parallel pairs turn π about an axis perpendicular to a)."""
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=1)
    cos = np.einsum("ij,ij->i", a, b)
    perp = np.cross(a, np.where(np.abs(a[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]))
    axis = np.where(sin[:, None] > 1e-9, axis, perp)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return Rotation.from_rotvec(axis * np.arctan2(sin, cos)[:, None]).as_matrix()


def refine_poses(poses: np.ndarray, points: np.ndarray, surface, iterations: int) -> np.ndarray:
    """(M, 4, 4) poses after ``iterations`` of point-to-plane ICP of ``points`` (c, 3) world, m,
    c >= 3, against ``surface``, each pose on its own (batched Kabsch, no scale)."""
    T = poses.copy()
    M, c = len(T), len(points)
    for _ in range(iterations):
        R, t = T[:, :3, :3], T[:, :3, 3]
        local = _rotate_back(R, points[None] - t[:, None])  # (M, c, 3) Rᵀ(p − t)
        _, index = surface.tree.query(local.reshape(-1, 3))
        q = surface.points[index].reshape(M, c, 3)
        nq = surface.normals[index].reshape(M, c, 3)
        along = _dot(local - q, nq)  # signed distance to q's tangent plane
        target = local - along[..., None] * nq  # the foot on the plane (object frame)
        target_world = _rotate(R, target) + t[:, None]  # R foot + t
        T = np.linalg.inv(_kabsch(points, target_world)) @ T  # S p ≈ foot, so S⁻¹ T fits p
    return T


# The three helpers below are the einsums they replace, term by term in the order this
# project's numpy sums them (bit-identical there; tests/test_mode_search.py checks them to
# rounding, as another CPU may sum in another order), without einsum's per-call overhead on
# these small arrays (a third of refine_poses's time).


def _rotate_back(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(M, c, 3) Rᵀ x of rotations R (M, 3, 3) and points x (M, c, 3): einsum "mji,mcj->mci"."""
    r = R[:, None]  # (M, 1, 3, 3)
    return (x[..., 0:1] * r[..., 0, :] + x[..., 1:2] * r[..., 1, :]) + x[..., 2:3] * r[..., 2, :]


def _rotate(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(M, c, 3) R x of rotations R (M, 3, 3) and points x (M, c, 3): einsum "mij,mcj->mci"
    (whose contiguous sum over j adds the first and last terms first)."""
    r = R[:, None]  # (M, 1, 3, 3): column j of R is r[..., :, j]
    return (x[..., 0:1] * r[..., :, 0] + x[..., 2:3] * r[..., :, 2]) + x[..., 1:2] * r[..., :, 1]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, c) a·b of vectors (M, c, 3): einsum "mci,mci->mc" (first and last terms first)."""
    return (a[..., 0] * b[..., 0] + a[..., 2] * b[..., 2]) + a[..., 1] * b[..., 1]


def _kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(M, 4, 4) rigid transforms S minimizing Σ_c |S_m src_c − dst_mc|² for src (c, 3) and
    dst (M, c, 3) (Kabsch: the SVD of the cross-covariance, reflections excluded)."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=1)  # (3,), (M, 3)
    H = np.einsum("ci,mcj->mij", src - mu_s, dst - mu_d[:, None])  # (M, 3, 3)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.transpose(Vt, (0, 2, 1)) @ np.transpose(U, (0, 2, 1))))
    D = np.tile(np.eye(3), (len(H), 1, 1))
    D[:, 2, 2] = d
    R = np.transpose(Vt, (0, 2, 1)) @ D @ np.transpose(U, (0, 2, 1))  # V D Uᵀ
    S = np.tile(np.eye(4), (len(H), 1, 1))
    S[:, :3, :3] = R
    S[:, :3, 3] = mu_d - np.einsum("mij,j->mi", R, mu_s)  # μ_d − R μ_s
    return S


POLISH_SCALES = (1.0, 0.5, 0.25)
""":func:`polish_pose`'s translation scales in units of the sensor's s (the contact noise)."""

POLISH_GAIN = 1.0
"""Nats by which a polished pose must beat what it would replace (the default ``polish_gain``)."""


def polish_pose(
    belief, start: np.ndarray, rng: np.random.Generator, n: int, start_lp: float | None = None
):
    """The pose (4, 4) of highest log posterior that a local scaling series from ``start``
    (4, 4) finds, and that log posterior: per scale σ_t = s × :data:`POLISH_SCALES` (m, s the
    sensor's std) and σ_r = σ_t / ρ (rad, ρ the RMS distance of the surface samples from their
    centroid: a turn that moves the surface by about σ_t), n poses start ⊕ N(0, diag(σ_t², σ_r²))
    in the body frame (projected onto the table on the ``table`` task), the best kept when it
    beats the current one. ``start_lp``: the start's log posterior, when the caller has it (each
    call re-scores every touch)."""
    pts = belief.surface.points
    rho = float(np.sqrt(np.mean(np.sum((pts - pts.mean(axis=0)) ** 2, axis=1))))  # ρ, m
    if start_lp is None:
        start_lp = float(belief.log_posterior(start[None])[0])
    current, best = start, float(start_lp)
    for scale in POLISH_SCALES:
        sigma_t = scale * belief.sensor.std  # σ_t, m
        offsets = np.hstack(
            [rng.normal(0.0, sigma_t, (n, 3)), rng.normal(0.0, sigma_t / rho, (n, 3))]
        )  # (n, 6): translation m, Euler xyz rad
        candidates = belief.project(current @ offsets_to_poses(np.eye(4), offsets))
        lp = belief.log_posterior(candidates)
        k = int(np.argmax(lp))
        if lp[k] > best:
            current, best = candidates[k], float(lp[k])
    return current, best


def polish_beyond(
    belief, rng: np.random.Generator, n: int, reference: float, gain: float = POLISH_GAIN
) -> np.ndarray | None:
    """:func:`polish_pose` from the belief's best hypothesis (``n`` poses per scale): the
    polished pose (4, 4) when its log posterior beats ``reference`` (nats) by ``gain``, else
    None."""
    pose, lp = polish_pose(belief, belief.best(), rng, n)
    return pose if lp > reference + gain else None


class ModeSearch:
    """Finds a pose mode that the belief misses (module docstring).

    Args:
        n_proposals: point-pair proposals per search.
        n_refine: the best proposals refined by ICP.
        iterations: ICP iterations per refinement.
        margin: a mode within this many nats below the belief's best hypothesis is kept.
        represented: the belief's mass within 1 cm (ADD) of a mode that counts as holding it.
        min_contacts: contacts before a search (>= 3: ICP fixes a rotation from three).
        polish: poses per scale of :func:`polish_pose` from the belief's best hypothesis after
            each search of a settled belief (``twins_only``) that finds no other mode (0: none).
        polish_gain: nats by which the polished pose must beat the best hypothesis.
        pair_share: the share of the ``n_proposals`` made from pairs of contacts
            (:func:`agents.pair_features.pair_feature_poses`; fewer when fewer pairs match),
            the rest from single contacts (:func:`point_pair_poses`).
    """

    def __init__(
        self,
        n_proposals: int = 400,
        n_refine: int = 4,
        iterations: int = 8,
        margin: float = 4.6,
        represented: float = 0.05,
        min_contacts: int = 3,
        polish: int = 0,
        polish_gain: float = POLISH_GAIN,
        pair_share: float = 0.0,
    ) -> None:
        for name, value in (("margin", margin), ("polish_gain", polish_gain)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number of nats >= 0, got {value!r}")
        for name, value in (("represented", represented), ("pair_share", pair_share)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        self.pair_share = float(pair_share)
        self.n_proposals, self.n_refine, self.iterations = n_proposals, n_refine, iterations
        self.min_contacts, self.polish = min_contacts, polish
        minimum = {"n_proposals": 1, "n_refine": 1, "iterations": 1, "min_contacts": 3, "polish": 0}
        check_integers(self, minimum)
        self.margin, self.represented = float(margin), float(represented)
        self.polish_gain = float(polish_gain)

    def find(self, belief, rng: np.random.Generator, twins_only: bool = False) -> np.ndarray | None:
        """The (4, 4) pose of a mode the belief (:class:`agents.belief.PoseBelief`) misses, or
        None (too few contacts, nothing as likely as the belief's best, or already held).
        ``twins_only``: no point-pair proposals, only the twins (a settled belief: the cost no
        longer grows with the episode's touches times ``n_proposals``); with ``polish``, such a
        search that finds no mode returns the polished best hypothesis when it gains
        ``polish_gain`` (:meth:`_polished`)."""
        contact = belief.contact
        if int(contact.sum()) < self.min_contacts:
            return None
        starts = self.starts(belief, rng, twins_only)
        if len(starts) == 0:
            return None
        points = belief.points[contact]
        refined = belief.project(refine_poses(starts, points, belief.surface, self.iterations))
        lp_refined = belief.log_posterior(refined)
        best = float(np.max(belief.log_lik))
        for k in np.argsort(lp_refined)[::-1]:
            if not lp_refined[k] > best - self.margin:
                break
            if belief.confidence(refined[k]) < self.represented:
                return refined[k]
        return self._polished(belief, best, rng) if twins_only else None

    def starts(self, belief, rng: np.random.Generator, twins_only: bool = False) -> np.ndarray:
        """(S, 4, 4) the poses :meth:`find` refines: the ``n_refine`` most likely of
        ``n_proposals`` point-pair proposals (none with ``twins_only`` or without a measured
        normal), then the near-symmetric twins of the belief's best hypothesis (if it has
        any)."""
        contact = belief.contact
        points, normals = belief.points[contact], belief.normals[contact]
        usable = np.linalg.norm(normals, axis=1) > 0.5  # measured normals (zero: none)
        starts = np.empty((0, 4, 4))
        if usable.any() and not twins_only:
            props = self._proposals(points[usable], normals[usable], belief.surface, rng)
            props = belief.project(props)  # on the table task: onto the table
            lp = belief.log_posterior(props)
            starts = props[np.argsort(lp)[::-1][: self.n_refine]]
        if belief.flips is not None:  # the near-symmetric twins of the best hypothesis
            centre, F = belief.flips
            twins = flip_poses(np.repeat(belief.best()[None], len(F), axis=0), centre, F)
            starts = np.concatenate([starts, twins])
        return starts

    def _proposals(self, points, normals, surface, rng: np.random.Generator) -> np.ndarray:
        """(n_proposals, 4, 4) proposals from the contacts (c, 3) with measured normals: the
        ``pair_share`` from contact pairs, the rest from single contacts."""
        pairs = np.empty((0, 4, 4))
        if self.pair_share > 0.0:
            n_pairs = int(round(self.pair_share * self.n_proposals))
            pairs = pair_feature_poses(points, normals, pair_table(surface), n_pairs, rng)
        rest = self.n_proposals - len(pairs)
        if rest == 0:
            return pairs
        return np.concatenate([pairs, point_pair_poses(points, normals, surface, rest, rng)])

    def _polished(self, belief, best: float, rng: np.random.Generator) -> np.ndarray | None:
        """:func:`polish_beyond` the belief's best hypothesis (log posterior ``best``) by
        ``polish_gain``, or None (also with ``polish`` = 0)."""
        if not self.polish:
            return None
        return polish_beyond(belief, rng, self.polish, best, self.polish_gain)
