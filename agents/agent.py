"""Touch agents: a TIQF pose estimator plus a rule that picks the next ray.

:class:`InfoGainAgent` picks the candidate with the largest one-step information gain (paper
§II-B); :class:`RandomAgent` picks a random candidate that hits the object at the estimate. Both
share the candidate sampler, the ray caster and the filter, so they differ only in the choice.

Episode protocol (Gymnasium loop)::

    agent.reset(obs, info)            # obs["prior_pose"]; info["task"] checked; filter restarted
    while ...:
        action = agent.act()          # (6,) [origin world m, direction]
        obs, reward, term, trunc, info = env.step(action)
        agent.observe(obs)            # adds obs["point"] if obs["contact"] == 1
        T_hat = agent.estimate        # (4, 4) T_world_object

Random phase and registration (paper §III: "we sample 3 measurements by random touches and begin
the registration process with the 4th touch"): while fewer than ``n_random_touches`` contacts are
known, the action is a random candidate that hits the estimated object and the estimate stays the
prior. The contact number ``n_random_touches + 1`` starts registration: that ``observe`` feeds all
contacts to :meth:`tiqf.TIQF.update`, so from then on the estimate is TIQF's over all contacts, and
every later contact is fed as it arrives. Touches that miss (``contact == 0``) add nothing and do
not count.

The action for contact ``n_random_touches + 1`` goes through the rule, but the lookahead of an
empty filter returns the prior for every candidate: all hits tie and the first (a random draw)
wins, so that touch is in effect random too; the paper does not say how it chose it.

Safeguards against misses (not in the paper; each can be switched off). Information gain prefers
touches near the silhouette of the *estimated* object, which miss the true one whenever the
estimate is off; a miss adds nothing to TIQF, and the next decision would pick a similar ray.

* ``min_incidence_cos`` = 0.3: a candidate hit meeting the surface at more than ~73° from its
  normal (grazing) counts as a miss.
* ``hit_offset`` = 0.01 m: a candidate counts as a hit only if the ray shifted 1 cm sideways in
  four directions hits too (:func:`agents.geometry.hypothetical_contacts`).
* ``random_after_miss`` = True: after a touch that missed, the next one is a random hit.

``hit_offset`` is checked lazily (:func:`agents.geometry.drop_edge_hits`). Not the default:
``pose_samples`` = K > 1 (:func:`agents.planner.expected_scores`, measured there).

Registration consistency (not in the paper): TIQF also weighs what the probe rays showed and the
prior's support (:meth:`TouchAgent.pose_penalty`; diagnosis and numbers in
:mod:`agents.consistency`). :mod:`agents.config` names the presets: ``"paper"`` switches every
safeguard and the consistency evidence off, ``"default"`` is what the agents do unless told.
"""

from __future__ import annotations

import numpy as np
import trimesh

from agents.base import BaseAgent, Decision, check_count
from agents.config import Configured, TouchAgentConfig
from agents.consistency import free_space_penalty, prior_support_penalty
from agents.geometry import RayCaster, drop_edge_hits, hypothetical_contacts
from agents.observation import Touch
from agents.planner import expected_scores, lookahead_scores, sample_poses
from agents.samples import even_samples
from agents.table_prior import ray_sampler
from agents.task import Task
from tiqf import TIQF
from tiqf.divergences import DIVERGENCES
from tiqf.measurement import tangent_basis

N_MODEL_POINTS = 20000
"""Surface samples of the mesh the filter uses for correspondences."""

MODEL_SEED = 0
"""Seed of those samples: fixed, never the agent's ``rng`` (a reused agent acts like a new one)."""

SIGMA0 = 1e4
"""Initial covariance scale of the filter, Σ0 = SIGMA0 · I4 (uninformative)."""


