"""Expected ADD risk a touch would remove, under the update's own likelihood (not nats).

:func:`agents.update_information.update_information` values every nat alike: a touch that tells
two poses 3 mm apart scores as much as one that tells a mug's handle on the left from one on the
right, and only the second moves the answer across the benchmark's 1 cm. This module scores a
candidate ray a by the error it is expected to remove, over J planning hypotheses T_j with
weights w_j and the ADD between them, capped at ``cap``:

    D_ik = min(ADD(T_i, T_k), cap)                                  (m; cap: None = no cap)
    R(π) = min_i Σ_k π_k D_ik                   (Bayes risk of the best hypothesis as the answer)
    π_k(z) = w_k L(z | T_k) / Σ_k' w_k' L(z | T_k')                  (the update's posterior)
    ΔR(a) = R(w) − Σ_j w_j R(π(z_j))                                 (m, the expected reduction)

with z_j the noise-free touch T_j predicts on a
(:func:`agents.update_information.predicted_touches`), scored by every T_k with the same
likelihood L as :mod:`agents.update_information`. The cap makes every error from ``cap`` on
count the same: a flipped wrench (2 cm off) as much as a mug whose handle is on the other side
(6 cm off); without it the planner works on the large errors first.
R is concave (a minimum of linear functions), so were the z_j drawn from the predictive
distribution, ΔR would be ≥ 0 (Jensen); with the noise-free predicted touches it is an
approximation and can fall below 0.
"""

from __future__ import annotations

import numpy as np
from scipy.special import softmax

from agents.distance_grid import DistanceGrid
from agents.geometry import RayCaster
from agents.touch_model import SensorModel, Surface
from agents.update_information import log_weights, predicted_log_likelihood


def add_matrix(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """ADD (J, J) in m between every two of the poses (J, 4, 4): the mean distance of the
    object-frame ``points`` (P, 3) moved by each."""
    moved = np.einsum("kij,pj->kpi", poses[:, :3, :3], points) + poses[:, None, :3, 3]  # (J, P, 3)
    return np.linalg.norm(moved[:, None] - moved[None], axis=3).mean(axis=2)


def bayes_risk(distance: np.ndarray, posterior: np.ndarray) -> np.ndarray:
    """R(π) = min_i Σ_k π_k D_ik of posteriors ``posterior`` (K, ...) over the K hypotheses
    (axis 0, each summing to 1) with the distances ``distance`` (K, K): shape (...)."""
    expected = np.tensordot(distance, posterior, axes=(1, 0))  # (K, ...) Σ_k D_ik π_k
    return expected.min(axis=0)


def update_risk(
    caster: RayCaster,
    surface: Surface,
    sensor: SensorModel,
    rays: np.ndarray,
    poses: np.ndarray,
    weights: np.ndarray,
    points: np.ndarray,
    cap: float | None = None,
    grid: DistanceGrid | None = None,
) -> np.ndarray:
    """ΔR (C,) in m of C candidate rays (C, 6) over J planning poses (J, 4, 4) with weights
    (J,) (normalized here): the module docstring's expected reduction of the Bayes risk, the
    ADD over the object-frame ``points`` (P, 3) capped at ``cap`` (m, None: not capped);
    ``grid``: the surface distances from :class:`agents.distance_grid.DistanceGrid` (as
    :func:`agents.update_information.update_information`)."""
    if cap is not None and not (np.isfinite(cap) and cap > 0.0):
        raise ValueError(f"cap={cap!r}: expected a positive distance in m or None")
    log_w = log_weights(weights, len(poses))
    distance = add_matrix(poses, np.asarray(points, float))  # (J, J)
    if cap is not None:
        distance = np.minimum(distance, cap)  # D_ik = min(ADD, cap)
    w = np.exp(log_w)
    now = bayes_risk(distance, w)  # R(w)
    ll = predicted_log_likelihood(caster, surface, sensor, rays, poses, grid=grid)  # (K, J, C)
    posterior = softmax(log_w[:, None, None] + ll, axis=0)  # π_k(z_jc)
    after = bayes_risk(distance, posterior)  # (J, C) R(π(z_jc))
    return now - w @ after  # R(w) − Σ_j w_j R(π(z_j))
