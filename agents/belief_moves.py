"""Moves of the pose hypotheses: offsets ↔ poses, mode jumps, delayed-acceptance MH sweeps.

A hypothesis is the offset θ = (d, e) (6,) from the prior T0 = (R0, t0): ``R = R(e)ᵀ R0``,
``t = t0 − d`` (xyz Euler angles e, as the env draws the prior), and the prior is uniform on the
box |θ_i| ≤ h_i. A sweep proposes one move per hypothesis and accepts it by Metropolis–Hastings
against a tempered posterior π_φ(θ) ∝ 1[θ in box] Π_{j<n} L_j(θ) · L_n(θ)^φ (the newest touch n
raised to the temperature φ, :mod:`agents.tempering`):

* random walk: θ' = θ + ε, ε ~ N(0, diag(s²)); symmetric, so α = π_φ(θ') / π_φ(θ). When the
  rotation box is the whole torus (h = π) the angles wrap around: each rotation is covered twice
  by the torus and the prior stays uniform on it;
* mode jump: R' = R F, F one of the nine rotations of 180° and ±90° about the mesh's principal
  axes (drawn uniformly: the set is closed under inversion), about the mesh's centroid c
  (t' = t + R c − R F c). F preserves the Haar measure μ on SO(3), and dθ = dμ / |cos β| for xyz
  Euler angles (β the middle one), so the exact acceptance carries the Jacobian
  |cos β| / |cos β'|; with m(R) Euler representations of R inside the box, θ' is one of them drawn
  uniformly and the proposal ratio adds m(R') / m(R).

Delayed acceptance (Christen & Fox 2005): stage 1 accepts with min(1, r₁), r₁ the ratio on the
newest ``screen`` touches (and the proposal's correction); stage 2 scores the survivors on the
older touches and accepts with min(1, r / r₁). Exact for π_φ, and most rejected proposals (the
flips above all) cost only the screen touches.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

ScoreFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""score(poses (P, 4, 4), touch indices (m,)) -> (P, m) per-touch log-likelihoods."""


