"""Closed-form divergences D(p ‖ q) between multivariate Gaussians (paper Table I, corrected).

Every function is ``f(mu_p, cov_p, mu_q, cov_q)`` with means (..., d) and covariances (..., d, d)
that broadcast over their leading batch dimensions, and returns D(p ‖ q) with the broadcast batch
shape. For the planner p is a lookahead posterior and q the current belief, e.g. ``mu_p`` (C, 4),
``cov_p`` (C, 4, 4) against ``mu_q`` (4,), ``cov_q`` (4, 4); q is factorized once.

Numerics: Cholesky factors, log-determinants as 2 Σ log diag L, solves with the factors instead of
inverses, symmetric eigenvalues for the Wasserstein matrix square root. Covariances must be
symmetric positive definite; anything else raises ``ValueError``. Quaternion means: q and -q are one
rotation, so align signs (``mu_p @ mu_q > 0``) before calling.

Δ = μp - μq, d the dimension (4 for the TIQF quaternion).
"""

from __future__ import annotations

import numpy as np

_SYM_RTOL = 1e-8  # relative asymmetry tolerated in a covariance


def _check_pair(mu, cov, name: str) -> tuple[np.ndarray, np.ndarray]:
    mu = np.asarray(mu, dtype=np.float64)
    cov = np.asarray(cov, dtype=np.float64)
    if mu.ndim < 1 or cov.ndim < 2 or cov.shape[-2:] != (mu.shape[-1],) * 2:
        raise ValueError(
            f"mu_{name} must be (..., d) and cov_{name} (..., d, d); got shapes {mu.shape} and "
            f"{cov.shape}"
        )
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(cov))):
        raise ValueError(f"mu_{name} and cov_{name} must be finite")
    asym = np.abs(cov - np.swapaxes(cov, -1, -2)).max(initial=0.0)
    if asym > _SYM_RTOL * max(np.abs(cov).max(initial=0.0), 1e-300):
        raise ValueError(f"cov_{name} must be symmetric, got max |Σ - Σᵀ| = {asym:.3g}")
    return mu, cov


def _prepare(mu_p, cov_p, mu_q, cov_q):
    """Validated (mu_p, cov_p, mu_q, cov_q, Δ) with a common dimension d."""
    mu_p, cov_p = _check_pair(mu_p, cov_p, "p")
    mu_q, cov_q = _check_pair(mu_q, cov_q, "q")
    if mu_p.shape[-1] != mu_q.shape[-1]:
        raise ValueError(
            f"p and q must have one dimension, got {mu_p.shape[-1]} and {mu_q.shape[-1]}"
        )
    return mu_p, cov_p, mu_q, cov_q, mu_p - mu_q


