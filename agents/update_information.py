"""Expected information of a touch under the update's own likelihood (planner–update consistency).

:func:`agents.information.touch_information` scores I(Z; K) on a histogram of the travel along the
ray: two hypotheses whose contacts lie a few σ apart count as told apart. The belief's update
(:func:`agents.touch_model.touch_log_likelihood`) does not always tell them apart: it scores a
contact by the distance of the measured point from each hypothesis's surface, and by ε only where
that hypothesis's surface is met more than 3 s + r earlier. A contact near *another* part of a
wrong hypothesis's surface (a mug's rim and body, a handle behind the wall) barely down-weights
it. This module scores a candidate ray a by the expected information computed with that
likelihood L, over J planning hypotheses T_j with weights w_j:

    I_L(a) = Σ_j w_j [log L(z_j | T_j) − log Σ_k w_k L(z_j | T_k)]        (EIG, nats)

with z_j the touch T_j predicts on a, noise-free: a miss, or a contact where the probe's tip
meets T_j's surface (the tip centre c_j = o + τ_j d stops r / cos θ before the ray's hit q_j, the
contact point is c_j − r n_j, n_j the outward normal of the surface sample nearest q_j), with
measured normal n_j when ``normals`` is set, else none (the normal factor left out: a noise-free
normal overstates what a measured one tells, which is noisy at edges and on thin parts). Every
z_j is scored by every T_k: J poses × J·C touches, by :func:`grid_log_likelihood` with a distance
grid (what ``mi`` uses), else by one :func:`~agents.touch_model.touch_log_likelihood` call.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from agents.distance_grid import DistanceGrid
from agents.geometry import RayCaster
from agents.touch_model import (
    MIN_TIP_COS,
    SensorModel,
    Surface,
    contact_log_likelihood,
    table_blocked,
    tip_travel,
    touch_log_likelihood,
)


def predicted_touches(
    caster: RayCaster,
    surface: Surface,
    rays: np.ndarray,
    poses: np.ndarray,
    tip_radius: float,
    floor: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The noise-free touch of each of J poses on each of C rays (module docstring).

    Args:
        rays: (C, 6) ``[origin world m, unit direction]``. poses: (J, 4, 4). tip_radius: r (m).
        floor: the table top's z (world m; None: no table): a touch the table stops first
            (:func:`agents.touch_model.table_blocked`) is a miss, as in the likelihood.

    Returns:
        contact (J, C) bool, points (J, C, 3) world m (0 for a miss), normals (J, C, 3) world
        unit outward normals (0 for a miss).
    """
    q_obj, cos_inc = caster.cast_poses(rays, poses)  # (J, C, 3) object frame, (J, C)
    contact = np.isfinite(q_obj[..., 0])
    J, C = contact.shape
    points, normals = np.zeros((J, C, 3)), np.zeros((J, C, 3))
    if not contact.any():
        return contact, points, normals
    j, c = np.nonzero(contact)
    _, n_obj = surface.nearest(q_obj[j, c])  # (H, 3) the nearest sample's outward normal
    R, t = poses[j, :3, :3], poses[j, :3, 3]  # (H, 3, 3), (H, 3)
    q = np.einsum("hab,hb->ha", R, q_obj[j, c]) + t  # q_j = R q_obj + t, world
    n = np.einsum("hab,hb->ha", R, n_obj)  # n_j = R n_obj
    o, d = rays[c, :3], rays[c, 3:]
    s = np.einsum("ha,ha->h", q - o, d)  # distance to the ray's hit
    tau = s - tip_radius / np.maximum(cos_inc[j, c], MIN_TIP_COS)  # τ_j = s − r / cos θ
    points[j, c] = o + tau[:, None] * d - tip_radius * n  # c_j − r n_j
    normals[j, c] = n
    if floor is not None:  # the table stops the tip first: a miss
        stopped = np.zeros((J, C), dtype=bool)
        stopped[j, c] = table_blocked(tau, rays[c], floor, tip_radius)  # per hit h: ray c_h
        contact &= ~stopped
        points[stopped], normals[stopped] = 0.0, 0.0
    return contact, points, normals


