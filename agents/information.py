"""Expected information of a touch about the pose: I(Z; K) over hit/miss outcomes along the ray.

For candidate ray a and pose hypotheses T_k with weights w_k, the touch's outcome Z is a miss, or a
contact at travel τ along the ray. Hypothesis k predicts a miss, or τ ~ N(τ_k(a), σ²) (σ the
contact noise along the ray). The planner scores

    I(Z; K) = H(Z) − Σ_k w_k H(Z | k)                       (mutual information, nats)

with Z discretized: one miss outcome plus travel bins of width Δ. H(Z) is the entropy of the
mixture Σ_k w_k p(z | k); H(Z | k) is 0 for a predicted miss and the entropy of the discretized
Gaussian for a hit. Rays every hypothesis agrees on score ~0; rays on which hypotheses disagree
(some hit, some miss, or hit at travels far apart compared with σ) score up to ln(#outcomes).
This is the "next best touch" of Hebert et al. (2013) and Javdani et al. (2013), on the travel
histogram of a hypothesis set.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr


def _entropy(p: np.ndarray, axis: int = -1) -> np.ndarray:
    """−Σ p ln p along ``axis`` (0 ln 0 = 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return -np.sum(np.where(p > 0.0, p * np.log(p), 0.0), axis=axis)


_LEVELS = 32  # sub-bin positions of a prediction in the stencil table


def _stencil(sigma: float, delta: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Bin masses (L, J) of N(τ, σ²) for τ at L sub-bin positions, their entropies (L,), and the
    stencil half width (bins); a prediction's mass beyond ±3σ is dropped and the rest rescaled."""
    half = int(np.ceil(3.0 * sigma / delta))
    offsets = np.arange(-half, half + 1)  # (J,) bins relative to the prediction's own bin
    frac = (np.arange(_LEVELS) + 0.5) / _LEVELS  # (L,) τ's position inside its bin, in bins
    lower = (offsets[None, :] - frac[:, None]) * delta  # (L, J) bin lower edge − τ, m
    mass = ndtr((lower + delta) / sigma) - ndtr(lower / sigma)  # P(bin | τ) for N(τ, σ²)
    mass /= mass.sum(axis=1, keepdims=True)
    return mass, _entropy(mass), half


def touch_information(
    travel: np.ndarray, weights: np.ndarray, sigma: float, bin_width: float | None = None
) -> np.ndarray:
    """I(Z; K) (C,) in nats of C candidate rays.

    Args:
        travel: (K, C) predicted travel (m) of hypothesis k on ray c; NaN = predicted miss.
        weights: (K,) hypothesis weights (normalized here).
        sigma: std (m) of the measured travel about the prediction (> 0).
        bin_width: Δ (m) of the travel bins; default σ.

    Returns:
        (C,) mutual information between the outcome and the hypothesis index, >= 0. A
        prediction's bin masses come from a table over 32 positions inside its bin (error
        <= Δ/64 in τ).
    """
    travel = np.asarray(travel, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    if travel.ndim != 2 or w.shape != (travel.shape[0],):
        raise ValueError(f"travel (K, C) and weights (K,) expected, got {travel.shape}, {w.shape}")
    if not (np.isfinite(sigma) and sigma > 0.0):
        raise ValueError(f"sigma must be a positive length in m, got {sigma!r}")
    w = w / w.sum()
    K, C = travel.shape
    delta = float(sigma if bin_width is None else bin_width)
    hit = np.isfinite(travel)
    p_miss = w @ ~hit  # (C,) Σ_k w_k [miss]
    if not hit.any():
        return np.zeros(C)  # every hypothesis predicts a miss: one outcome
    mass, h_level, half = _stencil(float(sigma), delta)
    pos = (travel[hit] - np.min(travel[hit])) / delta  # (H,) in bins from the nearest
    own = np.floor(pos).astype(np.int64)  # each hit's own bin
    level = np.minimum(((pos - own) * _LEVELS).astype(np.int64), _LEVELS - 1)
    wk = np.broadcast_to(w[:, None], (K, C))[hit]  # (H,) weight of each hit
    col = np.broadcast_to(np.arange(C)[None, :], (K, C))[hit]  # (H,) its candidate
    cond = np.bincount(col, wk * h_level[level], minlength=C)  # Σ_k w_k H(Z | k) (misses: 0)
    n_bins = int(own.max()) + 2 * half + 1
    flat = (col * n_bins + own)[:, None] + np.arange(2 * half + 1)  # (H, J) flat (c, bin)
    mixture = np.bincount(
        flat.ravel(), (wk[:, None] * mass[level]).ravel(), minlength=C * n_bins
    ).reshape(C, n_bins)  # Σ_k w_k p(bin | k)
    h_z = _entropy(mixture) + _entropy(p_miss[:, None])  # H(Z): bins + the miss outcome
    return np.maximum(h_z - cond, 0.0)  # I = H(Z) − Σ_k w_k H(Z | k)