def _cholesky(cov: np.ndarray, name: str) -> np.ndarray:
    """Lower Cholesky factor L (..., d, d) with L Lᵀ = cov; ValueError if cov is not PD."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        low = np.linalg.eigvalsh(cov).min()
        raise ValueError(
            f"{name} must be positive definite, got smallest eigenvalue {low:.3g}"
        ) from None


def _logdet(L: np.ndarray) -> np.ndarray:
    """ln|Σ| = 2 Σ ln diag(L) for Cholesky factors (..., d, d)."""
    return 2.0 * np.sum(np.log(np.diagonal(L, axis1=-2, axis2=-1)), axis=-1)


def _tri_solver(L: np.ndarray):
    """b -> L⁻¹ b for Cholesky factors L (..., d, d) and b (..., d, k).

    A factor without batch (the planner's current belief) is solved once against the identity and
    then applied by matmul to every batch element, instead of one LU solve per element.
    """
    if L.ndim == 2 or L.shape[:-2] == (1,) * (L.ndim - 2):
        L_inv = np.linalg.solve(L, np.broadcast_to(np.eye(L.shape[-1]), L.shape))
        return lambda b: L_inv @ b
    return lambda b: np.linalg.solve(L, b)


def _mahalanobis(solve, delta: np.ndarray) -> np.ndarray:
    """Δᵀ Σ⁻¹ Δ = |L⁻¹ Δ|² for Σ = L Lᵀ, ``solve`` = :func:`_tri_solver` (L)."""
    z = solve(delta[..., None])[..., 0]
    return np.sum(z * z, axis=-1)


def kl(mu_p, cov_p, mu_q, cov_q) -> np.ndarray:
    """Kullback-Leibler ½[tr(Σq⁻¹Σp) + ΔᵀΣq⁻¹Δ - d + ln|Σq|/|Σp|] (nats, >= 0)."""
    mu_p, cov_p, mu_q, cov_q, delta = _prepare(mu_p, cov_p, mu_q, cov_q)
    Lp, Lq = _cholesky(cov_p, "cov_p"), _cholesky(cov_q, "cov_q")
    solve_q = _tri_solver(Lq)
    trace = np.sum(solve_q(Lp) ** 2, axis=(-2, -1))  # tr(Σq⁻¹Σp) = ‖Lq⁻¹Lp‖²_F
    d = delta.shape[-1]
    return 0.5 * (trace + _mahalanobis(solve_q, delta) - d + _logdet(Lq) - _logdet(Lp))


def renyi(mu_p, cov_p, mu_q, cov_q, alpha: float = 0.3) -> np.ndarray:
    """Rényi divergence of order α (Gil, Alajaji, Linder 2013) (nats, >= 0).

    (α/2) ΔᵀΣα⁻¹Δ - 1/(2(α-1)) ln(|Σα| / (|Σp|^(1-α) |Σq|^α)), Σα = α Σq + (1-α) Σp (the paper's
    ``(Σα)*`` is Σα⁻¹ in the quadratic term and Σα in the determinant). α = 1 is the KL limit. For
    α > 1 the divergence is +inf wherever Σα is not positive definite.
    """
    if not (np.isfinite(alpha) and alpha > 0.0):
        raise ValueError(f"alpha must be a finite order > 0, got {alpha!r}")
    if alpha == 1.0:
        return kl(mu_p, cov_p, mu_q, cov_q)
    mu_p, cov_p, mu_q, cov_q, delta = _prepare(mu_p, cov_p, mu_q, cov_q)
    Lp, Lq = _cholesky(cov_p, "cov_p"), _cholesky(cov_q, "cov_q")
    cov_a = alpha * cov_q + (1.0 - alpha) * cov_p  # Σα
    if alpha > 1.0:  # Σα can be indefinite: the integral diverges there
        ok = np.linalg.eigvalsh(cov_a).min(axis=-1) > 0.0
        cov_a = np.where(ok[..., None, None], cov_a, np.eye(delta.shape[-1]))
    La = _cholesky(cov_a, "Σα")
    log_ratio = _logdet(La) - (1.0 - alpha) * _logdet(Lp) - alpha * _logdet(Lq)
    out = 0.5 * alpha * _mahalanobis(_tri_solver(La), delta) - log_ratio / (2.0 * (alpha - 1.0))
    return np.where(ok, out, np.inf) if alpha > 1.0 else out


def bhattacharyya(mu_p, cov_p, mu_q, cov_q) -> np.ndarray:
    """Bhattacharyya ⅛ ΔᵀΣ̄⁻¹Δ + ½ ln(|Σ̄| / sqrt(|Σp||Σq|)), Σ̄ = (Σp + Σq)/2 (nats, symmetric)."""
    mu_p, cov_p, mu_q, cov_q, delta = _prepare(mu_p, cov_p, mu_q, cov_q)
    Lp, Lq = _cholesky(cov_p, "cov_p"), _cholesky(cov_q, "cov_q")
    Lm = _cholesky(0.5 * (cov_p + cov_q), "(cov_p + cov_q)/2")
    return 0.125 * _mahalanobis(_tri_solver(Lm), delta) + 0.5 * (
        _logdet(Lm) - 0.5 * (_logdet(Lp) + _logdet(Lq))
    )


def fisher(mu_p, cov_p, mu_q, cov_q) -> np.ndarray:
    """Fisher divergence E_p‖∇ln p - ∇ln q‖² = ‖Σq⁻¹Δ‖² + tr[(Σq⁻¹ - Σp⁻¹) Σp (Σq⁻¹ - Σp⁻¹)].

    The paper's "Fisher information metric" ‖Σq⁻¹Δ‖² + tr(Σq⁻²Σp - 2Σq⁻¹ + Σp⁻¹) in its PSD form
    (never negative), evaluated as ‖Σq⁻¹Δ‖² + ‖Σq⁻¹Lp - Lp⁻ᵀ‖²_F with Σp = Lp Lpᵀ. Units 1/var.
    """
    mu_p, cov_p, mu_q, cov_q, delta = _prepare(mu_p, cov_p, mu_q, cov_q)
    Lp, Lq = _cholesky(cov_p, "cov_p"), _cholesky(cov_q, "cov_q")
    d = delta.shape[-1]
    Lq_inv = _tri_solver(Lq)(np.broadcast_to(np.eye(d), Lq.shape))
    prec_q = np.swapaxes(Lq_inv, -1, -2) @ Lq_inv  # Σq⁻¹ = Lq⁻ᵀ Lq⁻¹
    grad_mean = (prec_q @ delta[..., None])[..., 0]  # Σq⁻¹Δ
    Lp_inv_t = np.swapaxes(np.linalg.solve(Lp, np.broadcast_to(np.eye(d), Lp.shape)), -1, -2)
    resid = prec_q @ Lp - Lp_inv_t  # (Σq⁻¹ - Σp⁻¹) Lp
    return np.sum(grad_mean**2, axis=-1) + np.sum(resid**2, axis=(-2, -1))


def _sqrtm_psd(cov: np.ndarray) -> np.ndarray:
    """Symmetric square root (..., d, d) of PSD matrices by eigendecomposition."""
    w, V = np.linalg.eigh(cov)
    return (V * np.sqrt(np.maximum(w, 0.0))[..., None, :]) @ np.swapaxes(V, -1, -2)


def wasserstein2(mu_p, cov_p, mu_q, cov_q) -> np.ndarray:
    """Squared 2-Wasserstein distance ‖Δ‖² + tr(Σp + Σq - 2 (Σq^½ Σp Σq^½)^½) (symmetric, >= 0)."""
    mu_p, cov_p, mu_q, cov_q, delta = _prepare(mu_p, cov_p, mu_q, cov_q)
    _cholesky(cov_p, "cov_p"), _cholesky(cov_q, "cov_q")  # validate positive definiteness
    root_q = _sqrtm_psd(cov_q)
    cross = np.linalg.eigvalsh(root_q @ cov_p @ root_q)  # eigenvalues of Σq^½ Σp Σq^½
    tr_root = np.sum(np.sqrt(np.maximum(cross, 0.0)), axis=-1)  # tr (·)^½
    traces = np.trace(cov_p, axis1=-2, axis2=-1) + np.trace(cov_q, axis1=-2, axis2=-1)
    return np.maximum(np.sum(delta**2, axis=-1) + traces - 2.0 * tr_root, 0.0)


def expected_information_gain(mu_p, cov_p, mu_q, cov_q) -> np.ndarray:
    """Entropy reduction ½ ln(|Σq| / |Σp|) from prior q to posterior p (nats; the means are unused).

    Not in the paper. Negative if p is broader than q.
    """
    _, cov_p, _, cov_q, _ = _prepare(mu_p, cov_p, mu_q, cov_q)
    return 0.5 * (_logdet(_cholesky(cov_q, "cov_q")) - _logdet(_cholesky(cov_p, "cov_p")))


DIVERGENCES = {
    "kl": kl,
    "renyi": renyi,
    "fisher": fisher,
    "bhattacharyya": bhattacharyya,
    "wasserstein": wasserstein2,
    "eig": expected_information_gain,
}
"""Information-gain criteria by the names the agent uses."""
