"""The posterior mass of pose hypotheses near a reference pose, by ADD or ADD-S.

:meth:`PoseMass.mass` is Σ_k w_k [D(T_k, T_ref) < r] with D the mean distance between the
surface samples p_i moved by T_k and by T_ref (ADD), or from each moved sample to the nearest
sample of T_ref (ADD-S). The hypotheses' moved samples R_k p_i + t_k (K, M, 3) are kept for the
next call while the poses stay the same (compared by value, so a change in place is seen): the
belief asks for the mass near several poses between two of its moves.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class PoseMass:
    """Mass of weighted hypotheses near a pose (module docstring).

    Args:
        points: (M, 3) surface samples, object frame (m).
    """

    def __init__(self, points: np.ndarray) -> None:
        self.points = np.asarray(points, dtype=np.float64)  # (M, 3) m
        self.tree = cKDTree(self.points)  # ADD-S: nearest sample of T_ref
        self._poses = np.empty((0, 4, 4))  # the poses of the kept samples
        self._moved = np.empty((0, len(self.points), 3))  # (K, M, 3) R_k p_i + t_k, m

    def moved(self, poses: np.ndarray) -> np.ndarray:
        """(K, M, 3) the samples moved by each of the poses (K, 4, 4): R_k p_i + t_k (m)."""
        if not np.array_equal(poses, self._poses):
            R, t = poses[:, :3, :3], poses[:, :3, 3]
            self._moved = self.points[None] @ np.transpose(R, (0, 2, 1)) + t[:, None]  # R p + t
            self._poses = poses.copy()
        return self._moved

    def mass(
        self,
        poses: np.ndarray,
        weights: np.ndarray,
        T_ref: np.ndarray,
        radius: float,
        symmetric: bool = False,
    ) -> float:
        """Σ_k w_k [D(T_k, T_ref) < radius] of poses (K, 4, 4) with weights (K,), T_ref (4, 4),
        radius (m); D the ADD, or with ``symmetric`` the ADD-S (module docstring)."""
        pts = self.moved(poses)  # (K, M, 3) world
        if symmetric:
            local = (pts - T_ref[:3, 3]) @ T_ref[:3, :3]  # (K, M, 3) in T_ref's object frame
            dist = self.tree.query(local.reshape(-1, 3))[0].reshape(len(poses), -1)
        else:
            ref = self.points @ T_ref[:3, :3].T + T_ref[:3, 3]  # (M, 3) world
            sq = pts - ref[None]  # (K, M, 3)
            sq *= sq  # squared in place
            # |R_k p + t_k − T_ref p| (K, M); summed as np.linalg.norm sums, at a tenth the time
            dist = np.sqrt(sq[..., 0] + sq[..., 1] + sq[..., 2])
        return float(weights @ (dist.mean(axis=1) < radius))
