"""The measurement model of a touch: what each pose hypothesis predicts, and how likely a touch is.

* a contact at measured point p on ray a: p is the point where the probe's spherical tip (radius
  r) first meets the surface of ``T_k`` along a, plus Gaussian noise σ per axis; the free space
  along the ray before the contact is implied (a surface of ``T_k`` earlier on the ray predicts
  an earlier contact, far from p). The measured normal enters as a robust von Mises–Fisher factor
  (a mixture with a uniform density on the sphere: measured normals at edges and concave corners
  can be almost perpendicular to the true surface normal);
* a miss: the ray passed the object, so a hypothesis whose surface the ray crosses is down-weighted
  by ε (not to 0: robustness to grazing rays and to the hull approximation of the true surface).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from agents.checks import check_reals
from agents.geometry import RayCaster
from agents.task import DEFAULT_NOISE_STD, DEFAULT_TIP_RADIUS

MIN_TIP_COS = 0.2  # cos(incidence) floor of the tip model: r / cos θ stays <= 5 r at grazing rays

TABLE_STOP_MARGIN = 0.0015
"""m of travel: a touch predicted this close before the table stop (:func:`table_stop`) is
counted as stopped by the table. The probe registers a contact only after pressing about a
millimetre into the surface (its force threshold), so the table can take a touch predicted just
before the stop; counting one that does happen as a miss costs nothing, since a contact is scored
by its distance from the surface, not by its travel."""


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """What the belief assumes about a touch (SI units).

    Attributes:
        noise_std: contact point noise, std per axis (m).
        tip_radius: radius of the probe's spherical tip (m).
        model_std: extra std per axis for the model's own error (hull fit, MuJoCo contact, tip
            model, the hypotheses' discreteness; m).
        outlier: share ε of contacts that the model cannot explain (robust floor of the
            likelihood: a uniform density of the surface distance over 0.5 m).
        miss_eps: likelihood of a miss for a hypothesis whose surface the ray crosses.
        normal_kappa: concentration κ of the vMF factor on the measured normal (0: unused).
        normal_outlier: share η of measured normals that the vMF cannot explain: the normal
            factor is (1 − η) vMF(m; n_k, κ) + η / (4π) (0: the plain vMF).
        floor: the table top's height z_f (world m) on the ``table`` task, None without a
            table: the tip cannot go below z_f + r, so a ray's touch of a pose beyond the
            point where the tip meets the table is a miss (:func:`table_stop`).

    Defaults calibrated on the tuning seeds (base seed 100, 30 runs x 15 touches, `mi`): with
    model_std 2 mm and κ = 10 the belief was overconfident (median rotation NEES at touch 15:
    9.0 bunny, 16.2 block; 3 is consistent); 4 mm and κ = 5 give 3.8 and 5.3 at the same accuracy
    (median ADI@15 4.1 / 4.6 mm vs 3.9 / 4.8 mm, touches to stay below 1 cm 3.6 / 2.9 vs 3.7 /
    2.8).
    """

    noise_std: float = DEFAULT_NOISE_STD
    tip_radius: float = DEFAULT_TIP_RADIUS
    model_std: float = 0.004
    outlier: float = 0.01
    miss_eps: float = 0.02
    normal_kappa: float = 5.0
    normal_outlier: float = 0.3
    floor: float | None = None

    def __post_init__(self) -> None:
        check_reals(self, ("noise_std",), strict=True)  # m
        if self.floor is not None and not np.isfinite(self.floor):
            raise ValueError(f"floor={self.floor!r}: expected a finite height (m) or None")
        check_reals(self, ("tip_radius", "model_std", "normal_kappa"), strict=False)
        for name in ("outlier", "miss_eps"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 < value < 1.0):
                raise ValueError(f"{name} must be a probability in (0, 1), got {value!r}")
        eta = self.normal_outlier
        if not (np.isfinite(eta) and 0.0 <= eta < 1.0):
            raise ValueError(f"normal_outlier must be a probability in [0, 1), got {eta!r}")

    @property
    def std(self) -> float:
        """Std per axis (m) of a contact point about its prediction: sqrt(σ² + σ_model²)."""
        return float(np.hypot(self.noise_std, self.model_std))


def tip_travel(
    caster: RayCaster,
    rays: np.ndarray,
    poses: np.ndarray,
    tip_radius: float,
    floor: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Travel (K, C) m of the tip centre along each of C rays until it meets each of K poses,
    and cos θ (K, C) of the incidence there (floored at 0.2); NaN where the ray misses the pose
    or, with a table top at z = ``floor`` (world m), where the tip meets the table first (or
    less than :data:`TABLE_STOP_MARGIN` before).

    The tip centre moves along the ray; at a surface met at incidence θ (cos θ = −n·d) it stops
    r / cos θ before the ray's hit (exact for a plane). One embree call
    (:meth:`agents.geometry.RayCaster.cast_poses_travel`).
    """
    distance, cos_inc = caster.cast_poses_travel(rays, poses)  # (K, C)
    cos_inc = np.maximum(cos_inc, MIN_TIP_COS)  # NaN stays NaN
    travel = distance - tip_radius / cos_inc  # s − r / cos θ
    if floor is not None:
        blocked = table_blocked(travel, rays, floor, tip_radius)
        travel = np.where(blocked, np.nan, travel)
        cos_inc = np.where(blocked, np.nan, cos_inc)
    return travel, cos_inc


