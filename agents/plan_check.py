"""``mi``'s second look at its best candidates (``plan_check``): re-scored with the update's own
likelihood, by information (:mod:`agents.update_information`, the default) or by the ADD risk
a touch would remove (:mod:`agents.update_risk`, ``plan_check_score="risk"``).

Both score the touch each of J hypotheses drawn by weight (``plan_check_hypotheses``) predicts
on the ``plan_check`` best candidates by I(Z; K), every predicted touch scored by every one of
the J hypotheses; the others get −inf, so ``mi`` takes the first maximum among them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from agents.distance_grid import distance_grid
from agents.plan_modes import MODE_POINTS_STRIDE, mode_score
from agents.resampling import systematic
from agents.update_information import update_information
from agents.update_risk import update_risk


def checked_scores(
    agent, rays: np.ndarray, scores: np.ndarray, modes: Callable[[np.ndarray], np.ndarray | None]
) -> np.ndarray:
    """(C,) scores: the best ``plan_check`` of ``scores`` (C,) by I(Z; K) re-scored (module
    docstring), −inf for the others.

    Args:
        agent: the :class:`agents.belief_agent.BeliefAgent` deciding (its belief, caster,
            sensor, config and generator are read; the generator draws the J hypotheses).
        rays: (C, 6) candidate rays; scores: (C,) their I(Z; K), −inf outside the pool.
        modes: planning poses (J, 4, 4) -> their mode labels (J,), or None when ``plan_within``
            is 1 (:func:`agents.plan_modes.plan_modes`); used by the information score only.
    """
    b, cfg = agent.belief, agent.config
    J = cfg.plan_check_hypotheses
    finite = np.flatnonzero(np.isfinite(scores))
    top = finite[np.argsort(-scores[finite], kind="stable")[: cfg.plan_check]]
    pick = systematic(b.weights, J, agent.rng)
    poses, w = b.poses[pick], np.full(J, 1.0 / J)
    out = np.full(len(scores), -np.inf)
    if cfg.plan_check_score == "risk":  # no normals: the grid's distances, always
        points = b.surface.points[::MODE_POINTS_STRIDE]
        args = (agent.caster, b.surface, agent.sensor, rays[top], poses, w, points)
        out[top] = update_risk(*args, cap=cfg.plan_risk_cap, grid=distance_grid(b.surface))  # m
        return out
    normals = cfg.plan_check_normals
    grid = None if normals else distance_grid(b.surface)  # built once per process

    def information(i: np.ndarray) -> np.ndarray:  # I_L over the poses i
        args = (agent.caster, b.surface, agent.sensor, rays[top], poses[i], w[i])
        return update_information(*args, normals=normals, grid=grid)

    full = information(np.arange(J))
    out[top] = mode_score(full, modes(poses), w, information, cfg.plan_within)
    return out