class TouchAgent(Configured, BaseAgent):
    """Shared machinery of the touch agents; subclasses implement :meth:`_choose`.

    Args:
        object_mesh: reference surface of the object in its own frame (m), e.g.
            ``env.unwrapped.object_mesh``. Copied, so the env's mesh is never modified.
        n_candidates: candidate rays per decision.
        n_random_touches: contacts gathered by random touches before registration starts.
        rng: the agent's only source of randomness (None: a fresh ``np.random.default_rng()``).
        config: the agent's settings (:class:`agents.config.TouchAgentConfig`; default: its
            defaults, the ``"default"`` preset at the paper's settings; :mod:`agents.config`
            builds them from a preset and the task).
        task: the task the agent is told (``info["task"]`` or a :class:`agents.task.Task`):
            the config's ``task``, so the filter's noise is the task's; checked at
            :meth:`reset`. None: the config's task, not checked.
        **settings: fields of :class:`agents.config.TouchAgentConfig` replacing ``config``'s
            (e.g. ``hit_offset=0.0``); ValueError names an unknown one.

    Attributes:
        config: the :class:`agents.config.TouchAgentConfig` in use.
        filter: the :class:`tiqf.TIQF` (built once, reset per episode).
        last_decision: the :class:`agents.base.Decision` of the last :meth:`act`: its
            ``points`` are the hypothetical contacts at the estimate (the InfoGainAgent
            applies ``hit_offset`` only to the best-scoring candidates, in score order, until
            one passes); ``scores`` are all −inf for a random choice.
        last_decide_ms: wall time of the last :meth:`act` (sampling, ray casting, lookahead,
            scoring), ms.
        last_update_ms: wall time of the TIQF update in the last :meth:`observe`, ms; NaN when
            that touch updated nothing (a miss, or still in the random phase).
    """

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        n_candidates: int = 500,
        n_random_touches: int = 3,
        rng: np.random.Generator | None = None,
        *,
        config: TouchAgentConfig | None = None,
        task: Task | dict | None = None,
        **settings,
    ) -> None:
        super().__init__(object_mesh, rng, task, n_candidates)
        self.n_random_touches = check_count("n_random_touches", n_random_touches, 0)
        self.config = TouchAgentConfig.from_kwargs(config, task=self.task, **settings)
        self._missed = False
        self.sampler = ray_sampler(self.mesh.bounds, self.task)  # above the table, if any
        self.caster = RayCaster(self.mesh)
        self.model_points, _ = even_samples(self.mesh, N_MODEL_POINTS, MODEL_SEED)  # (M, 3) m
        self.filter = TIQF(  # ρ = 8 σ² (tiqf.rho_from_noise, docs/math.md)
            self.model_points,
            np.eye(4),
            sigma0=SIGMA0,
            noise_std=self.config.noise_std,
            **({"penalty": self.pose_penalty} | self.config.tiqf_settings()),
        )
        self._contact_rays = np.empty((0, 6))  # rays that made the contacts (world)
        self._miss_rays = np.empty((0, 6))  # rays that touched nothing (world)

    # ------------------------------------------------------------------ episode protocol
    def _start(self, prior: np.ndarray) -> None:
        self.filter.reset(prior)
        self._contact_rays = np.empty((0, 6))
        self._miss_rays = np.empty((0, 6))
        self._missed = False

    def _decide(self) -> Decision:
        T = self.estimate
        rays = self.sampler.sample(T, self.n_candidates, self.rng)  # (C, 6)
        random_phase = len(self._points) < self.n_random_touches
        if random_phase or (self.config.random_after_miss and self._missed):
            hits = self._hits(rays, T)
            scores = np.full(len(rays), -np.inf)
            index = self._random_hit(hits)
        else:
            scores, hits, index = self._choose(rays, T)
        return Decision(rays, scores, index, hits)

    def _update(self, ray: np.ndarray, touch: Touch) -> bool:
        """Keep the ray; from contact ``n_random_touches + 1`` on, register with TIQF (the
        first time all contacts, then the new one)."""
        if not touch.contact:
            if np.isfinite(ray).all():
                self._miss_rays = np.vstack([self._miss_rays, ray])
            self._missed = True
            return False
        k = len(self._points)  # with this contact
        contact_rays = self._contact_rays
        self._contact_rays = np.vstack([contact_rays, ray])
        if k > self.n_random_touches:
            new = self._points if k == self.n_random_touches + 1 else touch.point[None]
            try:
                self.filter.update(new)  # transactional: raises with the filter unchanged
            except BaseException:
                self._contact_rays = contact_rays
                raise
        self._missed = False
        return k > self.n_random_touches

    def pose_penalty(self, poses: np.ndarray) -> np.ndarray:
        """TIQF's ``penalty`` (K,) m² of hypotheses (K, 4, 4): :meth:`free_space_penalty` (if
        ``free_space_margin``) + :func:`agents.consistency.prior_support_penalty` (if
        ``prior_max_deg``; 1 m² beyond ``prior_max_deg`` from the prior's rotation)."""
        penalty = np.zeros(len(poses))
        if self.config.free_space_margin is not None:
            penalty += self.free_space_penalty(poses)
        if self.config.prior_max_deg is not None and self._prior is not None:
            penalty += prior_support_penalty(self._prior, poses, self.config.prior_max_deg)
        return penalty

    def free_space_penalty(self, poses: np.ndarray) -> np.ndarray:
        """:func:`agents.consistency.free_space_penalty` (K,) m² of poses (K, 4, 4) against this
        episode's contacts and missed rays, tolerance ``free_space_margin`` (m)."""
        args = (self._points, self._contact_rays, self._miss_rays, self.config.free_space_margin)
        return free_space_penalty(self.caster, poses, *args)

    # ------------------------------------------------------------------ state
    def _current_estimate(self) -> np.ndarray:
        """The prior until registration starts, then TIQF's."""
        return self.filter.pose if self.registering else self._prior.copy()

    def rotation_covariance(self) -> np.ndarray:
        """(3, 3) rad² covariance of the body-frame rotation error log(R̂ᵀ R): 4 Bᵀ Σ̄ B (the
        rotation vector is twice the tangent δ of x̄ ⊗ [1, δ]); Σ0's before registration."""
        B = tangent_basis(self.filter.mean)  # (4, 3)
        return 4.0 * B.T @ self.filter.cov @ B

    @property
    def registering(self) -> bool:
        """True once registration has started (the filter holds this episode's contacts)."""
        return len(self._points) > self.n_random_touches

    # ------------------------------------------------------------------ choice rules
    def _choose(self, rays: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Scores (C,), hypothetical contacts (C, 3) (NaN = miss) and the chosen index for the
        candidate rays (C, 6) and the estimate T (4, 4)."""
        raise NotImplementedError

    def _hits(self, rays: np.ndarray, T: np.ndarray) -> np.ndarray:
        """Hypothetical contacts (C, 3) at the estimate with the miss safeguards (NaN = miss)."""
        cfg = self.config
        return hypothetical_contacts(self.caster, rays, T, cfg.min_incidence_cos, cfg.hit_offset)

    def _random_hit(self, hits: np.ndarray) -> int:
        """A uniformly random candidate that hits the estimate (any candidate if none hits)."""
        hit = np.flatnonzero(np.isfinite(hits).all(axis=1))
        pool = hit if hit.size else np.arange(len(hits))
        return int(pool[self.rng.integers(len(pool))])


class InfoGainAgent(TouchAgent):
    """TIQF + one-step lookahead with an information-gain ``criterion`` (a key of ``DIVERGENCES``).

    See :class:`TouchAgent` for the other arguments.
    """

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        criterion: str = "kl",
        n_candidates: int = 500,
        n_random_touches: int = 3,
        rng: np.random.Generator | None = None,
        **kwargs,
    ) -> None:
        if criterion not in DIVERGENCES:
            raise ValueError(f"criterion must be one of {sorted(DIVERGENCES)}, got {criterion!r}")
        super().__init__(object_mesh, n_candidates, n_random_touches, rng, **kwargs)
        self.criterion = criterion

    def _choose(self, rays: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        if self.config.pose_samples == 1:  # the paper's point prediction at the estimate
            hits = hypothetical_contacts(self.caster, rays, T, self.config.min_incidence_cos)
            scores = lookahead_scores(self.filter, hits, self.criterion)
            drop_edge_hits(self.caster, rays, T, hits, scores, self.config.hit_offset)
        else:  # expectation over poses drawn from the belief (module docstring)
            cfg = self.config
            poses = sample_poses(self.filter, cfg.pose_samples, self.rng, cfg.pose_inflation)
            scores, _ = expected_scores(
                self.filter, self.caster, rays, poses, self.criterion, self.config.min_incidence_cos
            )
            hits, _ = self.caster.cast(rays, T)
            hits[~np.isfinite(scores)] = np.nan
        if not np.isfinite(scores).any():  # nothing hits the estimate: any ray is as good
            hits = self._hits(rays, T)
            return scores, hits, self._random_hit(hits)
        return scores, hits, int(np.argmax(scores))  # first maximum: deterministic ties


class RandomAgent(TouchAgent):
    """TIQF + a uniformly random candidate that hits the object at the estimate (baseline).

    See :class:`TouchAgent` for the arguments (``rng`` second, as in ``RandomAgent(mesh, rng)``).
    """

    criterion = "random"

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        rng: np.random.Generator | None = None,
        n_candidates: int = 500,
        n_random_touches: int = 3,
        **kwargs,
    ) -> None:
        super().__init__(object_mesh, n_candidates, n_random_touches, rng, **kwargs)

    def _choose(self, rays: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        hits = self._hits(rays, T)
        return np.full(len(hits), -np.inf), hits, self._random_hit(hits)