def table_blocked(travel: np.ndarray, rays: np.ndarray, floor: float, tip_radius: float):
    """(..., C) whether touches at ``travel`` (..., C) m along rays (C, 6) are stopped by the
    table top z = ``floor`` first: travel > s_f − :data:`TABLE_STOP_MARGIN` (NaN: False)."""
    return travel > table_stop(rays, floor, tip_radius) - TABLE_STOP_MARGIN  # NaN compares False


def table_stop(rays: np.ndarray, floor: float, tip_radius: float) -> np.ndarray:
    """(C,) travel (m) along each ray (C, 6) ``[origin, unit direction]`` at which the tip
    (radius r) meets the table top z = z_f: s_f = (o_z − z_f − r) / (−d_z) for a descending ray
    (d_z < 0), +inf for the others (they never reach it). The env's probe stops there with no
    contact (a miss)."""
    d_z = rays[:, 5]  # the unit direction's z
    height = rays[:, 2] - floor - tip_radius  # o_z − z_f − r
    descending = d_z < 0.0
    safe = np.where(descending, -d_z, 1.0)
    return np.where(descending, height / safe, np.inf)  # s_f = (o_z − z_f − r) / (−d_z)


NORMAL_SCALE = 0.005
"""λ (m per unit of normal difference) of :class:`Surface`'s oriented lookup: a sample whose
normal is opposite to the measured one (|n − m| = 2) counts as 2λ = 1 cm farther away."""