def offsets_to_poses(prior: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Poses (K, 4, 4) of offsets θ (K, 6) = (d, e) from the prior T0 (4, 4):
    R_k = R(e_k)ᵀ R0 (xyz Euler, as the env draws the prior), t_k = t0 − d_k."""
    K = len(theta)
    T = np.repeat(np.eye(4)[None], K, axis=0)
    R_off = Rotation.from_euler("xyz", theta[:, 3:]).as_matrix()  # (K, 3, 3) R(e_k)
    T[:, :3, :3] = np.einsum("kji,jl->kil", R_off, prior[:3, :3])  # R(e_k)ᵀ R0
    T[:, :3, 3] = prior[:3, 3] - theta[:, :3]  # t0 − d_k
    return T


def poses_to_offsets(
    prior: np.ndarray, poses: np.ndarray, half: np.ndarray, rng: np.random.Generator | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Offsets θ (P, 6) of poses (P, 4, 4) and m (P,) int, how many of the two xyz Euler
    representations of each rotation lie in the box ``half`` (6,).

    d = t0 − t, R(e) = R0 Rᵀ; the representations are e = (α, β, γ) with |β| ≤ π/2 and
    (α + π, π − β, γ + π) (angles wrapped to [−π, π)). θ is one inside the box, drawn uniformly by
    ``rng`` when both are (None: the first); the first when neither is (m = 0)."""
    d = prior[:3, 3] - poses[:, :3, 3]  # (P, 3)
    R_e = prior[:3, :3] @ np.transpose(poses[:, :3, :3], (0, 2, 1))  # R0 Rᵀ = R(e)
    with warnings.catch_warnings():  # at β = ±π/2 scipy sets γ = 0 and says so: one of many
        warnings.simplefilter("ignore", UserWarning)
        e1 = Rotation.from_matrix(R_e).as_euler("xyz")  # (P, 3), |β| ≤ π/2
    e2 = _wrap(np.stack([e1[:, 0] + np.pi, np.pi - e1[:, 1], e1[:, 2] + np.pi], axis=1))
    tol = half * (1.0 + 1e-9)
    in1 = np.all(np.abs(np.concatenate([d, e1], axis=1)) <= tol, axis=1)
    in2 = np.all(np.abs(np.concatenate([d, e2], axis=1)) <= tol, axis=1)
    pick2 = ~in1 & in2
    if rng is not None:
        pick2 |= in1 & in2 & (rng.uniform(size=len(poses)) < 0.5)
    e = np.where(pick2[:, None], e2, e1)
    return np.concatenate([d, e], axis=1), in1.astype(int) + in2.astype(int)


def _wrap(angles: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to [−π, π)."""
    return (angles + np.pi) % (2.0 * np.pi) - np.pi


def principal_flips(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mode jumps of a mesh from surface samples (M, 3) (object frame, m): its centroid
    c (3,) and F (9, 3, 3), the rotations of 180°, +90° and −90° about each principal axis (the
    eigenvectors of the samples' covariance)."""
    centre = points.mean(axis=0)
    _, axes = np.linalg.eigh(np.cov((points - centre).T))  # columns: principal axes
    vecs = [axes[:, i] * angle for i in range(3) for angle in (np.pi, 0.5 * np.pi, -0.5 * np.pi)]
    return centre, Rotation.from_rotvec(np.array(vecs)).as_matrix()


def flip_poses(poses: np.ndarray, centre: np.ndarray, flips: np.ndarray) -> np.ndarray:
    """Poses (P, 4, 4) turned by object-frame rotations ``flips`` (P, 3, 3) about the object
    point ``centre`` (3,): R' = R F, t' = t + R c − R F c (c stays where it was)."""
    out = poses.copy()
    R = poses[:, :3, :3]
    RF = R @ flips  # (P, 3, 3)
    out[:, :3, :3] = RF
    out[:, :3, 3] = poses[:, :3, 3] + R @ centre - RF @ centre  # t + R c − R F c
    return out


class MoveKernel:
    """Delayed-acceptance MH sweeps of θ (module docstring).

    Args:
        prior: T0 (4, 4). half: the box's half widths (6,) (m, rad).
        flips: ``(centre (3,), F (J, 3, 3))`` of :func:`principal_flips`, or None (no jumps).
        p_jump: probability that a hypothesis's proposal is a mode jump.
        screen: touches (the newest) scored in stage 1.
    """

    def __init__(self, prior, half, flips=None, p_jump: float = 0.2, screen: int = 1) -> None:
        self.prior, self.half = prior, half
        self.flips, self.p_jump, self.screen = flips, float(p_jump), int(screen)
        self.torus = bool(np.all(half[3:] >= np.pi))  # the rotation box is the whole torus
        self.scored = 0  # hypothesis-touch likelihood evaluations (cost diagnostic)

    def sweep(self, theta, ll, coef, step, score: ScoreFn, rng, jumps_only=False, moved=None):
        """One sweep: returns θ (K, 6), the cache ll (K, n) and the accepted mask (K,).

        Args:
            theta: (K, 6) offsets. ll: (K, n) per-touch log-likelihoods of theta's poses.
            coef: (n,) the target's exponent per touch (1, the newest φ). step: (6,) RW std.
            score: the per-touch likelihood (:data:`ScoreFn`). rng: the generator.
            jumps_only: every proposal a mode jump (p_jump = 1 for this sweep).
            moved: propose for this many hypotheses only, drawn uniformly without replacement
                (None: all); the others stay (a kernel chosen independently of θ: exact).
        """
        K, n = ll.shape
        prop = theta + rng.standard_normal((K, 6)) * step  # random walk
        if self.torus:
            prop[:, 3:] = _wrap(prop[:, 3:])
        log_q = np.zeros(K)  # log of the proposal's correction (jumps only)
        if self.flips is not None and self.p_jump > 0.0:
            jump = rng.uniform(size=K) < (1.0 if jumps_only else self.p_jump)
            if jump.any():
                prop[jump], log_q[jump] = self._jump(theta[jump], rng)
        inside = np.all(np.abs(prop) <= self.half * (1.0 + 1e-9), axis=1) & np.isfinite(log_q)
        return self._finish(theta, prop, inside, ll, coef, log_q, score, rng, moved)

    def _finish(self, theta, prop, inside, ll, coef, log_q, score, rng, moved):
        """The sweep's acceptance of the proposals ``inside`` the support: the ``moved`` subset,
        then :meth:`_accept`; returns the states, the cache and the accepted mask."""
        K, n = ll.shape
        if moved is not None and moved < K:
            active = np.zeros(K, dtype=bool)
            active[rng.choice(K, size=moved, replace=False)] = True
            inside &= active
        accept = np.zeros(K, dtype=bool)
        new_ll = ll.copy()
        if n == 0 or not inside.any():
            accept = inside
        else:
            accept, new_ll = self._accept(prop, inside, ll, coef, log_q, score, rng)
        theta = np.where(accept[:, None], prop, theta)
        ll = np.where(accept[:, None], new_ll, ll)
        return theta, ll, accept

    def _accept(self, prop, inside, ll, coef, log_q, score, rng):
        """Two-stage acceptance of the proposals ``inside`` the box (module docstring)."""
        K, n = ll.shape
        m = min(self.screen, n)
        first, rest = np.arange(n - m, n), np.arange(n - m)
        new_ll = ll.copy()
        idx = np.flatnonzero(inside)
        poses = self._poses(prop[idx])
        new_ll[idx[:, None], first] = score(poses, first)
        self.scored += len(idx) * m
        r1 = (new_ll[idx][:, first] - ll[idx][:, first]) @ coef[first] + log_q[idx]  # log r₁
        ok = np.log(rng.uniform(size=len(idx))) < r1  # stage 1
        idx, poses = idx[ok], poses[ok]
        if rest.size and idx.size:
            new_ll[idx[:, None], rest] = score(poses, rest)
            self.scored += len(idx) * rest.size
            r2 = (new_ll[idx][:, rest] - ll[idx][:, rest]) @ coef[rest]  # log r / r₁
            idx = idx[np.log(rng.uniform(size=len(idx))) < r2]  # stage 2
        accept = np.zeros(K, dtype=bool)
        accept[idx] = True
        return accept, new_ll

    def _poses(self, prop: np.ndarray) -> np.ndarray:
        """(P, 4, 4) the poses of proposed states (P, 6): :func:`offsets_to_poses`."""
        return offsets_to_poses(self.prior, prop)

    def _jump(self, theta, rng):
        """Mode-jump proposals θ' (P, 6) of θ (P, 6) and log[|cos β| m(R') / (|cos β'| m(R))]
        (−inf where θ' has no representation in the box)."""
        centre, F = self.flips
        poses = offsets_to_poses(self.prior, theta)
        moved = flip_poses(poses, centre, F[rng.integers(len(F), size=len(theta))])
        prop, m_new = poses_to_offsets(self.prior, moved, self.half, rng)
        _, m_old = poses_to_offsets(self.prior, poses, self.half)
        return prop, log_offset_jacobian(theta, prop, m_new, m_old)


def log_offset_jacobian(
    theta: np.ndarray, prop: np.ndarray, m_new: np.ndarray, m_old: np.ndarray
) -> np.ndarray:
    """(P,) log[|cos β| m(R') / (|cos β'| m(R))] of a Haar-preserving move θ (P, 6) -> θ'
    (P, 6) whose rotations have m_old and m_new (P,) Euler representations in the box (module
    docstring): −inf where θ' has none, ±inf at β or β' = ±90° exactly (callers drop those)."""
    with np.errstate(divide="ignore"):
        return (
            np.log(np.abs(np.cos(theta[:, 4])))  # |cos β|
            - np.log(np.abs(np.cos(prop[:, 4])))  # / |cos β'|
            + np.log(m_new)  # · m(R')
            - np.log(np.maximum(m_old, 1))  # / m(R)
        )
