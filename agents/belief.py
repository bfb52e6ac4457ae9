"""A belief over the object's pose as weighted hypotheses, updated by every touch, hit or miss.

The Gaussian TIQF belief of the paper agents sees only contact points. This belief holds K pose
hypotheses ``T_k`` with log-weights, drawn from the prior's *support* and reweighted by all that a
touch shows (the measurement model of :func:`touch_log_likelihood`):

* a contact at measured point p on ray a: p is the point where the probe's spherical tip (radius
  r) first meets the surface of ``T_k`` along a, plus Gaussian noise σ per axis; the free space
  along the ray before the contact is implied (a surface of ``T_k`` earlier on the ray predicts
  an earlier contact, far from p). The measured normal enters as a von Mises–Fisher factor;
* a miss: the ray passed the object, so a hypothesis whose surface the ray crosses is down-weighted
  by ε (not to 0: robustness to grazing rays and to the hull approximation of the true surface).

Parameterization: the env draws the prior as truth composed with an offset, ``R0 = R(e) R``,
``t0 = t + d`` with d uniform in ±``translation_range`` per axis and e uniform xyz Euler angles in
±``rotation_range`` (see ``TactilePoseEnv``). A hypothesis is the offset θ = (d, e) (6,), so the
pose is ``R_k = R(e_k)ᵀ R0``, ``t_k = t0 - d_k`` and the prior is uniform on the box of θ: the
exact prior of the env, whose ranges the caller passes (never hard-coded here).

Updating (a sequential Monte Carlo step, Petrovskaya & Khatib 2011 style): weights are multiplied
by each touch's likelihood; when the effective sample size falls below ``ess_fraction`` · K the
hypotheses are resampled (systematic) and then *moved* by ``mh_steps`` random-walk
Metropolis–Hastings steps against the full posterior (every touch so far, the box prior), with the
proposal scaled to the spread of the hypotheses. Plain resampling without the moves collapses onto
a few poses (a feasibility prototype: success@15 65 % instead of 99 %).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from agents.checks import check_reals
from agents.planner import RayCaster

_MIN_COS = 0.2  # cos(incidence) floor of the tip model: r / cos θ stays <= 5 r at grazing rays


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

    Defaults calibrated on the tuning seeds (base seed 100, 30 runs x 15 touches, `mi`): with
    model_std 2 mm and κ = 10 the belief was overconfident (median rotation NEES at touch 15:
    9.0 bunny, 16.2 block; 3 is consistent); 4 mm and κ = 5 give 3.8 and 5.3 at the same accuracy
    (median ADI@15 4.1 / 4.6 mm vs 3.9 / 4.8 mm, touches to stay below 1 cm 3.6 / 2.9 vs 3.7 /
    2.8).
    """

    noise_std: float = 0.005
    tip_radius: float = 0.004
    model_std: float = 0.004
    outlier: float = 0.01
    miss_eps: float = 0.02
    normal_kappa: float = 5.0

    def __post_init__(self) -> None:
        check_reals(self, ("noise_std",), strict=True)  # m
        check_reals(self, ("tip_radius", "model_std", "normal_kappa"), strict=False)
        for name in ("outlier", "miss_eps"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 < value < 1.0):
                raise ValueError(f"{name} must be a probability in (0, 1), got {value!r}")

    @property
    def std(self) -> float:
        """Std per axis (m) of a contact point about its prediction: sqrt(σ² + σ_model²)."""
        return float(np.hypot(self.noise_std, self.model_std))


