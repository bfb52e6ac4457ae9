"""A new mode added to a :class:`agents.belief.PoseBelief`: its best mode's hypotheses copied onto
it, weighted as importance samples, and resampled with the originals.

The hypotheses x of the belief's best mode (:meth:`agents.belief.PoseBelief.mode_mean`'s, mean
T̂) are copied onto the new mode by a map that preserves the prior's base measure, so each copy
x' is an importance sample of the posterior near the mode with weight w' = w · π(x') / π(x)
times the map's Jacobian:

* the box of offsets: x' = g x with g = mode · T̂⁻¹ (rigid: it preserves the Haar and Lebesgue
  measures); the Jacobian of the Euler offsets is |cos β| m(R') / (|cos β'| m(R)) (as the mode
  jumps of :mod:`agents.belief_moves`); copies outside the box get none;
* the table (:mod:`agents.table_moves`): the planar states q = (i, x, y, ψ) shifted,
  i' = i_mode, (x, y, ψ)' = (x, y, ψ) + (x, y, ψ)_mode − (x, y, ψ)_T̂ (ψ wrapped; a translation
  of the square × circle, Jacobian 1), with the prior's ratio p_{i'} / p_i; copies off the
  square get none.

Originals and copies are then resampled together (systematic).
"""

from __future__ import annotations

import numpy as np

from agents.belief_moves import _wrap, log_offset_jacobian, offsets_to_poses, poses_to_offsets
from agents.resampling import normalize_log_weights, systematic


def transplant(belief, mode: np.ndarray, rng: np.random.Generator) -> int:
    """Add a mode at the pose ``mode`` (4, 4) to ``belief`` (module docstring) and resample
    back to K; returns how many hypotheses the new mode keeps."""
    ref = belief.mode_mean()
    near = np.flatnonzero(belief._near(ref))
    if belief.table is None:
        prop, poses, log_jac = _box_copies(belief, near, mode @ np.linalg.inv(ref), rng)
    else:
        prop, poses, log_jac = _table_copies(belief, near, ref, mode)
    keep = np.isfinite(log_jac)
    if not keep.any():
        return 0
    near, prop, poses, log_jac = near[keep], prop[keep], poses[keep], log_jac[keep]
    ll = belief._score(poses, np.arange(len(belief.rays)))  # (P, n)
    log_w = belief.log_w[near] + ll.sum(axis=1) - belief.ll[near].sum(axis=1) + log_jac
    all_ll = np.vstack([belief.ll, ll])
    w = np.exp(normalize_log_weights(np.concatenate([belief.log_w, log_w])))
    index = systematic(w, belief.K, rng)
    if belief.table is None:
        belief.theta = np.vstack([belief.theta, prop])[index]
        belief.poses = offsets_to_poses(belief.prior, belief.theta)
    else:
        belief.planar = np.vstack([belief.planar, prop])[index]
        belief.poses = belief.table.poses(belief.planar)
        belief.theta = poses_to_offsets(belief.prior, belief.poses, belief.half)[0]
    belief.ll = all_ll[index]
    belief.log_w = np.full(belief.K, -np.log(belief.K))
    belief.resamples += 1
    return int(np.sum(index >= belief.K))  # the copies follow the K originals


def _box_copies(belief, near, g, rng):
    """Offsets (P, 6), poses (P, 4, 4) and log Jacobians (P,) (−inf: dropped) of the copies
    g x of the hypotheses ``near`` (P,)."""
    moved = g[None] @ belief.poses[near]  # (P, 4, 4) x' = g x
    prop, m_new = poses_to_offsets(belief.prior, moved, belief.half, rng)
    _, m_old = poses_to_offsets(belief.prior, belief.poses[near], belief.half)
    log_jac = log_offset_jacobian(belief.theta[near], prop, m_new, m_old)
    log_jac = np.where(m_new > 0, log_jac, -np.inf)
    return prop, offsets_to_poses(belief.prior, prop), log_jac


def _table_copies(belief, near, ref, mode):
    """Planar states (P, 4), poses (P, 4, 4) and log prior ratios (P,) (−inf: off the square)
    of the hypotheses ``near`` (P,) shifted from the mode mean ``ref`` onto ``mode`` (4, 4)."""
    table = belief.table
    q_ref, q_mode = table.coordinates(np.stack([ref, mode]))[0]
    prop = belief.planar[near].copy()
    prop[:, 0] = q_mode[0]  # i' = i_mode
    prop[:, 1:3] += q_mode[1:3] - q_ref[1:3]  # (x, y)' = (x, y) + Δ
    prop[:, 3] = _wrap(prop[:, 3] + q_mode[3] - q_ref[3])  # ψ' = ψ + Δψ
    probs = table.probabilities
    with np.errstate(divide="ignore"):
        log_ratio = np.log(probs[int(q_mode[0])]) - np.log(
            probs[belief.planar[near, 0].astype(int)]
        )
    log_ratio = np.where(table.inside(belief.prior, prop), log_ratio, -np.inf)
    return prop, table.poses(prop), log_ratio
