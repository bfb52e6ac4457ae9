"""Information about the pose's mode, apart from the refinement within a mode.

I(Z; K) (:mod:`agents.information`) counts every nat about the hypothesis index alike: a touch that
tells two hypotheses 3 mm apart from each other scores as much as one that tells a mug's handle
on the left from one on the right. Only the second moves the answer across 1 cm. With the
planning hypotheses grouped into modes C = c(K) (poses within ``radius`` of a mode's first pose,
by ADD), the chain rule splits the information:

    I(Z; K) = I(Z; C) + I(Z; K | C),    I(Z; K | C) = Σ_c w_c I_c(Z; K)

with I_c the information over mode c's hypotheses alone (weights w_k / w_c) and w_c = Σ_{k∈c}
w_k: what the touch tells *between* modes, and what it tells *within* them. The planner scores

    S(a) = I(Z; C) + β I(Z; K | C) = I(Z; K) − (1 − β) Σ_c w_c I_c(Z; K)

(β = ``plan_within``): β = 1 is I(Z; K); β < 1 discounts refinement while modes compete; with a
single mode S = β I(Z; K), the same choice as I(Z; K). The same split holds for the update's own
information I_L (:mod:`agents.update_information`, the Monte Carlo sum over the predicted touches
of each mode's hypotheses), so ``plan_check`` applies it too.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

MODE_POINTS_STRIDE = 25
"""Every 25th of the belief's surface samples (5000 by default): the points of the ADD between
planning hypotheses (the modes here, the risk of :mod:`agents.update_risk`)."""


def plan_modes(poses: np.ndarray, points: np.ndarray, radius: float) -> np.ndarray:
    """(K,) mode labels 0, 1, ... of poses (K, 4, 4): leader clustering in index order, each
    unlabelled pose starting a mode that takes every unlabelled pose within ``radius`` (m) of it
    by ADD over the object-frame ``points`` (P, 3) (mean distance of the moved points)."""
    if not (np.isfinite(radius) and radius > 0.0):
        raise ValueError(f"radius={radius!r}: expected a positive distance in m")
    moved = np.einsum("kij,pj->kpi", poses[:, :3, :3], points) + poses[:, None, :3, 3]  # (K, P, 3)
    label = np.full(len(poses), -1)
    mode = 0
    for k in range(len(poses)):
        if label[k] >= 0:
            continue
        free = np.flatnonzero(label < 0)  # k among them
        add = np.linalg.norm(moved[free] - moved[k][None], axis=2).mean(axis=1)
        label[free[add < radius]] = mode
        mode += 1
    return label


def within_modes(
    labels: np.ndarray, weights: np.ndarray, information: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray | float:
    """I(Z; K | C) = Σ_c w_c I_c (module docstring): ``information(index)`` returns I_c (C,) of
    the hypotheses ``index`` (their weights renormalized by the callee); a mode of one
    hypothesis tells nothing within itself and is skipped (0.0 when every mode is one)."""
    w = np.asarray(weights, float) / np.sum(weights)
    out: np.ndarray | float = 0.0
    for mode in np.unique(labels):
        index = np.flatnonzero(labels == mode)
        if index.size > 1:
            out = out + w[index].sum() * information(index)
    return out


def mode_score(
    full: np.ndarray, labels: np.ndarray, weights, information, within: float
) -> np.ndarray:
    """S = I(Z; K) − (1 − β) I(Z; K | C) (C,) from the full information ``full`` (C,), the
    modes ``labels`` (K,), the weights (K,) and the per-mode ``information`` of
    :func:`within_modes`; β = ``within`` in [0, 1] (1: ``full`` itself, nothing computed)."""
    if within == 1.0:
        return full
    return full - (1.0 - within) * within_modes(labels, weights, information)