def tip_travel(
    caster: RayCaster, rays: np.ndarray, poses: np.ndarray, tip_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Travel (K, C) m of the tip centre along each of C rays until it meets each of K poses,
    and cos θ (K, C) of the incidence there (floored at 0.2); NaN where the ray misses the pose.

    The tip centre moves along the ray; at a surface met at incidence θ (cos θ = −n·d) it stops
    r / cos θ before the ray's hit (exact for a plane). One embree call
    (:meth:`agents.planner.RayCaster.cast_poses_travel`).
    """
    distance, cos_inc = caster.cast_poses_travel(rays, poses)  # (K, C)
    cos_inc = np.maximum(cos_inc, _MIN_COS)  # NaN stays NaN
    return distance - tip_radius / cos_inc, cos_inc  # s − r / cos θ


class Surface:
    """Distance to the object's surface from dense samples with normals (object frame).

    The distance of a point p to the surface is taken from its nearest sample q (normal n) as
    max(|(p − q)·n|, |p − q| − g), g the median sample spacing: the distance to q's tangent
    plane on smooth parts (no discretization floor, so 5000 samples do what 20 000 nearest-sample
    distances did, at half the query time) and the distance to q past edges and corners.

    Args:
        mesh: the reference surface (m). n_points: samples (fixed seed 0: never the caller's rng).
    """

    def __init__(self, mesh, n_points: int = 5000) -> None:
        from scipy.spatial import cKDTree

        from agents.samples import even_samples

        points, faces = even_samples(mesh, n_points, 0)
        self.points = points  # (M, 3) m
        self.normals = np.asarray(mesh.face_normals)[faces]  # (M, 3) outward unit normals
        self.tree = cKDTree(self.points)
        self.gap = float(np.median(self.tree.query(self.points[:2000], k=2)[0][:, 1]))  # g, m

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (P,) m to the surface and the outward normal (P, 3) of the nearest sample,
        for object-frame points (P, 3)."""
        dist, index = self.tree.query(points)
        n = self.normals[index]
        plane = np.abs(np.einsum("ij,ij->i", points - self.points[index], n))  # |(p − q)·n|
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
    log[(1 − ε) N(δ_k; 0, s²) vMF(m; n_k, κ) F_k + ε U] with δ_k the distance of p from the
    surface of T_k and n_k the normal there (nearest surface sample), s = ``sensor.std``, U a
    uniform density over 0.5 m, and the free-space factor F_k = ``miss_eps`` where the probe
    would have touched T_k more than 3 s + r earlier along the ray (the tip stops r / cos θ
    before the ray's hit), else 1. The tip touches up to r off the ray, so a distance to the
    surface, not to the ray's hit, is what a contact measures: at grazing rays the ray itself may
    miss the true pose (15 % of the bunny's contacts from box-face rays; scoring them against the
    ray's hit made wrong poses win). Miss: 0 where the ray misses T_k, log ``miss_eps`` where it
    hits. Normalizing constants common to all k are kept, so values of different touches add up.
    """
    K = len(poses)
    travel, _ = tip_travel(caster, rays, poses, sensor.tip_radius)  # (K, N), NaN: miss
    out = np.where(np.isfinite(travel), np.log(sensor.miss_eps), 0.0)  # misses: ray crossed T_k
    c = np.flatnonzero(contact)
    if c.size == 0:
        return out
    p, m, ray = points[c], normals[c], rays[c]  # (n, 3), (n, 3), (n, 6)
    s2 = sensor.std**2
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    p_obj = (p[None] - t[:, None]) @ R  # (K, n, 3) Rᵀ(p − t), object frame
    dist, n_obj = surface.nearest(p_obj.reshape(-1, 3))
    dist, n_obj = dist.reshape(K, -1), n_obj.reshape(K, -1, 3)
    log_n = -0.5 * dist**2 / s2 - 0.5 * np.log(2.0 * np.pi * s2)  # log N(δ_k; 0, s²)
    kappa = sensor.normal_kappa
    m_len = np.linalg.norm(m, axis=1)
    use = np.isfinite(m_len) & (m_len > 0.0)
    if kappa > 0.0 and use.any():
        m_unit = np.where(use[:, None], m / np.where(use, m_len, 1.0)[:, None], 0.0)
        m_obj = m_unit[None] @ R  # (K, n, 3) Rᵀ m
        log_c = np.log(kappa / (2.0 * np.pi * (1.0 - np.exp(-2.0 * kappa))))  # vMF on S², shifted
        log_v = log_c + kappa * (np.sum(n_obj * m_obj, axis=2) - 1.0)  # log vMF(m; n_k, κ)
        log_n = log_n + np.where(use[None], log_v, 0.0)
    depth = np.einsum("ni,ni->n", p - ray[:, :3], ray[:, 3:]) - sensor.tip_radius  # tip travel
    earlier = travel[:, c] < depth - 3.0 * sensor.std - sensor.tip_radius  # NaN compares False
    log_n = log_n + np.where(earlier, np.log(sensor.miss_eps), 0.0)  # free space before p
    log_u = np.log(sensor.outlier) - np.log(0.5)  # log ε U
    out[:, c] = np.logaddexp(np.log1p(-sensor.outlier) + log_n, log_u)
    return out


def offsets_to_poses(prior: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Poses (K, 4, 4) of offsets θ (K, 6) = (d, e) from the prior T0 (4, 4):
    R_k = R(e_k)ᵀ R0 (xyz Euler, as the env draws the prior), t_k = t0 − d_k."""
    K = len(theta)
    T = np.repeat(np.eye(4)[None], K, axis=0)
    R_off = Rotation.from_euler("xyz", theta[:, 3:]).as_matrix()  # (K, 3, 3) R(e_k)
    T[:, :3, :3] = np.einsum("kji,jl->kil", R_off, prior[:3, :3])  # R(e_k)ᵀ R0
    T[:, :3, 3] = prior[:3, 3] - theta[:, :3]  # t0 − d_k
    return T


class PoseBelief:
    """Weighted pose hypotheses from the prior's support, updated by every touch.

    Args:
        caster: ray caster of the object's reference mesh (object frame).
        sensor: the measurement model.
        n_hypotheses: K.
        translation_range: half width of the prior's translation support per axis (m).
        rotation_range: half width of the prior's xyz Euler support (rad).
        ess_fraction: resample when the effective sample size drops below this · K.
        mh_steps: Metropolis–Hastings moves after each resampling.
        mh_scale: proposal std as a share of the hypotheses' spread per coordinate.
    """

    def __init__(
        self,
        caster: RayCaster,
        sensor: SensorModel,
        n_hypotheses: int = 500,
        translation_range: float = 0.05,
        rotation_range: float = np.deg2rad(30.0),
        ess_fraction: float = 0.5,
        mh_steps: int = 6,
        mh_scale: float = 0.5,
    ) -> None:
        if not isinstance(n_hypotheses, int | np.integer) or n_hypotheses < 2:
            raise ValueError(f"n_hypotheses must be an integer >= 2, got {n_hypotheses!r}")
        if not isinstance(mh_steps, int | np.integer) or mh_steps < 0:
            raise ValueError(f"mh_steps must be an integer >= 0, got {mh_steps!r}")
        for name, value, ok in (
            ("translation_range", translation_range, translation_range >= 0.0),
            ("rotation_range", rotation_range, 0.0 <= rotation_range <= np.pi),
            ("ess_fraction", ess_fraction, 0.0 <= ess_fraction <= 1.0),
            ("mh_scale", mh_scale, mh_scale > 0.0),
        ):
            if not (np.isfinite(value) and ok):
                raise ValueError(f"{name}={value!r} is out of range")
        self.caster, self.sensor, self.K = caster, sensor, int(n_hypotheses)
        self.surface = Surface(caster.mesh)
        self.half = np.array([translation_range] * 3 + [rotation_range] * 3)  # (6,) box of θ
        self.ess_fraction, self.mh_steps, self.mh_scale = ess_fraction, int(mh_steps), mh_scale
        self.prior: np.ndarray | None = None
        self.resamples = 0

    # ------------------------------------------------------------------ episode
    def reset(self, prior: np.ndarray, rng: np.random.Generator) -> None:
        """K hypotheses uniform on the prior's support about ``prior`` (4, 4), equal weights."""
        self.prior = np.asarray(prior, dtype=np.float64).copy()
        self.theta = rng.uniform(-self.half, self.half, (self.K, 6))  # (K, 6) offsets
        self.poses = offsets_to_poses(self.prior, self.theta)
        self.log_w = np.full(self.K, -np.log(self.K))  # normalized log-weights
        self.log_lik = np.zeros(self.K)  # Σ over touches of log p(touch | T_k)
        self.rays, self.contact = np.empty((0, 6)), np.empty(0, dtype=bool)  # the touches
        self.points, self.normals = np.empty((0, 3)), np.empty((0, 3))
        self.resamples = 0

    def update(
        self, ray: np.ndarray, contact: bool, point: np.ndarray, normal: np.ndarray,
        rng: np.random.Generator,
    ) -> None:  # fmt: skip
        """Weigh the hypotheses by one touch (ray (6,), contact, measured point and normal
        (3,) world; ignored for a miss); resample and move them when the ESS is low."""
        self.rays = np.vstack([self.rays, np.asarray(ray, float).reshape(1, 6)])
        self.contact = np.append(self.contact, bool(contact))
        self.points = np.vstack([self.points, np.asarray(point, float).reshape(1, 3)])
        self.normals = np.vstack([self.normals, np.asarray(normal, float).reshape(1, 3)])
        ll = self._log_likelihood(self.poses, slice(-1, None))[:, 0]
        self.log_lik += ll
        self.log_w = _normalize(self.log_w + ll)
        if self.ess < self.ess_fraction * self.K:
            self._resample_move(rng)

    @property
    def weights(self) -> np.ndarray:
        """(K,) normalized weights."""
        return np.exp(self.log_w)

    @property
    def ess(self) -> float:
        """Effective sample size 1 / Σ w_k²."""
        return float(1.0 / np.sum(self.weights**2))

    def best(self) -> np.ndarray:
        """(4, 4) the hypothesis of highest posterior (likelihood × uniform prior)."""
        return self.poses[int(np.argmax(self.log_lik))].copy()

    def mode_mean(self, width: float = 0.3) -> np.ndarray:
        """(4, 4) weighted mean offset of the hypotheses near the best one (within ``width`` of
        the support's half width per coordinate): the posterior mean of its mode."""
        best = int(np.argmax(self.log_lik))
        near = np.all(np.abs(self.theta - self.theta[best]) <= width * self.half, axis=1)
        w = self.weights * near
        return offsets_to_poses(self.prior, (w @ self.theta / w.sum())[None])[0]

    def log_posterior(self, poses: np.ndarray) -> np.ndarray:
        """Σ over this episode's touches of log p(touch | T) for poses (P, 4, 4) -> (P,), −inf
        outside the prior's support (the box prior, up to its constant)."""
        ll = self._log_likelihood(poses, slice(None)).sum(axis=1)
        return np.where(self.in_support(poses), ll, -np.inf)

    def in_support(self, poses: np.ndarray) -> np.ndarray:
        """(P,) whether poses (P, 4, 4) have offsets θ inside the prior's box (inverse of
        :func:`offsets_to_poses`: d = t0 − t, R(e) = R0 Rᵀ)."""
        d = self.prior[:3, 3] - poses[:, :3, 3]
        R_e = self.prior[:3, :3] @ np.transpose(poses[:, :3, :3], (0, 2, 1))  # R0 Rᵀ = R(e)
        e = Rotation.from_matrix(R_e).as_euler("xyz")
        theta = np.concatenate([d, e], axis=1)
        return np.all(np.abs(theta) <= self.half * (1.0 + 1e-9), axis=1)

    def _log_likelihood(self, poses: np.ndarray, touches: slice) -> np.ndarray:
        """(P, n) :func:`touch_log_likelihood` of the selected touches."""
        args = (self.rays[touches], self.contact[touches], self.points[touches])
        return touch_log_likelihood(
            self.caster, self.surface, *args, self.normals[touches], poses, self.sensor
        )

    def rotation_covariance(self, T_ref: np.ndarray) -> np.ndarray:
        """(3, 3) weighted covariance (rad²) of the body-frame rotation vectors log(R_refᵀ R_k)."""
        rel = np.einsum("ji,kjl->kil", T_ref[:3, :3], self.poses[:, :3, :3])  # R_refᵀ R_k
        v = Rotation.from_matrix(rel).as_rotvec()  # (K, 3)
        w = self.weights
        return np.einsum("k,ki,kj->ij", w, v, v)  # about R_ref (mean error included)

    # ------------------------------------------------------------------ resample-move
    def _resample_move(self, rng: np.random.Generator) -> None:
        """Systematic resampling, then MH moves against the full posterior (module docstring)."""
        w = self.weights
        mean = w @ self.theta
        spread = np.sqrt(w @ (self.theta - mean) ** 2)  # (6,) weighted std per coordinate
        index = systematic(w, self.K, rng)
        self.theta, self.poses, self.log_lik = (
            self.theta[index],
            self.poses[index],
            self.log_lik[index],
        )
        self.log_w = np.full(self.K, -np.log(self.K))
        self.resamples += 1
        step = self.mh_scale * np.maximum(spread, 1e-3 * self.half)  # (6,) proposal std
        for _ in range(self.mh_steps):
            proposal = self.theta + rng.standard_normal((self.K, 6)) * step
            inside = np.all(np.abs(proposal) <= self.half, axis=1)  # box prior: else reject
            ll = np.full(self.K, -np.inf)
            if inside.any():  # inside the box by construction: no support check needed here
                moved = offsets_to_poses(self.prior, proposal[inside])
                ll[inside] = self._log_likelihood(moved, slice(None)).sum(axis=1)
            accept = np.log(rng.uniform(size=self.K)) < ll - self.log_lik  # MH, symmetric q
            self.theta[accept] = proposal[accept]
            self.log_lik[accept] = ll[accept]
            self.poses = offsets_to_poses(self.prior, self.theta)


def systematic(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n,) indices drawn by systematic resampling of normalized ``weights`` (K,): one uniform
    offset, then n evenly spaced positions on the cumulative weights."""
    positions = (rng.uniform() + np.arange(n)) / n
    return np.minimum(np.searchsorted(np.cumsum(weights), positions), len(weights) - 1)


def _normalize(log_w: np.ndarray) -> np.ndarray:
    """Log-weights shifted so that Σ exp = 1 (−inf stays −inf; all −inf -> uniform)."""
    top = np.max(log_w)
    if not np.isfinite(top):
        return np.full(len(log_w), -np.log(len(log_w)))
    return log_w - (top + np.log(np.sum(np.exp(log_w - top))))
