"""Per-touch diagnostics of an episode's rows besides the pose errors (``agents.harness.rollout``):
the rotation NEES of an agent's estimate."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from agents.base import TactileAgent, diagnostic
from tiqf import metrics


def rotation_nees(agent: TactileAgent, T_gt: np.ndarray, symmetry: dict | None = None) -> float:
    """eᵀ P⁻¹ e of the agent's rotation estimate: e = log(R̂ᵀ R) (3,) rad (body frame), R the
    truth's rotation modulo the object's ``symmetry`` (the keyword arguments of
    :func:`tiqf.metrics.rotation_error_sym_deg`; the equivalent closest to R̂), P =
    ``agent.rotation_covariance()`` (3, 3) rad²; NaN if P is not positive definite or the agent
    has no ``rotation_covariance`` (an optional diagnostic)."""

    covariance = diagnostic(agent, "rotation_covariance")
    if covariance is None:
        return float("nan")
    R_est = agent.estimate[:3, :3]
    R = metrics.closest_symmetric_rotation(T_gt[:3, :3], R_est, **(symmetry or {}))
    e = Rotation.from_matrix(R_est.T @ R).as_rotvec()
    P = np.asarray(covariance(), dtype=np.float64)
    if P.shape != (3, 3) or not np.all(np.isfinite(P)):
        return float("nan")
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        return float("nan")
    z = np.linalg.solve(L, e)  # L z = e, so zᵀz = eᵀ P⁻¹ e
    return float(z @ z)
