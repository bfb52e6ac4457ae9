"""What a pose estimate that ignores every touch scores: the benchmark's shortcut check.

A benchmark whose tables can be beaten without touching anything measures nothing. Three
estimators that never look at a touch, over the resets of ``TactilePose-v0``:

* ``prior``: the prior pose ``obs["prior_pose"]`` (the ``prior`` agent's answer);
* ``origin_upright``: the world origin, upright, with the prior's yaw (the seed's protocol put the
  truth exactly there: upright at the origin with a random yaw);
* ``mean_truth``: the mean of the true poses of the earlier resets (position mean, rotation
  chordal mean; identity at the first reset): what a learner that remembers past episodes knows.

:func:`no_touch_success` returns each one's success rate (ADD, or ADD-S for a symmetric object,
below 1 cm) on a task; the README quotes it for ``paper`` and ``standard``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from agents.harness.rollout import metric_points
from tiqf import metrics
from tiqf.quaternion import pose_to_matrix

GUESSES = ("prior", "origin_upright", "mean_truth")
"""The estimators that ignore the touches (module docstring)."""


def _yaw_only(R: np.ndarray) -> np.ndarray:
    """(3, 3) rotation about world z by the yaw of ``R`` (the heading of its x axis)."""
    return Rotation.from_rotvec([0.0, 0.0, np.arctan2(R[1, 0], R[0, 0])]).as_matrix()


def _guesses(prior: np.ndarray, history: list[np.ndarray]) -> dict[str, np.ndarray]:
    """4x4 T_world_object of each guess, from the prior (4x4) and the earlier truths (4x4)."""
    upright = np.eye(4)
    upright[:3, :3] = _yaw_only(prior[:3, :3])
    mean = np.eye(4)
    if history:
        mean[:3, 3] = np.mean([T[:3, 3] for T in history], axis=0)
        mean[:3, :3] = Rotation.from_matrix([T[:3, :3] for T in history]).mean().as_matrix()
    return {"prior": prior, "origin_upright": upright, "mean_truth": mean}


def no_touch_success(env, resets: int, symmetric: bool, seed: int = 0) -> dict[str, float]:
    """Share of ``resets`` episodes (seeds ``seed`` .. ``seed + resets - 1``) in which each of
    :data:`GUESSES` is within 1 cm of the truth: ADD, or ADD-S (ADI) when ``symmetric``.

    Args:
        env: a ``TactilePose-v0`` env (only ``reset`` is called).
        resets: number of episodes (>= 1).
        symmetric: score by ADD-S instead of ADD.
        seed: first reset seed.
    """
    if not isinstance(resets, int) or resets < 1:
        raise ValueError(f"resets must be an integer >= 1, got {resets!r}")
    points = metric_points(env.unwrapped.object_mesh, 1000)
    score = metrics.adi if symmetric else metrics.add
    hits = dict.fromkeys(GUESSES, 0)
    history: list[np.ndarray] = []
    for s in range(seed, seed + resets):
        obs, info = env.reset(seed=s)
        T_gt = pose_to_matrix(np.asarray(info["object_pose"], dtype=np.float64))
        prior = pose_to_matrix(np.asarray(obs["prior_pose"], dtype=np.float64))
        for name, T in _guesses(prior, history).items():
            hits[name] += int(score(T_gt, T, points) < 0.01)
        history.append(T_gt)
    return {name: hits[name] / resets for name in GUESSES}
