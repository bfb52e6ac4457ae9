"""A belief over the object's pose as weighted hypotheses, updated by every touch, hit or miss.

The Gaussian TIQF belief of the paper agents sees only contact points. This belief holds K pose
hypotheses ``T_k`` with log-weights, drawn from the prior's *support* and reweighted by all that a
touch shows (contacts, normals, misses and the free space before a contact: the measurement model
of :mod:`agents.touch_model`).

Parameterization: the env draws the prior as truth composed with an offset, ``R0 = R(e) R``,
``t0 = t + d`` with d uniform in ±``translation_range`` per axis and e uniform xyz Euler angles in
±``rotation_range`` (see ``TactilePoseEnv``). A hypothesis is the offset θ = (d, e) (6,), so the
pose is ``R_k = R(e_k)ᵀ R0``, ``t_k = t0 - d_k`` and the prior is uniform on the box of θ: the
exact prior of the env, whose ranges the caller passes (never hard-coded here).

Updating (a sequential Monte Carlo sampler, Petrovskaya & Khatib 2011 style). Each hypothesis's
log-likelihood of every touch so far is cached (a (K, n) matrix whose rows follow the
hypotheses through resampling), so a new touch is scored once per hypothesis and a move re-scores
only the hypotheses it moved. A new touch n enters tempered (:mod:`agents.tempering`): its
likelihood is raised to φ in at most ``temper_stages`` steps that keep the conditional ESS at
``temper_ess`` · K, with a systematic resampling and ``mh_steps`` Metropolis–Hastings sweeps
(:class:`agents.belief_moves.MoveKernel`: random walk scaled to the hypotheses' spread, and with
probability ``p_jump`` a 180° / ±90° turn about a principal axis) between steps. Once φ = 1 the
hypotheses are resampled and moved if the ESS fell below ``ess_fraction`` · K, and moved by
``always_steps`` further sweeps in any case while the belief is not confident (a wrong mode
that every hypothesis has collapsed onto is left only by moves). Plain resampling without the
moves collapses onto a few poses (a feasibility prototype: success@15 65 % instead of 99 %).

On the ``table`` task (``reset(..., table)``) the hypotheses are drawn from and stay on the
table's planar prior: each also has its planar state q = (i, x, y, ψ) (``planar`` (K, 4), which
every resampling follows), the moves are :class:`agents.table_moves.TableMoveKernel`'s and a pose
off the table is outside the support.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from agents.belief_moves import (
    MoveKernel,
    offsets_to_poses,
    poses_to_offsets,
    principal_flips,
)
from agents.geometry import RayCaster
from agents.pose_mass import PoseMass
from agents.resampling import effective_sample_size, systematic
from agents.resampling import normalize_log_weights as _normalize
from agents.table_moves import TableMoveKernel, planar_step
from agents.table_prior import draw_hypotheses
from agents.tempering import next_temperature
from agents.touch_model import SensorModel, Surface, tip_travel, touch_log_likelihood
from agents.transplant import transplant

MODE_RADIUS = (0.02, np.deg2rad(15.0))
"""The neighbourhood (translation m, rotation angle rad) of a pose that :meth:`PoseBelief.mode_mean`
averages as one mode: about 0.3 of the ``standard`` task's prior support (±50 mm, ±30°). It does
not grow with the prior: 0.3 of a global prior's support averaged across neighbouring modes and
held the estimate 10 mm off poses the belief itself preferred (the global block)."""

__all__ = [
    "PoseBelief",
    "SensorModel",
    "Surface",
    "offsets_to_poses",
    "tip_travel",
    "touch_log_likelihood",
]


class PoseBelief:
    """Weighted pose hypotheses from the prior's support, updated by every touch.

    Args:
        caster: ray caster of the object's reference mesh (object frame).
        sensor: the measurement model.
        n_hypotheses: K.
        translation_range: half width of the prior's translation support per axis (m).
        rotation_range: half width of the prior's xyz Euler support (rad, at most π).
        ess_fraction: resample when the effective sample size drops below this · K.
        mh_steps: Metropolis–Hastings sweeps after each resampling.
        mh_scale: random-walk std as a share of the hypotheses' spread per coordinate.
        temper_stages: at most this many temperatures per touch (1: no tempering).
        temper_ess: the conditional ESS share each tempering step keeps.
        always_steps: MH sweeps after every touch, resampled or not.
        settled_at: the belief is *settled* while :meth:`confidence` of its best hypothesis
            is at least this (None: never): then a resampling is followed by ``settled_steps``
            sweeps instead of ``mh_steps``, and the sweeps after every touch propose mode jumps
            only (mostly rejected on the newest touch, so cheap) — the moves' cost stops
            growing with the episode once the pose is known.
        settled_steps: MH sweeps after a resampling while settled.
        p_jump: probability of a mode-jump proposal per hypothesis and sweep (0: none).
        screen: the newest touches scored in the first stage of delayed acceptance.
        move_budget: at most this many hypothesis × older-touch likelihoods per sweep: once
            the episode has more than ``move_budget / K`` touches, a sweep proposes moves for
            a random ``move_budget / n`` of the hypotheses only (None: all, always); half of
            it while settled.
        refill: before the first contact, replace the hypotheses after each miss by fresh
            exact draws from the posterior of the misses (:meth:`_refill`) instead of
            reweighting, resampling and moving them.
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
        temper_stages: int = 5,
        temper_ess: float = 0.5,
        always_steps: int = 2,
        settled_at: float | None = 0.9,
        settled_steps: int = 2,
        p_jump: float = 0.2,
        screen: int = 1,
        move_budget: int | None = 8000,
        refill: bool = True,
    ) -> None:
        integers = {
            "n_hypotheses": (n_hypotheses, 2),
            "mh_steps": (mh_steps, 0),
            "temper_stages": (temper_stages, 1),
            "always_steps": (always_steps, 0),
            "settled_steps": (settled_steps, 0),
            "screen": (screen, 1),
            "move_budget": (1 if move_budget is None else move_budget, 1),
        }
        for name, (value, low) in integers.items():
            if not isinstance(value, int | np.integer) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        for name, value, ok in (
            ("translation_range", translation_range, translation_range >= 0.0),
            ("rotation_range", rotation_range, 0.0 <= rotation_range <= np.pi),
            ("ess_fraction", ess_fraction, 0.0 <= ess_fraction <= 1.0),
            ("mh_scale", mh_scale, mh_scale > 0.0),
            ("temper_ess", temper_ess, 0.0 < temper_ess <= 1.0),
            ("p_jump", p_jump, 0.0 <= p_jump <= 1.0),
            ("settled_at", settled_at, settled_at is None or 0.0 < settled_at <= 1.0),
        ):
            if value is not None and not (np.isfinite(value) and ok):
                raise ValueError(f"{name}={value!r} is out of range")
        self.caster, self.sensor, self.K = caster, sensor, int(n_hypotheses)
        self.surface = Surface(caster.mesh)
        self.half = np.array([translation_range] * 3 + [rotation_range] * 3)  # (6,) box of θ
        self.ess_fraction, self.mh_steps, self.mh_scale = ess_fraction, int(mh_steps), mh_scale
        self.temper_stages, self.temper_ess = int(temper_stages), float(temper_ess)
        self.always_steps, self.settled_at = int(always_steps), settled_at
        self.settled_steps = int(settled_steps)
        self.flips = principal_flips(self.surface.points) if p_jump > 0.0 else None
        self.p_jump, self.screen = float(p_jump), int(screen)
        self.move_budget = move_budget
        self.refill = bool(refill)
        self._mass = PoseMass(self.surface.points[::50])  # ADD, ADD-S on M/50 samples
        self.prior: np.ndarray | None = None
        self.table = None  # the table task's planar prior (agents.table_prior), set by reset
        self.resamples = 0

    # ------------------------------------------------------------------ episode
    def reset(self, prior: np.ndarray, rng: np.random.Generator, table=None) -> None:
        """K hypotheses uniform on the prior's support about ``prior`` (4, 4), equal weights;
        with ``table`` (``agents.table_prior.TablePrior``) from the table's planar prior."""
        self.prior = np.asarray(prior, dtype=np.float64).copy()
        self.table = table  # the prior's draws: the box, or the table's planar prior
        self.theta, self.planar, self.poses = draw_hypotheses(
            self.prior, self.half, self.K, rng, table
        )  # (K, 6) offsets, ...
        self.log_w = np.full(self.K, -np.log(self.K))  # normalized log-weights
        self.ll = np.zeros((self.K, 0))  # (K, n) cache: log p(touch_j | T_k)
        self.rays, self.contact = np.empty((0, 6)), np.empty(0, dtype=bool)  # the touches
        self.points, self.normals = np.empty((0, 3)), np.empty((0, 3))
        self.kernel = MoveKernel(self.prior, self.half, self.flips, self.p_jump, self.screen)
        if table is not None:  # the hypotheses stay on the table (agents.table_moves)
            self.kernel = TableMoveKernel(self.prior, table, self.p_jump, self.screen)
        self.resamples, self.stages = 0, []

    def update(
        self,
        ray: np.ndarray,
        contact: bool,
        point: np.ndarray,
        normal: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        """Weigh the hypotheses by one touch (ray (6,), contact, measured point and normal
        (3,) world; ignored for a miss): tempered, resampled and moved (module docstring)."""
        self.rays = np.vstack([self.rays, np.asarray(ray, float).reshape(1, 6)])
        self.contact = np.append(self.contact, bool(contact))
        self.points = np.vstack([self.points, np.asarray(point, float).reshape(1, 3)])
        self.normals = np.vstack([self.normals, np.asarray(normal, float).reshape(1, 3)])
        n = len(self.rays)
        if self.refill and not self.contact.any():
            self._refill(rng)  # misses only: exact draws, no tempering or moves needed
            self.stages.append(0)
            return
        self.ll = np.hstack([self.ll, self._score(self.poses, np.array([n - 1]))])
        settled = self._settled()  # before this touch
        phi, stages = 0.0, 0
        while phi < 1.0:
            stages += 1
            new = 1.0  # the last stage applies the rest of the touch
            if stages < self.temper_stages:
                new = next_temperature(self.weights, self.ll[:, -1], phi, self.temper_ess)
            self.log_w = _normalize(self.log_w + (new - phi) * self.ll[:, -1])  # w · L^(φ' − φ)
            phi = new
            settled = settled and phi == 1.0  # a touch that needs tempering unsettles
            if phi < 1.0 or self.ess < self.ess_fraction * self.K:
                self._resample(rng)
                steps = self.settled_steps if settled else self.mh_steps
                self._move(steps, phi, rng, settled=settled)
        self.stages.append(stages)
        if self.always_steps:
            self._move(self.always_steps, 1.0, rng, settled=settled)

    @property
    def weights(self) -> np.ndarray:
        """(K,) normalized weights."""
        return np.exp(self.log_w)

    @property
    def ess(self) -> float:
        """Effective sample size 1 / Σ w_k²."""
        return effective_sample_size(self.weights)

    @property
    def log_lik(self) -> np.ndarray:
        """(K,) Σ over this episode's touches of log p(touch | T_k)."""
        return self.ll.sum(axis=1)

    def best(self) -> np.ndarray:
        """(4, 4) the hypothesis of highest posterior (likelihood × uniform prior)."""
        return self.poses[int(np.argmax(self.log_lik))].copy()

    def mode_mean(self, shifts: int = 3) -> np.ndarray:
        """(4, 4) the posterior mean of the best hypothesis's mode: the weighted mean of the
        hypotheses near it (:meth:`_near`: translations averaged, rotations by the chordal mean
        of their quaternions), re-centred ``shifts`` times on that mean (mean shift: the
        highest-likelihood hypothesis may sit at the edge of its mode's mass). Euler offsets are
        not averaged: near β = ±90° hypotheses close in rotation lie far apart in them."""
        centre = self.poses[int(np.argmax(self.log_lik))]
        quats = Rotation.from_matrix(self.poses[:, :3, :3]).as_quat()  # (K, 4)
        for _ in range(shifts + 1):
            w = self.weights * self._near(centre)
            w = w / w.sum()
            q_c = Rotation.from_matrix(centre[:3, :3]).as_quat()
            q = quats * np.where(quats @ q_c < 0.0, -1.0, 1.0)[:, None]  # one hemisphere: q ~ −q
            _, vecs = np.linalg.eigh(np.einsum("k,ki,kj->ij", w, q, q))  # Σ w q qᵀ
            centre = np.eye(4)
            centre[:3, :3] = Rotation.from_quat(vecs[:, -1]).as_matrix()  # chordal mean
            centre[:3, 3] = w @ self.poses[:, :3, 3]
        return centre

    def _near(self, centre: np.ndarray) -> np.ndarray:
        """(K,) which hypotheses lie within :data:`MODE_RADIUS` of the pose ``centre`` (4, 4):
        translation (m) and rotation angle (rad); the nearest one at least (never empty)."""
        dt = np.linalg.norm(self.poses[:, :3, 3] - centre[:3, 3], axis=1)
        cos = (np.einsum("ij,kij->k", centre[:3, :3], self.poses[:, :3, :3]) - 1.0) / 2.0
        angle = np.arccos(np.clip(cos, -1.0, 1.0))
        near = (dt <= MODE_RADIUS[0]) & (angle <= MODE_RADIUS[1])
        near[int(np.argmin(dt / MODE_RADIUS[0] + angle / MODE_RADIUS[1]))] = True
        return near

    def transplant(self, mode: np.ndarray, rng: np.random.Generator) -> int:
        """Add a mode at the pose ``mode`` (4, 4) (:class:`agents.mode_search.ModeSearch`) and
        resample back to K; returns how many hypotheses the new mode keeps
        (:func:`agents.transplant.transplant`)."""
        return transplant(self, mode, rng)

    def confidence(self, T_ref: np.ndarray, radius: float = 0.01, symmetric=False) -> float:
        """Σ_k w_k [D(T_k, T_ref) < radius]: the posterior mass within ``radius`` (m) of the
        pose T_ref (4, 4), D the mean distance of surface samples: ADD, or with ``symmetric``
        ADD-S (each sample's distance to the nearest sample of T_ref: a symmetric object's
        poses along its symmetry count as the same)."""
        return self._mass.mass(self.poses, self.weights, T_ref, radius, symmetric)

    def log_posterior(self, poses: np.ndarray) -> np.ndarray:
        """Σ over this episode's touches of log p(touch | T) for poses (P, 4, 4) -> (P,), −inf
        outside the prior's support (the box prior, up to its constant)."""
        ll = self._score(poses, np.arange(len(self.rays))).sum(axis=1)
        return np.where(self.in_support(poses), ll, -np.inf)

    def in_support(self, poses: np.ndarray) -> np.ndarray:
        """(P,) whether poses (P, 4, 4) have an offset θ inside the prior's box (one of the two
        xyz Euler representations of the rotation; inverse of :func:`offsets_to_poses`); on the
        table task whether they lie on the table's planar prior (a tilted pose: False)."""
        if self.table is not None:
            return self.table.contains(self.prior, poses)
        return poses_to_offsets(self.prior, poses, self.half)[1] > 0

    def project(self, poses: np.ndarray) -> np.ndarray:
        """(P, 4, 4) poses (P, 4, 4) on the table task moved to the nearest pose on the table
        (:meth:`agents.table_prior.TablePrior.project`); the poses themselves otherwise."""
        return poses if self.table is None else self.table.project(poses)

    def rotation_covariance(self, T_ref: np.ndarray) -> np.ndarray:
        """(3, 3) weighted covariance (rad²) of the body-frame rotation vectors log(R_refᵀ R_k)."""
        rel = np.einsum("ji,kjl->kil", T_ref[:3, :3], self.poses[:, :3, :3])  # R_refᵀ R_k
        v = Rotation.from_matrix(rel).as_rotvec()  # (K, 3)
        w = self.weights
        return np.einsum("k,ki,kj->ij", w, v, v)  # about R_ref (mean error included)

    # ------------------------------------------------------------------ resample-move
    def _score(self, poses: np.ndarray, touches: np.ndarray) -> np.ndarray:
        """(P, m) :func:`touch_log_likelihood` of the touches with indices ``touches`` (m,)."""
        args = (self.rays[touches], self.contact[touches], self.points[touches])
        return touch_log_likelihood(
            self.caster, self.surface, *args, self.normals[touches], poses, self.sensor
        )

    def _settled(self) -> bool:
        """Whether the belief's mass near its best hypothesis reaches ``settled_at``."""
        if self.settled_at is None or self.ll.shape[1] <= 1:
            return False
        return self.confidence(self.best()) >= self.settled_at

    def _refill(self, rng: np.random.Generator, rounds: int = 20) -> None:
        """Before the first contact the posterior is the prior's box restricted by the misses,
        π(θ) ∝ Π_j p(miss_j | θ) with every factor in (0, 1]: K fresh draws from the box (or the
        table's planar prior, ``agents.table_prior``), each
        kept with probability Π_j p(miss_j | θ) (rejection sampling, exact), in rounds of 2K
        draws; after ``rounds`` rounds the kept ones are drawn with replacement."""
        kept_theta, kept_q, kept_ll, kept = [], [], [], 0
        every = np.arange(len(self.rays))
        for _ in range(rounds):
            theta, q, poses = draw_hypotheses(self.prior, self.half, 2 * self.K, rng, self.table)
            ll = self._score(poses, every)  # (2K, n)
            ok = np.log(rng.uniform(size=len(theta))) < ll.sum(axis=1)
            kept_theta.append(theta[ok])
            kept_q.append(None if q is None else q[ok])
            kept_ll.append(ll[ok])
            kept += int(ok.sum())
            if kept >= self.K:
                break
        if kept == 0:  # nothing fits every miss: keep the hypotheses, weigh them as usual
            self.ll = np.hstack([self.ll, self._score(self.poses, every[-1:])])
            self.log_w = _normalize(self.log_w + self.ll[:, -1])
            return
        theta, ll = np.vstack(kept_theta), np.vstack(kept_ll)
        index = np.arange(self.K) if kept >= self.K else rng.integers(kept, size=self.K)
        self.theta, self.ll = theta[index], ll[index]
        self.poses = offsets_to_poses(self.prior, self.theta)
        if self.table is not None:
            self.planar = np.vstack(kept_q)[index]
            self.poses = self.table.poses(self.planar)
        self.log_w = np.full(self.K, -np.log(self.K))

    def _resample(self, rng: np.random.Generator) -> None:
        """Systematic resampling; the rows of the likelihood cache follow their hypotheses."""
        index = systematic(self.weights, self.K, rng)
        self.theta, self.poses, self.ll = self.theta[index], self.poses[index], self.ll[index]
        if self.planar is not None:
            self.planar = self.planar[index]
        self.log_w = np.full(self.K, -np.log(self.K))
        self.resamples += 1

    def _move(self, steps, phi, rng, jumps_only=False, settled=False) -> None:
        """``steps`` MH sweeps against the posterior with the newest touch at temperature φ;
        the random walk's std is ``mh_scale`` times the hypotheses' weighted spread
        (``jumps_only``: mode jumps only, nothing when the belief has none; ``settled``: half
        the move budget)."""
        if jumps_only and self.flips is None:
            return
        w = self.weights
        if self.planar is None:  # θ in the box
            state = self.theta
            spread = np.sqrt(w @ (state - w @ state) ** 2)  # (6,) weighted std
            step = self.mh_scale * np.maximum(spread, 1e-3 * self.half)  # (6,) proposal std
        else:  # (x, y, ψ) on the table
            state = self.planar
            step = self.mh_scale * planar_step(state, w, self.table.translation_range)
        coef = np.ones(self.ll.shape[1])
        coef[-1] = phi  # π_φ: Π_{j<n} L_j · L_n^φ
        older = self.ll.shape[1] - self.screen  # touches scored in stage 2
        moved = None
        if self.move_budget is not None and older > 0:
            budget = self.move_budget // 2 if settled else self.move_budget
            moved = int(np.clip(budget // older, 1, self.K))
        for _ in range(steps):
            state, self.ll, accept = self.kernel.sweep(
                state, self.ll, coef, step, self._score, rng, jumps_only, moved
            )
            if not accept.any():
                continue
            if self.planar is None:
                self.theta = state
                self.poses[accept] = offsets_to_poses(self.prior, self.theta[accept])
            else:
                self.planar = state
                self.poses[accept] = self.table.poses(state[accept])
                self.theta[accept] = poses_to_offsets(self.prior, self.poses[accept], self.half)[0]
