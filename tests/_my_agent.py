"""A user's agent the benchmark has never seen (tests/test_registry.py): it touches toward the
prior's centre from random directions and answers the prior. Only the required interface."""

import numpy as np

from tiqf.quaternion import pose_to_matrix


class CentreAgent:
    def __init__(self, mesh, rng, task=None, reach=0.3):
        self.rng, self.task, self.reach = rng, task, reach

    def reset(self, obs, info=None):
        self.prior = pose_to_matrix(np.asarray(obs["prior_pose"], dtype=np.float64))

    def act(self):
        d = self.rng.normal(size=3)
        d /= np.linalg.norm(d)
        return np.concatenate([self.prior[:3, 3] - self.reach * d, d])

    def observe(self, obs):
        pass

    @property
    def estimate(self):
        return self.prior


class Incomplete:
    def __init__(self, mesh, rng, task=None):
        pass

    def act(self):
        return np.zeros(6)
