"""The ``prior`` baseline: an agent that touches nothing and answers the prior.

Every table of a benchmark should show what touching adds over not touching: this agent's
estimate is the prior pose ``obs["prior_pose"]`` whatever happens, and its rays touch nothing
(each starts at the workspace corner farthest from the prior position and points away from it,
so it never meets the search region about the prior: a step of zero travel and zero simulated
time in ``TactilePose-v0``). Its rotation covariance is the prior's, in the small-angle
approximation of the Euler box: a²/3 per axis for a = the task's ``prior_rotation_range_deg``.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from agents.candidates import WORKSPACE_HALF
from agents.task import Task, start_episode

_INSIDE = 1e-6  # m: the ray origin lies this far inside the workspace faces


class PriorAgent:
    """Touches nothing; the estimate is the prior (module docstring).

    Args:
        object_mesh: the object's reference surface (unused: the prior needs no model).
        rng: accepted for the common agent signature; nothing is random.
        n_candidates: accepted for the common agent signature (an integer >= 1); unused.
        task: the task the agent is built for (:class:`agents.task.Task` or ``info["task"]``);
            None: the default task. Sets the prior covariance and is checked at :meth:`reset`.
    """

    criterion = "prior"

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        rng: np.random.Generator | None = None,
        n_candidates: int = 500,
        *,
        task: Task | dict | None = None,
        **settings,
    ) -> None:
        if settings:
            raise ValueError(f"unknown PriorAgent settings {sorted(settings)}; it has none")
        if not isinstance(n_candidates, int | np.integer) or n_candidates < 1:
            raise ValueError(f"n_candidates must be an integer >= 1, got {n_candidates!r}")
        if not isinstance(object_mesh, trimesh.Trimesh):
            raise ValueError(f"object_mesh must be a trimesh.Trimesh, got {type(object_mesh)!r}")
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a np.random.Generator or None, got {type(rng)!r}")
        self.task = Task() if task is None else Task.from_info(task)
        self._prior: np.ndarray | None = None
        self.last_decision: dict | None = None
        self.last_decide_ms = float("nan")
        self.last_update_ms = float("nan")

    def reset(
        self, obs: dict, info: dict | None = None, rng: np.random.Generator | None = None
    ) -> None:
        """Start an episode: the estimate becomes ``obs["prior_pose"]`` (7,); ``info["task"]``
        must be the agent's task (ValueError naming the setting that differs)."""
        self._prior = start_episode(self.task, obs, info, rng)

    def act(self) -> np.ndarray:
        """(6,) ray [origin (3) world m, unit direction (3)] from the workspace corner farthest
        from the prior position, pointing away from it."""
        centre = self.estimate[:3, 3]
        corner = np.where(centre > 0.0, -1.0, 1.0) * (WORKSPACE_HALF - _INSIDE)  # (3,) m
        away = corner - centre
        return np.concatenate([corner, away / np.linalg.norm(away)])

    def observe(self, obs: dict) -> None:
        """Ignore the touch (the estimate stays the prior)."""
        if self._prior is None:
            raise RuntimeError("call reset(obs, info) before observe()")

    @property
    def estimate(self) -> np.ndarray:
        """(4, 4) T_world_object: the prior."""
        if self._prior is None:
            raise RuntimeError("call reset(obs, info) before reading the estimate")
        return self._prior.copy()

    @property
    def points(self) -> np.ndarray:
        """(0, 3): no contact is ever used."""
        return np.empty((0, 3))

    def rotation_covariance(self) -> np.ndarray:
        """(3, 3) rad²: a²/3 per axis, a the prior's Euler range (module docstring)."""
        a = math.radians(self.task.prior_rotation_range_deg)
        return np.eye(3) * max(a * a / 3.0, 1e-12)