class Surface:
    """Distance to the object's surface from dense samples with normals (object frame).

    The distance of a point p to the surface is taken from its sample q (normal n) as
    max(|(p − q)·n|, |p − q| − g), g the median sample spacing: the distance to q's tangent
    plane on smooth parts (no discretization floor, so 5000 samples do what 20 000 nearest-sample
    distances did, at half the query time) and the distance to q past edges and corners.

    Which sample: with the contact's measured normal m, the sample nearest in position *and*
    normal, argmin_q |p − q|² + λ² |m − n_q|² (λ = ``normal_scale``); else the nearest. On a wall
    thinner than the noise (a mug's) the nearest sample of a contact on the outside is often on
    the inside, its normal opposite to the measured one, and the normal factor then counts the
    true pose as unlikely (the README's model section has the measurements).

    Args:
        mesh: the reference surface (m). n_points: samples (fixed seed 0: never the caller's rng).
        normal_scale: λ (m; 0: the nearest sample in position only).
    """

    def __init__(self, mesh, n_points: int = 5000, normal_scale: float = NORMAL_SCALE) -> None:
        from scipy.spatial import cKDTree

        from agents.samples import even_samples

        if not (np.isfinite(normal_scale) and normal_scale >= 0.0):
            raise ValueError(f"normal_scale={normal_scale!r}: expected a finite length >= 0 m")
        points, faces = even_samples(mesh, n_points, 0)
        self.points = points  # (M, 3) m
        self.normals = np.asarray(mesh.face_normals)[faces]  # (M, 3) outward unit normals
        self.tree = cKDTree(self.points, leafsize=24)  # the same answers as 16, found faster
        self.gap = float(np.median(self.tree.query(self.points[:2000], k=2)[0][:, 1]))  # g, m
        self.normal_scale = float(normal_scale)
        oriented = np.hstack([self.points, self.normal_scale * self.normals])  # (M, 6) [q, λ n]
        self._oriented = cKDTree(oriented, leafsize=24) if self.normal_scale > 0.0 else None

    def nearest(
        self, points: np.ndarray, normals: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance (P,) m to the surface and the outward normal (P, 3) of the sample of
        object-frame points (P, 3): with measured unit ``normals`` (P, 3) (object frame; a zero
        row: none) the sample nearest in position and normal, else the nearest (class doc)."""
        has = None if normals is None else np.any(normals != 0.0, axis=1)
        if has is None or self._oriented is None or not has.any():
            _, index = self.tree.query(points)
        elif has.all():  # every contact measured a normal (the usual case): one query
            _, index = self._oriented.query(np.hstack([points, self.normal_scale * normals]))
        else:
            index = np.empty(len(points), dtype=np.intp)
            six = np.hstack([points[has], self.normal_scale * normals[has]])  # [p, λ m]
            index[has] = self._oriented.query(six)[1]
            index[~has] = self.tree.query(points[~has])[1]
        q, n = self.points[index], self.normals[index]
        dist = np.linalg.norm(points - q, axis=1)  # |p − q|
        plane = np.abs(np.einsum("ij,ij->i", points - q, n))  # |(p − q)·n|
        return np.maximum(plane, dist - self.gap), n


def touch_log_likelihood(
    caster: RayCaster,
    surface: Surface,
    rays: np.ndarray,
    contact: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    poses: np.ndarray,
    sensor: SensorModel,
) -> np.ndarray:
    """log p(touch_j | T_k) (K, N) of N touches for K poses (K, 4, 4), in one embree call.

    Args:
        rays: (N, 6) the touches' rays [origin world m, unit direction].
        contact: (N,) bool. points, normals: (N, 3) measured contact points (world m) and
            unit normals (ignored for misses; a zero normal skips the normal factor).

    Contact at measured point p with measured normal m:
    log[(1 − ε) N(δ_k; 0, s²) V_k F_k + ε U] with δ_k the distance of p from the
    surface of T_k and n_k the normal there (:class:`Surface`: the sample nearest p in position
    and normal), V_k = (1 − η) vMF(m; n_k, κ)
    + η / 4π the robust normal factor, s = ``sensor.std``, U a
    uniform density over 0.5 m, and the free-space factor F_k = ``miss_eps`` where the probe
    would have touched T_k more than 3 s + r earlier along the ray (the tip stops r / cos θ
    before the ray's hit), else 1. The tip touches up to r off the ray, so a distance to the
    surface, not to the ray's hit, is what a contact measures: at grazing rays the ray itself may
    miss the true pose (15 % of the bunny's contacts from box-face rays; scoring them against the
    ray's hit made wrong poses win). Miss: 0 where the ray misses T_k, log ``miss_eps`` where it
    hits. Normalizing constants common to all k are kept, so values of different touches add up.
    """
    K = len(poses)
    travel, _ = tip_travel(caster, rays, poses, sensor.tip_radius, sensor.floor)  # NaN: miss
    out = np.where(np.isfinite(travel), np.log(sensor.miss_eps), 0.0)  # misses: ray crossed T_k
    c = np.flatnonzero(contact)
    if c.size == 0:
        return out
    p, m, ray = points[c], normals[c], rays[c]  # (n, 3), (n, 3), (n, 6)
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    p_obj = (p[None] - t[:, None]) @ R  # (K, n, 3) Rᵀ(p − t), object frame
    m_len = np.linalg.norm(m, axis=1)
    use = np.isfinite(m_len) & (m_len > 0.0)
    m_unit = np.where(use[:, None], m / np.where(use, m_len, 1.0)[:, None], 0.0)
    m_obj = m_unit[None] @ R  # (K, n, 3) Rᵀ m (a zero row: no normal)
    dist, n_obj = surface.nearest(p_obj.reshape(-1, 3), m_obj.reshape(-1, 3))
    dist, n_obj = dist.reshape(K, -1), n_obj.reshape(K, -1, 3)
    log_v = None
    kappa = sensor.normal_kappa
    if kappa > 0.0 and use.any():
        log_c = np.log(kappa / (2.0 * np.pi * (1.0 - np.exp(-2.0 * kappa))))  # vMF on S², shifted
        nm = n_obj * m_obj  # (K, n, 3); n_k·m summed as np.sum sums, at a tenth the time:
        log_v = log_c + kappa * (nm[..., 0] + nm[..., 1] + nm[..., 2] - 1.0)  # log vMF(m; n_k, κ)
        if sensor.normal_outlier > 0.0:  # log[(1 − η) vMF + η / 4π]
            eta = sensor.normal_outlier
            log_v = np.logaddexp(np.log1p(-eta) + log_v, np.log(eta / (4.0 * np.pi)))
        log_v = np.where(use[None], log_v, 0.0)
    out[:, c] = contact_log_likelihood(dist, log_v, travel[:, c], ray, p, sensor)
    return out


def contact_log_likelihood(
    dist: np.ndarray,
    log_v: np.ndarray | None,
    travel: np.ndarray,
    rays: np.ndarray,
    points: np.ndarray,
    sensor: SensorModel,
) -> np.ndarray:
    """log[(1 − ε) N(δ_k; 0, s²) V_k F_k + ε U] (K, H) of H contacts for K poses: the contact
    case of :func:`touch_log_likelihood`, shared with
    :func:`agents.update_information.grid_log_likelihood`.

    Args:
        dist: δ_k (K, H) m, each contact's distance from each pose's surface.
        log_v: log V_k (K, H), the normal factor (None: none).
        travel: (K, H) m the tip's travel until it meets each pose on the contact's ray (NaN:
            the ray misses it). rays: (H, 6) the contacts' rays. points: (H, 3) world m.
    """
    s2 = sensor.std**2
    log_n = -0.5 * dist**2 / s2 - 0.5 * np.log(2.0 * np.pi * s2)  # log N(δ_k; 0, s²)
    if log_v is not None:
        log_n = log_n + log_v  # · V_k
    depth = np.einsum("hi,hi->h", points - rays[:, :3], rays[:, 3:]) - sensor.tip_radius
    earlier = travel < depth - 3.0 * sensor.std - sensor.tip_radius  # NaN compares False
    log_n = log_n + np.where(earlier, np.log(sensor.miss_eps), 0.0)  # F_k: free space before p
    log_u = np.log(sensor.outlier) - np.log(0.5)  # log ε U
    return np.logaddexp(np.log1p(-sensor.outlier) + log_n, log_u)
