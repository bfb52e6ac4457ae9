"""A complete agent of your own: touch toward the prior's centre, answer a Procrustes fit."""

import numpy as np
import trimesh

from tiqf.quaternion import pose_to_matrix


class CentreAgent:
    """Rays from random directions at the prior's centre; estimate: the prior moved so that the
    model's nearest surface points fit the contacts (rigid Procrustes, trimesh)."""

    def __init__(self, mesh, rng, task=None, reach=0.3):
        self.mesh, self.rng, self.task, self.reach = mesh, rng, task, reach

    def reset(self, obs, info=None):
        self.estimate = pose_to_matrix(np.asarray(obs["prior_pose"], dtype=np.float64))
        self.prior, self.points = self.estimate.copy(), np.empty((0, 3))

    def act(self):
        d = self.rng.normal(size=3)
        d /= np.linalg.norm(d)
        return np.concatenate([self.prior[:3, 3] - self.reach * d, d])

    def observe(self, obs):
        if obs["contact"]:
            self.points = np.vstack([self.points, obs["point"]])
        if len(self.points) >= 4:
            local = trimesh.transform_points(self.points, np.linalg.inv(self.estimate))
            nearest, _, _ = trimesh.proximity.closest_point(self.mesh, local)
            T, _, _ = trimesh.registration.procrustes(
                nearest, self.points, reflection=False, scale=False
            )
            self.estimate = T
