"""The ``mi`` agent: a pose-hypothesis belief, touches chosen by expected information.

Per episode (same protocol as :class:`agents.agent.TouchAgent`)::

    agent.reset(obs, info)      # K hypotheses from the prior's support about obs["prior_pose"]
    action = agent.act()        # the candidate ray of largest I(Z; K) (agents.information)
    agent.observe(obs)          # every touch reweighs the belief: contact point, normal, or miss
    T_hat = agent.estimate      # the belief's best pose, refined by TIQF on the contacts

* Belief: :class:`agents.belief.PoseBelief` (misses and free space count from the first touch on,
  so there is no random phase).
* Candidates (:meth:`BeliefAgent._candidates`): the box-face rays of
  :class:`agents.candidates.BoxRaySampler`, one per hypothesis drawn by weight, so they aim
  where the object may be; the pool is those that robustly hit their own hypothesis.
* Choice ``"mi"``: the outcome each of ``n_plan`` hypotheses (systematic draws by weight)
  predicts on each pooled candidate comes from one embree call; the ray of largest I(Z; K) wins
  (first maximum). Choice ``"random"`` (agent ``mi_random``): a uniform draw from the same pool,
  so the report separates what the belief gives from what the choice of touch gives.
* Estimate: the posterior mean of the best mode (:meth:`agents.belief.PoseBelief.mode_mean`;
  ``estimator="best"``: the hypothesis of highest likelihood); once ``min_tiqf_points`` contacts
  are known, TIQF (no restarts: the belief already chose the basin) re-registers all contacts
  from it, and the estimate is whichever of the two has more of the belief's mass within
  ``confidence_radius`` (the posterior probability of a success; ``estimate_by="likelihood"``:
  whichever the posterior density prefers, which picked likelihood peaks 8 mm off the belief's
  mass on the global block). Once the belief has collapsed (its estimate held ``converged_at``
  of the mass at the previous touch), a local scaling series on the log posterior
  (``polish_estimate`` poses per scale, :meth:`BeliefAgent._polish`, docs/math.md §5.3b)
  replaces the estimate when it finds a pose 1 nat more likely; the belief is not changed.
* How sure (:attr:`BeliefAgent.confidence`, :attr:`BeliefAgent.converged`): the belief's
  posterior mass within ``confidence_radius`` (1 cm) of the estimate, by ADD (ADD-S with
  ``confidence_metric="adi"``); ``converged`` once it reaches ``converged_at`` (0.9). A wrong
  pose that every hypothesis agrees on still reads as converged: the rule flags a belief split
  between modes or spread wider than the radius, not a wrong collapse.
"""

from __future__ import annotations

import copy

import numpy as np
import trimesh

from agents.base import BaseAgent, Decision
from agents.belief import PoseBelief, SensorModel, tip_travel
from agents.belief_moves import MoveKernel
from agents.candidates import SurfaceAim
from agents.config import MIN_INCIDENCE_COS, BeliefAgentConfig, Configured
from agents.geometry import RayCaster, hypothetical_contacts
from agents.information import touch_information
from agents.mode_search import POLISH_GAIN, ModeSearch, polish_pose
from agents.observation import Touch
from agents.plan_check import checked_scores
from agents.plan_modes import MODE_POINTS_STRIDE, mode_score, plan_modes
from agents.resampling import systematic
from agents.samples import even_samples
from agents.table_prior import TablePrior, ray_sampler
from agents.task import Task
from tiqf import TIQF

CHOICES = ("mi", "random")


