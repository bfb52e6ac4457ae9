"""The prediction loss of ``TactilePoseAP-v0``: ADD or ADD-S (ADI) between two poses, in metres.

A pose is ``[x, y, z, qw, qx, qy, qz]`` (m; Hamilton quaternion, any nonzero length: it is
normalised here), as ``obs["prior_pose"]`` and ``info["object_pose"]``. With model points
p_i (M, 3) sampled once on the object's reference surface (object frame) and a pose (R, t):

* ADD   = 1/M sum_i ‖(R* p_i + t*) − (R p_i + t)‖                 (known correspondences)
* ADD-S = 1/M sum_i min_j ‖(R* p_i + t*) − (R p_j + t)‖           (closest point; "ADI")

(Hinterstoisser et al. 2012; the BOP convention: ADD for objects without symmetry, ADD-S for
symmetric ones, whose symmetric poses look the same to every touch.) R* t* is the truth (the
target), R t the prediction. Both are invariant under q -> -q (one rotation). This module is
numpy/scipy only: ``envs`` does not import ``tiqf``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.spatial import cKDTree

SYMMETRY_KINDS = ("none", "continuous", "discrete")
POSE_LOSSES = ("auto", "add", "adi")  # "auto": ADD without symmetry, ADD-S (ADI) with one
MAX_POSITION = 1e6  # m: a predicted position beyond this per axis is refused (keeps ADD finite)


def surface_points(mesh, count: int, seed: int) -> np.ndarray:
    """(count, 3) points uniform by area on ``mesh``'s triangles (object frame, m), drawn from
    ``np.random.default_rng(seed)`` alone: the same points for the same mesh and seed."""
    rng = np.random.default_rng(seed)
    triangles = np.asarray(mesh.triangles, dtype=np.float64)  # (F, 3, 3)
    area = np.asarray(mesh.area_faces, dtype=np.float64)  # (F,)
    face = rng.choice(len(area), size=count, p=area / area.sum())
    u, v = rng.random((2, count))
    outside = u + v > 1.0  # fold the far half of the parallelogram back into the triangle
    u[outside], v[outside] = 1.0 - u[outside], 1.0 - v[outside]
    a, b, c = (triangles[face, k] for k in range(3))
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)  # p = a + u (b - a) + v (c - a)


def symmetry_kind(asset) -> str:
    """The object's declared symmetry kind, one of :data:`SYMMETRY_KINDS`.

    Read from ``asset.symmetry`` (a dict with key ``"kind"``), else from ``asset.meta["symmetry"]``;
    neither (an asset built before symmetry was declared) means ``"none"``. ValueError for a
    declaration that is not such a dict or names another kind.
    """
    declared = getattr(asset, "symmetry", None)
    if declared is None:
        declared = (getattr(asset, "meta", None) or {}).get("symmetry")
    if declared is None:
        return "none"
    kind = declared.get("kind") if isinstance(declared, Mapping) else None
    if kind not in SYMMETRY_KINDS:
        raise ValueError(
            f"object symmetry {declared!r}: expected a dict whose 'kind' is one of {SYMMETRY_KINDS}"
        )
    return kind


def check_poses(pose, name: str) -> np.ndarray:
    """``pose`` as float64 (..., 7) with unit quaternions, else ValueError naming ``name``.

    Real numbers only, finite, positions within +-:data:`MAX_POSITION` m, quaternions nonzero (of
    any magnitude: each is divided by its largest absolute component before normalising).
    """
    try:
        p = np.asarray(pose)
    except (TypeError, ValueError) as err:  # e.g. a ragged sequence
        raise ValueError(f"{name} {pose!r}: expected 7 numbers [x, y, z, qw, qx, qy, qz]") from err
    if p.dtype.kind not in "iuf" or p.ndim == 0 or p.shape[-1] != 7:
        raise ValueError(
            f"{name} of shape {p.shape}, dtype {p.dtype}: expected real (..., 7) poses "
            "[x, y, z, qw, qx, qy, qz] (m, quaternion)"
        )
    p = p.astype(np.float64)  # a copy: the caller's array is left alone
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} {p.tolist()}: expected finite values")
    if np.any(np.abs(p[..., :3]) > MAX_POSITION):
        raise ValueError(f"{name} {p.tolist()}: expected positions within +-{MAX_POSITION:g} m")
    peak = np.max(np.abs(p[..., 3:]), axis=-1, keepdims=True)
    if np.any(peak == 0.0):
        raise ValueError(f"{name} {p.tolist()}: expected a nonzero quaternion (qw, qx, qy, qz)")
    q = p[..., 3:] / peak  # largest component +-1: the norm lies in [1, 2]
    p[..., 3:] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return p


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4) (w, x, y, z)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]  # products of two components: q and -q give the same matrix, bit for bit
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


class PoseLoss:
    """ADD or ADD-S (m) between predicted and target poses over fixed model points.

    Args:
        points: (M, 3) model points in the object frame (m), e.g. :func:`surface_points`.
        metric: ``"add"`` or ``"adi"`` (ADD-S).

    ``loss(prediction, target)``: poses (..., 7) that broadcast together; a float for single
    poses, else an array of the broadcast batch shape. ``loss.numpy`` is the same function
    (ap_gym's name for a loss function's numpy variant).
    """

    def __init__(self, points, metric: str) -> None:
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or not np.isfinite(pts).all():
            raise ValueError(f"points of shape {pts.shape}: expected finite (M, 3), M >= 1")
        if metric not in ("add", "adi"):
            raise ValueError(f"metric={metric!r}: expected 'add' or 'adi'")
        self.points = pts
        self.metric = metric
        self._tree = cKDTree(pts) if metric == "adi" else None

    def __call__(self, prediction, target):
        pred = check_poses(prediction, "prediction")
        true = check_poses(target, "target")
        try:
            pred, true = np.broadcast_arrays(pred, true)
        except ValueError as err:
            raise ValueError(
                f"prediction {pred.shape} and target {true.shape}: expected shapes that broadcast"
            ) from err
        batch = pred.shape[:-1]
        pred, true = pred.reshape(-1, 7), true.reshape(-1, 7)
        R_p, R_t = rotation_matrices(pred[:, 3:]), rotation_matrices(true[:, 3:])
        # s_i = R* p_i + t*, (N, M, 3): the model points at the true pose
        world = self.points @ np.swapaxes(R_t, 1, 2) + true[:, None, :3]
        if self.metric == "add":
            placed = self.points @ np.swapaxes(R_p, 1, 2) + pred[:, None, :3]  # R p_i + t
            dist = np.linalg.norm(world - placed, axis=-1)  # ‖s_i − (R p_i + t)‖
        else:
            local = (world - pred[:, None, :3]) @ R_p  # Rᵀ (s_i − t): s_i in the predicted frame
            dist = self._tree.query(local.reshape(-1, 3))[0].reshape(local.shape[:2])  # min_j
        loss = dist.mean(axis=1)  # 1/M sum_i
        return float(loss[0]) if batch == () else loss.reshape(batch)

    numpy = __call__


def check_loss_settings(time_cost, pose_loss, loss_points) -> None:
    """ValueError naming the keyword unless ``time_cost`` is a finite real >= 0 (1/s),
    ``pose_loss`` one of :data:`POSE_LOSSES` and ``loss_points`` an integer in 1..100000."""
    real = isinstance(time_cost, int | float | np.integer | np.floating)
    if isinstance(time_cost, bool) or not real or not math.isfinite(time_cost) or time_cost < 0:
        raise ValueError(f"time_cost={time_cost!r}: expected a finite number >= 0 (m per s)")
    if pose_loss not in POSE_LOSSES:
        raise ValueError(f"pose_loss={pose_loss!r}: expected one of {POSE_LOSSES}")
    integer = isinstance(loss_points, int | np.integer) and not isinstance(loss_points, bool)
    if not integer or not 1 <= loss_points <= 100_000:
        raise ValueError(f"loss_points={loss_points!r}: expected an integer in 1..100000")