def update_information(
    caster: RayCaster,
    surface: Surface,
    sensor: SensorModel,
    rays: np.ndarray,
    poses: np.ndarray,
    weights: np.ndarray,
    normals: bool = False,
    grid: DistanceGrid | None = None,
) -> np.ndarray:
    """I_L (C,) nats of C candidate rays (C, 6) over J planning poses (J, 4, 4) with weights
    (J,) (normalized here): the module docstring's sum, ≥ 0 up to rounding; ``normals``: the
    predicted contacts carry their surface normal (module docstring); ``grid`` (without
    ``normals``): the surface distances from :class:`agents.distance_grid.DistanceGrid` instead
    of the KD tree (:func:`grid_log_likelihood`)."""
    log_w = log_weights(weights, len(poses))
    J = len(poses)
    ll = predicted_log_likelihood(caster, surface, sensor, rays, poses, normals, grid)
    mix = logsumexp(log_w[:, None, None] + ll, axis=0)  # (J, C) log Σ_k w_k L(z_jc | T_k)
    own = ll[np.arange(J), np.arange(J)]  # (J, C) log L(z_jc | T_j)
    gain = np.where(np.isfinite(log_w)[:, None], own - mix, 0.0)  # (J, C)
    return np.exp(log_w) @ gain  # Σ_j w_j [...]


def log_weights(weights: np.ndarray, n: int) -> np.ndarray:
    """(n,) log of the weights (n,) normalized (−inf for a zero weight); ValueError unless they
    are n non-negative values with a positive sum."""
    w = np.asarray(weights, float)
    if w.shape != (n,) or not np.all(w >= 0.0) or w.sum() <= 0.0:
        raise ValueError(f"weights: expected {n} non-negative values, got {w.shape}")
    with np.errstate(divide="ignore"):
        return np.log(w / w.sum())


def predicted_log_likelihood(
    caster: RayCaster,
    surface: Surface,
    sensor: SensorModel,
    rays: np.ndarray,
    poses: np.ndarray,
    normals: bool = False,
    grid: DistanceGrid | None = None,
) -> np.ndarray:
    """log L(z_jc | T_k) (J, J, C): the noise-free touch z_jc that pose j of ``poses`` (J, 4, 4)
    predicts on ray c of ``rays`` (C, 6) (:func:`predicted_touches`), scored by every pose k with
    the update's likelihood; ``normals`` and ``grid`` as in :func:`update_information`."""
    J, C = len(poses), len(rays)
    touch = predicted_touches(caster, surface, rays, poses, sensor.tip_radius, sensor.floor)
    contact, points, n_pred = touch
    if grid is not None and not normals:
        return grid_log_likelihood(caster, grid, sensor, rays, contact, points, poses)
    if not normals:
        n_pred = np.zeros_like(n_pred)  # a zero normal: no normal factor
    touches = np.broadcast_to(rays[None], (J, C, 6)).reshape(-1, 6)  # touch (j, c) on ray c
    return touch_log_likelihood(
        caster,
        surface,
        touches,
        contact.reshape(-1),
        points.reshape(-1, 3),
        n_pred.reshape(-1, 3),
        poses,
        sensor,
    ).reshape(J, J, C)  # [k, j, c] log L(z_jc | T_k)


def grid_log_likelihood(
    caster: RayCaster,
    grid: DistanceGrid,
    sensor: SensorModel,
    rays: np.ndarray,
    contact: np.ndarray,
    points: np.ndarray,
    poses: np.ndarray,
) -> np.ndarray:
    """log L(z_jc | T_k) (K, J, C) of the touches z_jc (``contact`` (J, C), ``points`` (J, C, 3)
    world m, no normal) on rays (C, 6) for K poses (K, 4, 4): the formula of
    :func:`~agents.touch_model.touch_log_likelihood` without the normal factor (its contact case,
    :func:`~agents.touch_model.contact_log_likelihood`), with the surface distance δ_k from
    ``grid`` and the tip travel of each pose cast once per ray (every z_jc on ray c shares it)."""
    travel, _ = tip_travel(caster, rays, poses, sensor.tip_radius, sensor.floor)  # NaN: miss
    K, (J, C) = len(poses), contact.shape
    crossed = np.isfinite(travel)  # the ray meets T_k
    out = np.broadcast_to(np.where(crossed, np.log(sensor.miss_eps), 0.0)[:, None], (K, J, C))
    out = out.copy()  # misses: log ε where the ray crossed T_k, else 0
    j, c = np.nonzero(contact)
    if j.size == 0:
        return out
    p = points[j, c]  # (H, 3) world
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    p_obj = (p[None] - t[:, None]) @ R  # (K, H, 3) Rᵀ(p − t)
    dist = grid.distance(p_obj.reshape(-1, 3)).reshape(K, -1)  # δ_k (K, H)
    out[:, j, c] = contact_log_likelihood(dist, None, travel[:, c], rays[c], p, sensor)
    return out
