"""Adaptive tempering of a new touch: how far to raise its likelihood in one step.

A touch that the hypotheses disagree on (the first contacts of a wide prior) would leave a few
hypotheses with all the weight if applied at once. Tempering applies it as L^φ with
0 = φ₀ < φ₁ < … < 1, resampling and moving the hypotheses between steps (a sequential Monte
Carlo sampler, Del Moral, Doucet & Jasra 2006); each φ_{s+1} is the largest one whose conditional
effective sample size (Zhou, Johansen & Aston 2016)

    CESS = K (Σ_k w_k G_k)² / Σ_k w_k G_k²,   G_k = L_k^(φ_{s+1} − φ_s)

stays at or above a target share of K.
"""

from __future__ import annotations

import numpy as np


def conditional_ess(weights: np.ndarray, log_g: np.ndarray) -> float:
    """CESS of normalized ``weights`` (K,) under incremental log-weights ``log_g`` (K,)."""
    g = np.exp(log_g - np.max(log_g))  # G_k up to a common factor (cancels)
    num = np.sum(weights * g) ** 2  # (Σ w G)²
    return float(len(weights) * num / np.sum(weights * g**2))  # K (Σ w G)² / Σ w G²


def next_temperature(
    weights: np.ndarray, log_lik: np.ndarray, phi: float, target: float, iters: int = 30
) -> float:
    """The largest φ' in (φ, 1] with CESS(w, (φ' − φ) log L) >= ``target`` · K, by bisection.

    Args:
        weights: (K,) normalized weights. log_lik: (K,) log L_k of the touch (finite).
        phi: the current temperature in [0, 1). target: share of K in (0, 1].
    """
    if not (0.0 <= phi < 1.0):
        raise ValueError(f"phi must be in [0, 1), got {phi!r}")
    if not (0.0 < target <= 1.0):
        raise ValueError(f"target must be in (0, 1], got {target!r}")
    K = len(weights)
    if conditional_ess(weights, (1.0 - phi) * log_lik) >= target * K:
        return 1.0
    lo, hi = phi, 1.0  # CESS(lo) >= target > CESS(hi)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if conditional_ess(weights, (mid - phi) * log_lik) >= target * K:
            lo = mid
        else:
            hi = mid
    return max(lo, phi + 1e-6)  # always progress