class BeliefAgent(Configured, BaseAgent):
    """Pose-hypothesis belief + expected-information (or random) touches + TIQF refinement.

    Args:
        object_mesh: the object's reference surface, object frame (m).
        choice: ``"mi"`` (expected information) or ``"random"`` (a random hit at the estimate).
        rng: the agent's only source of randomness (None: a fresh generator).
        n_candidates: candidate rays per decision.
        config: the agent's settings (:class:`agents.config.BeliefAgentConfig`; default: its
            defaults).
        task: the task the agent is told (``info["task"]`` or a :class:`agents.task.Task`):
            the config's ``task``, so its noise, tip radius and prior support are the task's;
            checked at :meth:`reset`. None: the config's task, not checked.
        **settings: fields of :class:`agents.config.BeliefAgentConfig` replacing ``config``'s
            (e.g. ``n_hypotheses=200``); ValueError names an unknown one.

    Attributes:
        config: the :class:`agents.config.BeliefAgentConfig` in use.
        last_decision: the :class:`agents.base.Decision` of the last :meth:`act` (no
            hypothetical contacts: ``points`` is None).
    """

    requires_action = True

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        choice: str = "mi",
        rng: np.random.Generator | None = None,
        n_candidates: int = 500,
        *,
        config: BeliefAgentConfig | None = None,
        task: Task | dict | None = None,
        **settings,
    ) -> None:
        if choice not in CHOICES:
            raise ValueError(f"choice must be one of {CHOICES}, got {choice!r}")
        super().__init__(object_mesh, rng, task, n_candidates)
        self.config = cfg = BeliefAgentConfig.from_kwargs(config, task=self.task, **settings)
        self.table_prior = TablePrior.from_task(self.task)  # the table task's planar prior
        self.criterion = "mi" if choice == "mi" else "mi_random"
        self.choice = choice
        self.sensor = SensorModel(
            noise_std=float(cfg.noise_std),
            tip_radius=float(cfg.tip_radius),
            normal_outlier=float(cfg.normal_outlier),
            floor=None if self.table_prior is None else self.table_prior.height,  # the table top
        )
        self.caster = RayCaster(self.mesh)
        self.sampler = ray_sampler(self.mesh.bounds, self.task)  # above the table, if any
        self.belief = PoseBelief(
            self.caster,
            self.sensor,
            cfg.n_hypotheses,
            translation_range=float(cfg.translation_range),
            rotation_range=float(np.deg2rad(cfg.rotation_range_deg)),
            **cfg.belief_kwargs,
        )
        self.searcher = None
        if cfg.mode_search:
            pairs = cfg.mode_search_pairs
            self.searcher = ModeSearch(cfg.mode_search, polish=cfg.mode_polish, pair_share=pairs)
        surface = self.belief.surface
        self._surface_aim = (
            SurfaceAim(surface.points, surface.normals) if cfg.surface_share > 0.0 else None
        )
        self.reseeds = 0  # modes the search added this episode (diagnostic)
        model_points, _ = even_samples(self.mesh, cfg.n_model_points, 0)
        self._centroid = model_points.mean(axis=0)  # (3,) object frame, m
        self.filter = TIQF(model_points, np.eye(4), noise_std=cfg.noise_std, restarts=0)
        self._estimate: np.ndarray | None = None
        self._confidence = 0.0
        self._held = False  # the belief's own estimate had converged_at of its mass (last touch)
        self._polished: np.ndarray | None = None  # the last polished estimate (4, 4) kept

    # ------------------------------------------------------------------ episode protocol
    def _start(self, prior: np.ndarray) -> None:
        self.belief.reset(prior, self.rng, self.table_prior)
        self._estimate = prior
        self._confidence = self._confidence_of(prior)
        self._held, self._polished = self.converged, None
        self.reseeds = 0

    def _decide(self) -> Decision:
        T = self.estimate
        rays, hit = self._candidates(T)
        if self.choice == "mi" and self._searching():
            extra = self._search_rays(self.n_candidates // 2)
            rays, hit = np.vstack([rays, extra]), np.append(hit, np.ones(len(extra), bool))
        pool = np.flatnonzero(hit) if hit.any() else np.arange(len(rays))
        scores = np.full(len(rays), -np.inf)
        if self.choice == "mi":
            scores[pool] = self.information(rays[pool])
            if self.config.plan_check and self.belief.contact.any():
                scores = self._checked(rays, scores)
            index = int(np.argmax(scores))  # first maximum: deterministic ties
        else:
            index = int(pool[self.rng.integers(len(pool))])
        return Decision(rays, scores, index)

    def _candidates(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate rays (C, 6) and which of them are in the pool (C,) bool: rays that hit their
        box's pose robustly (cos θ >= :data:`agents.config.MIN_INCIDENCE_COS`, and ``hit_offset``
        sideways in four directions).

        ``aim="estimate"``: every box at the estimate T (as the paper agents). ``aim="belief"``:
        ray i through the box of a hypothesis drawn by weight (systematic draws), so the rays go
        where the object may be, not only where the estimate says (a small object far from the
        estimate is otherwise missed by most rays)."""
        C = self.n_candidates
        if self.config.aim == "estimate":
            rays = self.sampler.sample(T, C, self.rng)  # (C, 6)
            offset = self.config.hit_offset
            hits = hypothetical_contacts(self.caster, rays, T, MIN_INCIDENCE_COS, offset)
            return rays, np.isfinite(hits[:, 0])
        pick = systematic(self.belief.weights, C, self.rng)
        poses = self.belief.poses[pick]
        rays, o_obj, d_obj = self.sampler.sample_at(poses, self.rng)
        if self._aiming_at_surface():  # some aimed at surface samples (surface_share)
            share, aim = self.config.surface_share, self._surface_aim
            rays, o_obj, d_obj = aim.apply(self.sampler, poses, rays, o_obj, d_obj, share, self.rng)
        offset = self.config.hit_offset
        return rays, self.caster.robust_hits_object_frame(o_obj, d_obj, offset, MIN_INCIDENCE_COS)

    def _aiming_at_surface(self) -> bool:
        """Whether a share of the candidates aims at surface samples now (``surface_share``,
        ``surface_from``)."""
        if self._surface_aim is None:
            return False
        return self.config.surface_from == "start" or bool(self.belief.contact.any())

    def _searching(self) -> bool:
        """Whether the object is still to be found: ``search="hit"`` and no contact yet."""
        return self.config.search == "hit" and not self.belief.contact.any()

    def _search_rays(self, n: int) -> np.ndarray:
        """(n, 6) rays along ±x, ±y, ±z (world) through the centroids of hypotheses drawn by
        weight, from up to 0.25 m before them (inside the workspace, |x| <= 0.5 m): parallel rays
        sweep disjoint tubes, so each miss rules out fresh mass."""
        b = self.belief
        pick = systematic(b.weights, n, self.rng)
        centre = b.poses[pick, :3, :3] @ self._centroid + b.poses[pick, :3, 3]  # (n, 3) world
        axis = self.rng.integers(6, size=n)
        if self.table_prior is not None:  # the table blocks rays from below: +z -> -z
            axis = np.where(axis == 2, 5, axis)
        u = np.zeros((n, 3))
        u[np.arange(n), axis % 3] = np.where(axis < 3, 1.0, -1.0)  # unit world axis
        room = 0.5 - 1e-3 + np.sum(centre * u, axis=1)  # to the workspace's face behind
        back = np.clip(room, 0.0, 0.25)  # metres from the origin to the centroid
        origin = np.clip(centre - back[:, None] * u, -0.499, 0.499)  # inside the workspace
        return np.hstack([origin, u])

    def information(self, rays: np.ndarray) -> np.ndarray:
        """I(Z; K) (C,) nats of candidate rays (C, 6) over ``n_plan`` hypotheses drawn by weight
        (``n_plan_search`` before the first contact: each hits only a few per cent of them);
        with ``search="hit"`` and no contact yet, the probability of a contact instead (a
        wide prior: I(Z; K) then prefers rays that would tell apart the few hypotheses they hit
        over rays likely to hit; measured, a small object went untouched for 20 touches)."""
        b = self.belief
        w = b.weights
        n_plan = self.config.n_plan if b.contact.any() else self.config.n_plan_search
        if b.K > n_plan:  # systematic draws by weight: equal weights, duplicates add up
            pick = systematic(w, n_plan, self.rng)
            poses, w = b.poses[pick], np.full(n_plan, 1.0 / n_plan)
        else:
            poses = b.poses
        along, hit = self._planning_travel(rays, poses)
        if self.config.search == "hit" and not b.contact.any():
            return w @ hit  # P(contact) (C,): until the object is found, find it
        sigma = self.config.plan_sigma * self.sensor.std
        full = touch_information(along, w, sigma)
        if not b.contact.any():
            return full
        return mode_score(  # I(Z; C) + β I(Z; K | C) (agents.plan_modes)
            full,
            self._modes(poses),
            w,
            lambda i: touch_information(along[i], w[i], sigma),
            self.config.plan_within,
        )

    def _planning_travel(self, rays: np.ndarray, poses: np.ndarray):
        """(P, C) the predicted travel (m, NaN: a miss) of poses (P, 4, 4) on rays (C, 6) in the
        coordinate the planner compares, and (P, C) which of them hit. The likelihood sees a
        contact's distance from each surface, i.e. a shift along the ray times cos θ: the
        travel is scaled by the mean cos θ of the ray's hits."""
        sensor = self.sensor
        travel, cos_inc = tip_travel(self.caster, rays, poses, sensor.tip_radius, sensor.floor)
        hit = np.isfinite(travel)
        cos_ray = np.where(hit, cos_inc, 0.0).sum(axis=0) / np.maximum(hit.sum(axis=0), 1)
        return travel * cos_ray, hit

    def _modes(self, poses: np.ndarray) -> np.ndarray | None:
        """(P,) the modes of planning poses (P, 4, 4) (:func:`agents.plan_modes.plan_modes`),
        None when ``plan_within`` = 1 (not needed)."""
        if self.config.plan_within == 1.0:
            return None
        points = self.belief.surface.points[::MODE_POINTS_STRIDE]
        return plan_modes(poses, points, self.config.plan_mode_radius)

    def _checked(self, rays: np.ndarray, scores: np.ndarray) -> np.ndarray:
        """(C,) scores: the best ``plan_check`` of ``scores`` (C,) by I(Z; K) re-scored with the
        update's likelihood, by information or by the ADD risk removed
        (:func:`agents.plan_check.checked_scores`), −inf for the others."""
        return checked_scores(self, rays, scores, self._modes)

    def _update(self, ray: np.ndarray, touch: Touch) -> bool:
        """Update the belief with the touch just made; refine the estimate with TIQF."""
        self.belief.update(ray, touch.contact, touch.point, touch.normal, self.rng)
        if self.searcher is not None:
            mode = self.searcher.find(self.belief, self.rng, twins_only=self._held)
            if mode is not None:
                self.reseeds += self.belief.transplant(mode, self.rng) > 0
        settled = self._held  # before this touch's estimate
        estimate, confidence = self._refine()
        if confidence is None:
            confidence = self._confidence_of(estimate)
        self._held = confidence >= self.config.converged_at  # the belief's collapse, unpolished
        if settled and self.config.polish_estimate:
            estimate, confidence = self._polish(estimate, confidence)
        self._estimate, self._confidence = estimate, confidence
        return True

    def _polish(self, estimate: np.ndarray, confidence: float):
        """The polished pose (:func:`agents.mode_search.polish_pose`, ``polish_estimate``
        poses per scale) and its confidence, when its log posterior beats the estimate (4, 4)'s
        by :data:`agents.mode_search.POLISH_GAIN`; else the estimate and ``confidence`` as they
        are. The series starts from whichever of the belief's best hypothesis and the last
        polished estimate kept has the higher log posterior (a warm start: the belief does not
        hold the polished pose, so each touch would otherwise climb to it again). The belief is
        not changed."""
        if len(self._points) < 3:
            return estimate, confidence
        b = self.belief
        starts = [b.best()] + ([] if self._polished is None else [self._polished])
        lps = b.log_posterior(np.stack([estimate, *starts]))  # one call: each scores every touch
        k = int(np.argmax(lps[1:]))
        pose, lp = polish_pose(b, starts[k], self.rng, self.config.polish_estimate, lps[1 + k])
        reference = lps[0]
        self._polished = pose if lp > reference + POLISH_GAIN else None
        if self._polished is None:
            return estimate, confidence
        return pose, self._confidence_of(pose)

    def _checkpoint(self):
        """Put back the belief (its arrays copied), the generator, the estimate, the collapse
        flag, the kept polished pose and the reseed count as they are now, if the update raises
        (``observe`` is transactional)."""
        belief = {k: _copied(v) for k, v in vars(self.belief).items()}
        rng_state = self.rng.bit_generator.state
        mine = (self._estimate, self._confidence, self._held, self._polished, self.reseeds)

        def restore() -> None:
            vars(self.belief).clear()
            vars(self.belief).update(belief)
            self.rng.bit_generator.state = rng_state
            self._estimate, self._confidence, self._held, self._polished, self.reseeds = mine

        return restore

    def _refine(self) -> tuple[np.ndarray, float | None]:
        """The belief's best mode's mean, or TIQF's registration from it (module docstring),
        and its confidence when that was computed on the way (None: not)."""
        if len(self._points) == 0:
            return self.belief.prior.copy(), None  # nothing touched: the support's centre
        best = self.belief.best() if self.config.estimator == "best" else self.belief.mode_mean()
        best = self.belief.project(best[None])[0]  # on the table task: on the table
        if len(self._points) < self.config.min_tiqf_points:
            return best, None
        self.filter.reset(best)
        refined = self.belief.project(self.filter.update(self._points)[None])[0]
        if self.config.estimate_by == "mass":  # P(ADD < radius) under the belief, each pose
            score = [self._confidence_of(best), self._confidence_of(refined)]
            return (refined, score[1]) if score[1] > score[0] else (best, score[0])
        score = self.belief.log_posterior(np.stack([best, refined]))
        return (refined if score[1] > score[0] else best), None

    # ------------------------------------------------------------------ state
    def _current_estimate(self) -> np.ndarray:
        return self._estimate.copy()

    @property
    def confidence(self) -> float:
        """How sure the agent is, in [0, 1]: the belief's posterior mass of poses within
        ``confidence_radius`` (m) of the estimate by ``confidence_metric``
        (:meth:`agents.belief.PoseBelief.confidence`). ADD ignores symmetries: on a symmetric
        object the mass spread along the symmetry makes it low even when the estimate is right
        by ADD-S; ``confidence_metric="adi"`` counts such poses as the same."""
        return float(self._confidence)

    def _confidence_of(self, T: np.ndarray) -> float:
        """The belief's mass within ``confidence_radius`` of T (4, 4) by ``confidence_metric``."""
        symmetric = self.config.confidence_metric == "adi"
        return self.belief.confidence(T, self.config.confidence_radius, symmetric)

    @property
    def converged(self) -> bool:
        """``confidence >= converged_at``: the agent's own "I know the pose to about
        ``confidence_radius``" (False before any touch)."""
        return self._confidence >= self.config.converged_at

    def rotation_covariance(self) -> np.ndarray:
        """(3, 3) covariance (rad²) of the body-frame rotation error vector log(R̂ᵀ R) about the
        estimate, from the belief's hypotheses."""
        return self.belief.rotation_covariance(self.estimate)


def _copied(value):
    """``value`` as a snapshot: arrays and lists copied, the move kernel's counters too; shared
    read-only parts (the ray caster, the surface, the sensor) as they are."""
    if isinstance(value, np.ndarray | list | dict):
        return value.copy()
    if isinstance(value, MoveKernel):
        return copy.copy(value)
    return value
