"""TIQF: translation-invariant quaternion filter for point-cloud registration (paper §II-A).

Model ``s_i = R o_i + t`` (paper eq. 1): world measurements s_i, object-frame model points o_i. The
rotation quaternion x is estimated by a Kalman filter on the pseudo-measurement ``H_ji x = 0``
(eq. 7-8, corrected H in :mod:`tiqf.measurement`), the translation in closed form (eq. 14), and the
correspondences are recomputed ICP-style (nearest model point under the current estimate).

Choices made here, and why (docs/math.md §2.4-§2.7):

* **Pairs.** Centroid-referenced pairs ``s_i - s̄``, ``o_i - ō``, each point once. Minimizing
  Σ|s_i - R o_i - t|² over t leaves exactly Σ|(s_i - s̄) - R(o_i - ō)|², so these pairs carry the
  exact profile likelihood of R with per-axis variance σ² (all-pairs would count each point N - 1
  times and make Σ overconfident by ~N/2). ρ keeps the convention of docs/math.md §2.4
  (ρ/4 = var(s_j - s_i) = 2σ², see :func:`rho_from_noise`), so the pair variance used is ρ/8,
  plus E[d²]/3 ≈ 0.47 h² for the distance d from a surface point to the nearest of the model
  samples (median spacing h).
* **No double counting.** Every correspondence iteration, and every ``update``, restarts the Kalman
  update from the prior covariance Σ0 = σ0·I (centred at the latest estimate: with σ0 = 1e4 the
  prior mean has no weight) and fuses the N pairs once, as one stacked measurement, in information
  form (a 4x4 solve instead of the equivalent 4N x 4N gain of eq. 9-11).
* **Norm.** H is skew-symmetric, so nothing measures ‖x‖ and the z = 0 pseudo-measurement shrinks
  x (‖x‖ ~ 1e-6 after a stacked update); the paper's Σ/‖x‖² (eq. 13) then explodes. The mean is
  normalized (eq. 13); the covariance is kept in the tangent space of the unit sphere at x̄ (the
  information restricted to the tangent space, then inverted) plus a nominal radial variance, the
  mean tangent variance. So Σ̄ stays finite, symmetric and positive definite, equals Σ0 before any
  measurement and stays bounded over 10⁴ updates (tested). The component of Σh along x̄ is
  projected out: Hx̄ ⟂ x̄ for a skew H, so it carries no information.
* **Choukroun noise** (eq. 12) is evaluated at the belief of the previous iteration, so Σh and Σ̄
  converge with the pose (a fresh Σ0 = 1e4·I inflates Σh ~3e4-fold; two or three iterations later
  it is within 1 % of ρ/8). Iterations stop once no point moves by more than ``tolerance`` and the
  radial variance changed by < 1 %.
* **Restarts.** Plain nearest-neighbour ICP from ±30°/±50 mm stops in a local minimum in ~10 % of
  trials with 30 bunny points. When the RMS residual exceeds ``restart_trigger`` times the expected
  one, sqrt(ρ/8 + 1.4 h²), and N >= ``restart_min_points``, hypotheses rotated by ``restart_deg``
  about ±x, ±y, ±z (about the data centroid) from the estimate and from the prior run vectorized
  for ``prune_after`` iterations; the lowest-residual one continues and replaces the estimate if it
  ends with a lower residual. Measured on the bunny (20 000 model samples, 100 trials, ±30°/±50 mm),
  median ADI and share under 1 cm, plain -> with restarts: 30 points, 1 mm noise: 3.0 -> 2.3 mm,
  91 -> 100 %; the same in chunks of 5: 2.5 -> 2.0 mm, 85 -> 99 %; 5 mm noise, one touch at a time:
  30 points 4.2 -> 3.6 mm, 81 -> 99 %; 15 points 7.7 -> 5.0 mm, 63 -> 89 %. Noise-free, 300 points:
  median rotation error 0.28° (p90 0.5°) either way. Closest points on the local tangent plane
  instead of the nearest sample were tried: more accurate noise-free (0.05°) but ~50 instead of ~30
  iterations and no better at 5 mm, so not kept.
* **Penalty.** An optional ``penalty(poses (K, 4, 4)) -> (K,) m²`` adds evidence the residual
  lacks (the agents use it for what the probe rays showed, see :mod:`agents.consistency`):
  hypotheses are compared (pruning, final choice) by residual + penalty, and restarts also run
  whenever the estimate's penalty is > 0. Without it the filter behaves exactly as above.
* **Pose samples.** Planners that want an expectation over pose uncertainty draw poses from the
  public belief (:attr:`TIQF.mean`, :attr:`TIQF.cov`, :attr:`TIQF.pose`, :attr:`TIQF.points`),
  e.g. :func:`agents.planner.sample_poses`; the filter itself never samples.

Limitation: like any ICP covariance (Censi 2007) Σ̄ ignores the correspondence error of sliding
nearest neighbours and is overconfident: E[δᵀΣ⁻¹δ] is ~12 instead of 3 at 5 mm noise (~50 at 1 mm).
Every divergence between a lookahead posterior and the current belief is unchanged when ρ is scaled.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from tiqf import quaternion
from tiqf.measurement import (
    embed_covariance,
    fast_multiply,
    fast_rotation_matrices,
    inv3,
    pseudo_measurement,
    skew,
    sym3_inv,
    tangent_basis,
    tangent_noise,
)
from tiqf.validation import check_finite_result, check_plausible, check_points, point_range

_E0 = np.array([[1.0], [0.0], [0.0], [0.0]])  # identity quaternion (column)
# Rows 1-3 of the body-frame H (eq. 7): [s_ji - o_ji | [s_ji + o_ji]×] = [s_ji, o_ji] @ _JAC
_JAC = pseudo_measurement(np.eye(6)[:, :3], np.eye(6)[:, 3:])[:, 1:, :].reshape(6, 12)


def rho_from_noise(noise_std: float) -> float:
    """ρ (m²) of contact points with i.i.d. noise ``noise_std`` (m, std per axis): ρ = 8σ².

    Convention (docs/math.md §2.4): with the unscaled H, ρ/4 is the variance of s_j - s_i = 2σ².
    """
    if not (np.isfinite(noise_std) and noise_std >= 0.0):
        raise ValueError(f"noise_std must be a finite standard deviation >= 0 m, got {noise_std!r}")
    return 8.0 * float(noise_std) ** 2  # ρ/4 = 2σ²


def _restart_rotations(angle_deg: float, count: int) -> np.ndarray:
    """Quaternions (count, 4) about +x, -x, +y, -y, +z, -z: rings of 6 up to ``angle_deg``.

    With ``count`` = 6r the rings are at angle_deg/r, 2 angle_deg/r, ..., angle_deg.
    """
    rings = max(1, -(-count // 6))
    axes = np.tile(np.vstack([np.eye(3), -np.eye(3)])[[0, 3, 1, 4, 2, 5]], (rings, 1))[:count]
    half = 0.5 * np.deg2rad(angle_deg) * (1 + np.arange(count) // 6)[:, None] / rings
    return np.concatenate([np.cos(half), np.sin(half) * axes], axis=1)


class _State(NamedTuple):
    """Beliefs of K hypotheses: x (K, 4), t (K, 3) m, tangent covariance and information (K, 3, 3),
    radial variance (K,), correspondence centroid ō (K, 3) m, mean squared residual (K,) m²."""

    x: np.ndarray
    t: np.ndarray
    cov_t: np.ndarray
    info_t: np.ndarray
    radial: np.ndarray
    o_bar: np.ndarray
    cost: np.ndarray

    def take(self, keep: list[int]) -> _State:
        return _State(*(v[keep] for v in self))


class TIQF:
    """Translation-invariant quaternion filter with ICP-style correspondences (paper §II-A).

    Args:
        model_points: (M, 3) object-frame model points (m), e.g. dense surface samples (the
            accuracy figures above use 20 000 on the bunny). A KD-tree is built once here.
        init_pose: (4, 4) prior T_world_object; its rotation is the prior mean x0, Σ0 = sigma0·I4.
        rho: Choukroun ρ (m², ρ/4 = var(s_j - s_i) = 2σ²). Default :func:`rho_from_noise` of
            ``noise_std``; give at most one of the two.
        sigma0: prior covariance scale (> 0).
        noise_std: contact noise (m, std per axis) that sets ρ when ``rho`` is None (default 0.005).
        max_iterations: correspondence iterations per ICP run (>= 1).
        tolerance: convergence when no measured point moves more than this between iterations (m).
        restarts: restart rotations per base pose (0 disables restarts); restart_deg: their angle.
        prune_after: iterations all restart hypotheses run before only the best continues.
        restart_min_points: fewest points for restarts (sparser fits are ambiguous anyway).
        restart_trigger: restart when the RMS residual exceeds this times the expected one.
        penalty: optional callable, poses (K, 4, 4) -> (K,) m² added to the mean squared
            residual when hypotheses are compared (module docstring); None: residual only.
    """

    def __init__(
        self,
        model_points: np.ndarray,
        init_pose: np.ndarray,
        rho: float | None = None,
        sigma0: float = 1e4,
        *,
        noise_std: float | None = None,
        max_iterations: int = 50,
        tolerance: float = 1e-5,
        restarts: int = 6,
        restart_deg: float = 30.0,
        prune_after: int = 5,
        restart_min_points: int = 6,
        restart_trigger: float = 1.0,
        penalty: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        model = np.asarray(model_points, dtype=np.float64)
        if model.ndim != 2 or model.shape[1] != 3 or len(model) < 3:
            raise ValueError(f"model_points must have shape (M >= 3, 3), got shape {model.shape}")
        if not np.all(np.isfinite(model)):
            raise ValueError("model_points must be finite, got non-finite values")
        if rho is not None and noise_std is not None:
            raise ValueError(f"give rho or noise_std, not both; got rho={rho!r}, {noise_std=!r}")
        rho = rho_from_noise(0.005 if noise_std is None else noise_std) if rho is None else rho
        checks = [
            ("rho", rho, np.isfinite(rho) and rho >= 0.0, "a finite variance scale >= 0 m²"),
            ("sigma0", sigma0, np.isfinite(sigma0) and sigma0 > 0.0, "a finite variance > 0"),
            ("tolerance", tolerance, np.isfinite(tolerance) and tolerance >= 0.0, "finite >= 0 m"),
            ("restart_deg", restart_deg, np.isfinite(restart_deg), "a finite angle in degrees"),
            ("restart_trigger", restart_trigger, np.isfinite(restart_trigger), "finite"),
        ]
        for name, value, low in (
            ("max_iterations", max_iterations, 1),
            ("restarts", restarts, 0),
            ("prune_after", prune_after, 1),
            ("restart_min_points", restart_min_points, 3),
        ):
            ok = isinstance(value, int | np.integer) and value >= low
            checks.append((name, value, ok, f"an integer >= {low}"))
        for name, value, ok, want in checks:
            if not ok:
                raise ValueError(f"{name} must be {want}, got {value!r}")
        self.model_points = model
        self.point_range = point_range(model)  # plausible distance from the estimate (m)
        self._tree = cKDTree(model)
        probe = model[:: max(1, len(model) // 2000)]  # median sample spacing h from <= 2000 points
        spacing = float(np.median(self._tree.query(probe, k=2)[0][:, 1]))
        self.rho, self.sigma0 = float(rho), float(sigma0)
        self.pair_var = self.rho / 8.0 + 0.47 * spacing**2  # σ² + E[d²]/3 per axis (m²)
        self.expected_residual = float(np.sqrt(self.rho / 8.0 + 1.4 * spacing**2))  # RMS (m)
        self.max_iterations, self.tolerance = int(max_iterations), float(tolerance)
        self.prune_after, self.restart_min_points = int(prune_after), int(restart_min_points)
        self.restart_trigger = float(restart_trigger)
        if penalty is not None and not callable(penalty):
            raise ValueError(f"penalty must be callable or None, got {penalty!r}")
        self.penalty = penalty
        self._restarts = _restart_rotations(restart_deg, int(restarts))  # (restarts, 4)
        self.reset(init_pose)

    # ------------------------------------------------------------------ state
    def reset(self, init_pose: np.ndarray) -> None:
        """New episode from the prior (4, 4) T_world_object: drop all points, keep the KD-tree."""
        T = quaternion.check_transform(init_pose, "init_pose")
        self.prior = T.copy()
        self._prior = _State(
            quaternion.from_matrix(T[:3, :3])[None], T[None, :3, 3].copy(),
            self.sigma0 * np.eye(3)[None], np.eye(3)[None] / self.sigma0,  # Σ0 = σ0 I
            np.array([self.sigma0]), np.zeros((1, 3)), np.full(1, np.nan),
        )  # fmt: skip
        self._belief = self._prior
        self._points = np.empty((0, 3))
        self.iterations = 0  # correspondence iterations of the last update (all hypotheses)

    @property
    def pose(self) -> np.ndarray:
        """(4, 4) current estimate T_world_object."""
        T = np.eye(4)
        T[:3, :3] = fast_rotation_matrices(self._belief.x)[0]
        T[:3, 3] = self._belief.t[0]
        return T

    @property
    def mean(self) -> np.ndarray:
        """(4,) rotation quaternion x̄ (w, x, y, z); its sign is continuous over the episode."""
        return self._belief.x[0].copy()

    @property
    def cov(self) -> np.ndarray:
        """(4, 4) covariance Σ̄ of x̄: tangent block plus nominal radial variance (symmetric, PD)."""
        b = self._belief
        return embed_covariance(b.x[0], b.cov_t[0], b.radial[0])

    @property
    def points(self) -> np.ndarray:
        """(N, 3) world measurements so far (m)."""
        return self._points.copy()

    @property
    def residual(self) -> float:
        """RMS distance (m) of the measurements to their correspondences (NaN before any update)."""
        return float(np.sqrt(self._belief.cost[0]))

    # ------------------------------------------------------------------ measurements
    def update(self, points: np.ndarray) -> np.ndarray:
        """Add world points (k, 3) (or one (3,)), re-register all of them; return the 4x4 pose.

        One point carries no rotation information: the rotation stays, only t moves. Two points, or
        collinear ones, leave the rotation about their line where it was; coincident points give no
        rotation information. None of these raise. ValueError for points that are not real, finite
        (k, 3) or lie farther than :attr:`point_range` from the estimate's origin
        (:mod:`tiqf.validation`), or for a non-finite result; the update is transactional: after
        any error the filter is exactly as before (pose, belief, points).
        """
        new = check_points(points, "points")
        check_plausible(new, self._belief.t[0], self.point_range, "points")
        S = np.concatenate([self._points, new])
        try:
            best, iterations = self._register(S)
        except np.linalg.LinAlgError as err:
            raise ValueError(f"update of {len(new)} points failed: {err}; unchanged") from err
        check_finite_result("update", x=best.x, t=best.t, cov=best.cov_t, info=best.info_t)
        self._points, self._belief, self.iterations = S, best, iterations  # commit
        return self.pose

    def lookahead(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One-step posteriors for C hypothetical world points (C, 3); the filter does not change.

        A hypothetical touch p is taken at the current estimate, so its correspondence is known:
        o = T̂⁻¹ p. Adding it to the N known points adds the pair sqrt(N/(N+1)) (p - s̄, o - ō) to
        the stacked measurement (the exact change of Σ|s_i - s̄ - R(o_i - ō)|²). Its innovation
        -H x̄ is exactly zero, so the means do not move and only Σ̄ shrinks. In the tangent basis the
        pair's H is [[0, 0], [0, [h]×]] with h = 2 sqrt(N/(N+1)) (o - ō), and the Kalman update
        (eq. 10-11) is applied in information form, Σ'⁻¹ = Σ̄⁻¹ + Hᵀ Σh⁻¹ H (a PD sum: no innovation
        covariance is inverted), vectorized over C. The radial variance is kept, so it cancels in
        every divergence against :attr:`cov`.

        Returns:
            means (C, 4) (all equal to :attr:`mean`), covs (C, 4, 4).
            ValueError as :meth:`update` for bad points, or for a non-finite covariance.
        """
        b = self._belief
        P = check_points(points, "points")
        check_plausible(P, b.t[0], self.point_range, "points")
        C, N = len(P), len(self._points)
        means = np.repeat(b.x, C, axis=0)
        if N == 0:  # a single point forms no pair: the belief is unchanged
            return means, np.repeat(self.cov[None], C, axis=0)
        o = (P - b.t) @ fast_rotation_matrices(b.x)[0]  # o = R̂ᵀ(p - t̂), (C, 3)
        Hx = skew(2.0 * np.sqrt(N / (N + 1.0)) * (o - b.o_bar))  # tangent block of H, (C, 3, 3)
        W = inv3(tangent_noise(self.pair_var, b.cov_t, b.radial))  # (Bᵀ Σh B)⁻¹ (eq. 12)
        info = b.info_t + np.swapaxes(Hx, 1, 2) @ W @ Hx  # Σ'⁻¹ = Σ̄⁻¹ + Hᵀ Σh⁻¹ H
        covs = embed_covariance(means, sym3_inv(info), np.repeat(b.radial, C))
        check_finite_result("lookahead", covs=covs)
        return means, covs

    # ------------------------------------------------------------------ registration
    def _register(self, S: np.ndarray) -> tuple[_State, int]:
        """ICP of all points S (N, 3) from the belief, with restarts; (best state, iterations)."""
        s_bar = S.mean(axis=0)
        a = S - s_bar  # centroid-referenced world pairs (fixed over iterations)
        best, iterations = self._icp(S, s_bar, a, self._belief)
        if len(self._restarts) and len(S) >= self.restart_min_points:
            score = self._score(best)[0]
            if score > (self.restart_trigger * self.expected_residual) ** 2 or score > best.cost[0]:
                alt, more = self._icp(S, s_bar, a, self._restart_states(s_bar, best))
                iterations += more
                best = alt if self._score(alt)[0] < score else best
        return best, iterations

    def _restart_states(self, s_bar: np.ndarray, best: _State) -> _State:
        """The estimate and the prior, each with its restart rotations about the data centroid."""
        xs, ts = [], []
        for base in (best, self._prior):
            c_obj = fast_rotation_matrices(base.x)[0].T @ (
                s_bar - base.t[0]
            )  # centroid, object frame
            xk = np.concatenate([base.x, fast_multiply(np.repeat(base.x, len(self._restarts), 0),
                                                   self._restarts)])  # fmt: skip
            xs.append(xk)  # R_k = R P_k (body-frame perturbation) ...
            ts.append(s_bar - fast_rotation_matrices(xk) @ c_obj)  # ... with R_k c_obj + t_k = s̄
        K = sum(len(x) for x in xs)
        cur = self._belief
        return _State(
            np.concatenate(xs), np.concatenate(ts), np.repeat(cur.cov_t, K, 0),
            np.repeat(cur.info_t, K, 0), np.repeat(cur.radial, K), np.zeros((K, 3)), np.zeros(K),
        )  # fmt: skip

    def _icp(self, S: np.ndarray, s_bar: np.ndarray, a: np.ndarray, state: _State):
        """Correspondence iterations from K start states; returns (final state, iterations).

        Each iteration: nearest model points under the estimate, one stacked TIQF update from Σ0
        (:meth:`_kalman`), t = s̄ - R ō (eq. 14). With K > 1 all run ``prune_after`` iterations,
        then only the lowest-scoring one (residual + penalty) continues to convergence.
        """
        N = len(S)
        x, t, cov_t, info_t, radial, o_bar, cost = state
        R = fast_rotation_matrices(x)
        query_prev, radial_prev = None, radial
        for iteration in range(1, self.max_iterations + 1):
            query = (S - t[:, None]) @ R  # (K, N, 3) object frame: Rᵀ(s - t)
            dist, idx = self._tree.query(query.reshape(-1, 3))
            cost = np.mean(dist.reshape(len(x), N) ** 2, axis=1)  # mean squared residual (m²)
            idx = idx.reshape(len(x), N)
            if len(x) > 1 and iteration > self.prune_after:
                now = _State(x, t, cov_t, info_t, radial, o_bar, cost)
                keep = [int(np.argmin(self._score(now)))]  # residual + penalty
                x, R, cov_t, radial, query, cost, idx = (
                    v[keep] for v in (x, R, cov_t, radial, query, cost, idx)
                )
            elif len(x) == 1 and query_prev is not None:
                settled = abs(radial_prev[0] - radial[0]) <= 1e-2 * radial[0]
                if settled and np.abs(query - query_prev).max() <= self.tolerance:
                    break
            matched = self.model_points[idx]  # nearest model points (K, N, 3)
            o_bar = matched.mean(axis=1)
            query_prev, radial_prev = query, radial
            x, info_t, cov_t = self._kalman(a @ R, matched - o_bar[:, None], x, cov_t, radial)
            radial = np.trace(cov_t, axis1=1, axis2=2) / 3.0  # nominal radial variance
            R = fast_rotation_matrices(x)
            t = s_bar - (R @ o_bar[:, :, None])[..., 0]  # t = s̄ - R ō (eq. 14)
        final = _State(x, t, cov_t, info_t, radial, o_bar, cost)
        if len(x) > 1:
            final = final.take([int(np.argmin(self._score(final)))])
        return final, iteration

    def _score(self, state: _State) -> np.ndarray:
        """(K,) hypothesis score, m²: mean squared residual plus :attr:`penalty` of the poses."""
        if self.penalty is None:
            return state.cost
        T = np.repeat(np.eye(4)[None], len(state.x), axis=0)
        T[:, :3, :3], T[:, :3, 3] = fast_rotation_matrices(state.x), state.t
        return state.cost + np.asarray(self.penalty(T), dtype=np.float64)

    def _kalman(self, a, b, x, cov_t, radial) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One stacked TIQF update of K hypotheses from Σ0, centred at x̄ = x (K, 4).

        Done in each hypothesis' body frame, where x̄ is the identity e0: the pairs s_ji become
        R̄ᵀ s_ji, Σ0 = σ0·I is unchanged, and the new estimate is x̄ ⊗ y.

        Args:
            a: (K, N, 3) body-frame world pairs R̄ᵀ(s_i - s̄) (m); b: (K, N, 3) pairs o_i - ō (m).
            x, cov_t, radial: belief (K, 4), (K, 3, 3), (K,) at which Σh is evaluated (eq. 12).
        Returns:
            new x̄ (K, 4), tangent information and covariance (K, 3, 3) at the new x̄.
        """
        K, N = b.shape[:2]
        J = (np.concatenate([a, b], axis=-1) @ _JAC).reshape(K, N, 3, 4)  # H rows 1-3 (eq. 7)
        W = inv3(tangent_noise(self.pair_var, cov_t, radial))  # (Bᵀ Σh B)⁻¹ (eq. 12)
        WJ = (W[:, None] @ J).reshape(K, 3 * N, 4)
        info = np.swapaxes(J.reshape(K, 3 * N, 4), 1, 2) @ WJ  # Σ Hᵀ Σh⁻¹ H, row along x̄ dropped
        info += np.eye(4) / self.sigma0  # Σ⁻¹ = Σ0⁻¹ + Σ Hᵀ Σh⁻¹ H (eq. 10-11, information form)
        y = np.linalg.solve(info, np.broadcast_to(_E0 / self.sigma0, (K, 4, 1)))[..., 0]  # eq. 9
        y /= np.linalg.norm(y, axis=-1, keepdims=True)  # x / ‖x‖ (eq. 13); y·e0 > 0 always
        B = tangent_basis(y)  # tangent basis at y, (K, 4, 3)
        info_t = np.swapaxes(B, 1, 2) @ info @ B  # information on the tangent space
        info_t = 0.5 * (info_t + np.swapaxes(info_t, 1, 2))
        return fast_multiply(x, y), info_t, inv3(info_t)  # x̄ ⊗ y; tangent block of Σ̄
