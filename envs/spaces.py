"""The spaces of ``TactilePose-v0``: actions (rays) and observations (see ``TactilePoseEnv``)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from envs.actions import WORKSPACE_HALF

NOISE_BOUND_SIGMAS = 50.0  # the point space reaches 50 sigma beyond the workspace


def env_spaces(noise_std: float, pose_bound: float) -> tuple[spaces.Box, spaces.Dict]:
    """The action space (rays) and the observation space (see ``TactilePoseEnv``)."""
    point_bound = WORKSPACE_HALF + NOISE_BOUND_SIGMAS * noise_std
    action_space = spaces.Box(
        low=np.array([-WORKSPACE_HALF] * 3 + [-1.0] * 3, dtype=np.float32),
        high=np.array([WORKSPACE_HALF] * 3 + [1.0] * 3, dtype=np.float32),
        dtype=np.float32,
    )
    observation_space = spaces.Dict(
        {
            "contact": spaces.Discrete(2),
            "point": spaces.Box(-point_bound, point_bound, (3,), np.float64),
            "normal": spaces.Box(-1.0, 1.0, (3,), np.float64),
            "force": spaces.Box(0.0, 1e6, (1,), np.float64),
            "prior_pose": spaces.Box(-pose_bound, pose_bound, (7,), np.float64),
        }
    )
    return action_space, observation_space
