"""The agents' settings: :class:`TouchAgentConfig` (the paper's agents) and
:class:`BeliefAgentConfig` (``mi``, ``mi_random``), with thresholds derived from the env's settings;
the paper agents' named presets are in :mod:`agents.presets`.

Thresholds that depend on the experiment are derived from the task the agent is told
(:class:`agents.task.Task`, the env's ``info["task"]``), never fixed for the paper's: the
free-space tolerance is 3 σ (``noise_std``) and the prior's rotation support is twice the task's
per-axis range (the farthest rotation of an xyz Euler box of half width a is
below 2a: 52° for a = 30°, 78° for 45°). With the paper's settings these are the values the
agents used before presets existed (15 mm, 60°), so ``"default"`` rows are unchanged.

Both configs embed the task (their ``task`` field, :class:`agents.task.Task`: one source) and read
the noise, the tip radius and the prior's support from it (properties under the old field names,
:data:`TASK_SETTINGS`). The belief agents (``mi``, ``mi_random``,
:class:`agents.belief_agent.BeliefAgent`) have no preset-specific knobs.
"""

from __future__ import annotations

import inspect
import numbers
from dataclasses import dataclass, field, fields, replace

from agents.checks import bad_value, check_integers, check_reals
from agents.table_prior import support_translation_range
from agents.task import Task
from tiqf import TIQF

MIN_INCIDENCE_COS = 0.3
"""cos θ below which a hit meets the surface too obliquely to count (θ > ~73° from the normal):
the default preset's ``min_incidence_cos`` and the belief agents' candidate pool."""

DEFAULT_TIQF_KWARGS = {"restarts": 18, "restart_deg": 45.0, "prune_after": 15}
"""TIQF settings of the agents beyond TIQF's defaults: restart rings at 15°, 30°, 45°; 15 iterations
before pruning (see :mod:`agents.consistency`); ``tiqf_kwargs`` overrides them."""

TIQF_OWN_DEFAULTS = {
    k: inspect.signature(TIQF.__init__).parameters[k].default for k in DEFAULT_TIQF_KWARGS
}  # TIQF's own restart settings, replacing the agents' (paper preset)


TASK_SETTINGS = {
    "noise_std": "noise_std",
    "tip_radius": "tip_radius",
    "translation_range": "prior_translation_range",
    "rotation_range_deg": "prior_rotation_range_deg",
}
"""Settings the agent configs read from their ``task`` (:class:`agents.task.Task`, the one
source), by their old config names -> the Task field: they are properties of the configs now,
and giving one as a setting is a ValueError saying to change the task instead."""


class _Settings:
    """``from_kwargs`` and the task's settings for the agents' configuration dataclasses (each
    has a ``task`` field: the :class:`agents.task.Task` the agent is told)."""

    def __new__(cls, *args, **kwargs):
        check_no_task_settings(cls.__name__, kwargs)  # the advice, not a bare TypeError
        return super().__new__(cls)

    @classmethod
    def from_kwargs(cls, config=None, **kwargs):
        """``config`` (default: the defaults) with the fields in ``kwargs`` replaced (``task``:
        a Task or the env's ``info["task"]`` dict; None keeps the config's); ValueError naming
        any keyword that is not a field."""
        if "task" in kwargs and kwargs["task"] is None:
            del kwargs["task"]
        names = {f.name for f in fields(cls)}
        check_no_task_settings(cls.__name__, kwargs)
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} settings {unknown}; expected {sorted(names)}")
        base = {f.name: getattr(config, f.name) for f in fields(config)} if config else {}
        if "task" in kwargs:
            kwargs["task"] = Task.from_info(kwargs["task"])
        return cls(**(base | kwargs))

    @property
    def noise_std(self) -> float:
        """Contact noise std per axis (m): the task's ``noise_std``."""
        return self.task.noise_std

    def _check_task(self) -> None:
        if not isinstance(self.task, Task):
            raise bad_value("task", self.task, "an agents.task.Task (Task.from_info(info['task']))")


def check_no_task_settings(owner: str, settings) -> None:
    """ValueError if ``settings`` (names) holds one of :data:`TASK_SETTINGS`: those are the
    task's, changed by building with another task."""
    given = sorted(set(settings) & set(TASK_SETTINGS))
    if given:
        advice = ", ".join(f"{TASK_SETTINGS[k]}=..." for k in given)
        raise ValueError(
            f"{given} of {owner} are settings of the task the agent is told (agents.task.Task): "
            f"build it with task=dataclasses.replace(task, {advice}) (agent.replace(task=...))"
        )


class Configured:
    """Base of the agents that keep their settings in a frozen ``config`` dataclass.

    Settings are read when the agent is built (hypothesis counts, filters, samplers), so an agent
    never changes them afterwards: ``agent.n_plan = 16`` (an attribute nothing reads) and
    ``agent.config = ...`` (ignored for every setting read at construction) raise
    AttributeError; :meth:`replace` builds a new agent with the changes instead.
    """

    def __new__(cls, *args, **kwargs):
        agent = super().__new__(cls)
        agent.__dict__["_init"] = (args, kwargs)  # the constructor call, for replace()
        return agent

    def __setattr__(self, name: str, value) -> None:
        config = self.__dict__.get("config")
        if config is not None and name == "config":
            raise AttributeError(
                f"{type(self).__name__}.config is fixed when the agent is built: use "
                "agent = agent.replace(field=...)"
            )
        if config is not None and name in TASK_SETTINGS and name not in self.__dict__:
            check_no_task_settings(type(self).__name__, (name,))
        if config is not None and name not in self.__dict__ and name in _field_names(config):
            raise AttributeError(
                f"{name!r} is a setting of {type(self).__name__}.config ({type(config).__name__}, "
                f"frozen): use agent = agent.replace({name}=...)"
            )
        super().__setattr__(name, value)

    def replace(self, **changes):
        """A new agent of this class built as this one was, with ``changes``: fields of its
        config and constructor arguments (e.g. ``n_candidates``); the same generator and task.
        ValueError names an unknown change."""
        cls = type(self)
        args, kwargs = self.__dict__["_init"]
        bound = inspect.signature(cls.__init__).bind(self, *args, **kwargs).arguments
        bound.pop("self")
        extra = bound.pop(_var_keyword(cls.__init__), {})
        check_no_task_settings(cls.__name__, changes)
        names = _field_names(self.config) - {"task"}  # the task: a constructor argument
        own = {k: v for k, v in changes.items() if k not in names}
        params = set(inspect.signature(cls.__init__).parameters) | {"task"}  # every agent's
        unknown = sorted(set(own) - params - {"self"})
        if unknown:
            raise ValueError(f"unknown {cls.__name__} settings {unknown}")
        config = replace(self.config, **{k: v for k, v in changes.items() if k in names})
        rest = {k: v for k, v in extra.items() if k not in names}
        return cls(**(bound | rest | own | {"config": config}))


def _var_keyword(function) -> str:
    """The name of ``function``'s ``**kwargs`` parameter ("" if none)."""
    kinds = inspect.signature(function).parameters.items()
    return next((n for n, p in kinds if p.kind is inspect.Parameter.VAR_KEYWORD), "")


def _field_names(config) -> frozenset[str]:
    return frozenset(f.name for f in fields(config))


@dataclass(frozen=True)
class TouchAgentConfig(_Settings):
    """Every setting of the paper agents (:class:`agents.agent.TouchAgent`) besides the candidate
    and random-touch counts; the defaults are the ``"default"`` preset at the paper's settings.

    Attributes:
        task: the task the agent is told (:class:`agents.task.Task`); ``noise_std`` (a property)
            is its contact noise (m per axis), the filter's ρ = 8σ² (tiqf.rho_from_noise).
        min_incidence_cos, hit_offset (m), random_after_miss: the safeguards against misses
            (:mod:`agents.agent`); 0, 0, False: none.
        free_space_margin: tolerance (m) of the free-space penalty
            (:func:`agents.consistency.free_space_penalty`); None: no penalty.
        prior_max_deg: support of the prior's rotation (deg) for the prior-support penalty;
            None: off.
        pose_samples: 1 = the paper's hypothetical touch at the estimate; K > 1 = the gain averaged
            over the estimate and K - 1 poses drawn from the belief (not the default, see
            :func:`agents.planner.expected_scores`); pose_inflation: variance factor of the draws.
        tiqf_kwargs: keyword arguments of :class:`tiqf.TIQF`, over :data:`DEFAULT_TIQF_KWARGS`.
    """

    task: Task = field(default_factory=Task)
    min_incidence_cos: float = MIN_INCIDENCE_COS
    hit_offset: float = 0.01
    random_after_miss: bool = True
    free_space_margin: float | None = 0.015
    prior_max_deg: float | None = 60.0
    pose_samples: int = 1
    pose_inflation: float = 4.0
    tiqf_kwargs: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_task()
        check_reals(self, ("pose_inflation",), strict=True)
        check_reals(self, ("hit_offset",), strict=False)
        check_reals(self, ("free_space_margin", "prior_max_deg"), strict=True, none_ok=True)
        check_integers(self, {"pose_samples": 1})
        ok = isinstance(self.min_incidence_cos, numbers.Real)
        if not (ok and -1.0 <= self.min_incidence_cos < 1.0):
            raise bad_value("min_incidence_cos", self.min_incidence_cos, "in [-1, 1)")
        if not isinstance(self.tiqf_kwargs, dict):
            raise bad_value("tiqf_kwargs", self.tiqf_kwargs, "a dict of tiqf.TIQF arguments")

    def tiqf_settings(self) -> dict:
        """The restart settings given to :class:`tiqf.TIQF`: the agents' over TIQF's own."""
        return DEFAULT_TIQF_KWARGS | self.tiqf_kwargs


_BELIEF_CHOICES = {
    "surface_from": ("start", "contact"),
    "estimator": ("mean", "best"),
    "estimate_by": ("mass", "likelihood"),
    "confidence_metric": ("add", "adi"),
    "search": ("hit", "info"),
    "aim": ("belief", "estimate"),
    "plan_check_score": ("information", "risk"),
}
"""The string settings of :class:`BeliefAgentConfig` and their choices."""


@dataclass(frozen=True)
class BeliefAgentConfig(_Settings):
    """Every setting of the belief agents (:class:`agents.belief_agent.BeliefAgent`) besides the
    choice rule and the candidate count; the defaults are the measured best at the paper's
    settings (README, Current limits).

    Attributes:
        task: the task the agent is told (:class:`agents.task.Task`); the properties
            ``noise_std`` and ``tip_radius`` (m) are its, ``translation_range`` and
            ``rotation_range_deg`` the prior's support derived from it (m, deg per Euler axis:
            its ``prior_translation_range``, with the table's heights on the table task, and
            ``prior_rotation_range_deg``).
        n_hypotheses: K, hypotheses of the belief; n_plan: hypotheses scored per decision;
            n_plan_search: the same before the first contact (a ray hits a few per cent of a
            wide prior's hypotheses, so P(contact) needs more of them).
        min_tiqf_points: contacts before TIQF refines the belief's best pose.
        estimator: ``"mean"`` (posterior mean of the best mode) or ``"best"`` (the best hypothesis).
        estimate_by: how the estimate is chosen between that pose and TIQF's refinement of it:
            ``"mass"`` (the belief's mass within ``confidence_radius``) or ``"likelihood"``.
        plan_sigma: factor on the sensor's noise in the planning outcome bins.
        plan_within: β, the weight of the information *within* a mode of the planning
            hypotheses against the information between modes once the object is touched
            (:mod:`agents.plan_modes`: I(Z; C) + β I(Z; K | C); 1: I(Z; K) as it is);
            plan_mode_radius: the modes' ADD radius (m).
        hit_offset: sideways check of the candidate pool (m); :func:`agents.agent_settings`
            sets 0 on the table task (:data:`agents.TABLE_HIT_OFFSET`).
        aim: where the candidates aim: ``"belief"`` (its hypotheses) or ``"estimate"``.
        surface_share: with ``aim="belief"``, the share of candidates aimed at a surface
            sample of their hypothesis rather than a face of its box
            (:class:`agents.candidates.SurfaceAim`; 0: none, every candidate on a box face);
            surface_from: from when: ``"contact"`` (once the belief holds a contact, the
            default: before it, box faces find the object sooner) or ``"start"``.
        n_model_points: surface samples for TIQF's correspondences (fixed seed 0).
        search: ``"info"`` (I(Z; K) from the first touch) or ``"hit"`` (until the first
            contact, the ray most likely to touch, among extra axis-parallel search rays).
        normal_outlier: share of measured normals the belief's vMF term cannot explain
            (:class:`agents.touch_model.SensorModel`).
        confidence_radius: ADD radius (m) of the agent's ``confidence`` (posterior mass of
            the poses that close to the estimate); converged_at: the confidence from which the
            agent reports ``converged``; confidence_metric: ``"add"``, or ``"adi"`` (ADD-S) for
            symmetric objects.
        mode_search: point-pair proposals of the global mode search after each touch once
            three contacts are known (:class:`agents.mode_search.ModeSearch`; 0: none);
            mode_search_pairs: the share of them made from pairs of contacts matched by their
            point-pair feature (:mod:`agents.pair_features`; 0: every proposal from one
            contact); mode_polish: poses per scale of its local polish of the best hypothesis
            (:func:`agents.mode_search.polish_pose`; 0: none); polish_estimate: poses per scale
            of the same polish for the estimate alone, once the belief has collapsed, warm
            started from the last polished estimate kept (the belief untouched; 0: none;
            docs/math.md §5.3b).
        plan_check: after a contact, ``mi`` re-scores its best ``plan_check`` candidates by
            I(Z; K) with the update's own likelihood (:mod:`agents.update_information`; 0:
            off); plan_check_hypotheses: J, its hypotheses (drawn by weight);
            plan_check_normals: its predicted contacts carry a measured normal (README);
            plan_check_score: what the re-scoring values: ``"information"`` (I_L, nats) or
            ``"risk"`` (the ADD risk the touch is expected to remove, m,
            :mod:`agents.update_risk`; ``plan_within`` and ``plan_check_normals`` do not
            apply to it), plan_risk_cap: the ADD (m) from which every error counts the same
            in that risk.
        belief_kwargs: extra :class:`agents.belief.PoseBelief` arguments.
    """

    task: Task = field(default_factory=Task)
    n_hypotheses: int = 500
    n_plan: int = 64
    n_plan_search: int = 256
    min_tiqf_points: int = 4
    estimator: str = "mean"
    estimate_by: str = "mass"
    plan_sigma: float = 1.0
    plan_within: float = 1.0
    plan_mode_radius: float = 0.02
    hit_offset: float = 0.01
    aim: str = "belief"
    surface_share: float = 0.5
    surface_from: str = "contact"
    n_model_points: int = 20000
    search: str = "info"
    normal_outlier: float = 0.3
    confidence_radius: float = 0.01
    converged_at: float = 0.9
    confidence_metric: str = "add"
    mode_search: int = 400
    mode_search_pairs: float = 0.0
    mode_polish: int = 0
    polish_estimate: int = 24
    plan_check: int = 24
    plan_check_hypotheses: int = 32
    plan_check_normals: bool = False
    plan_check_score: str = "information"
    plan_risk_cap: float = 0.03
    belief_kwargs: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_integers(
            self,
            {
                "n_hypotheses": 2,
                "n_plan": 1,
                "n_plan_search": 1,
                "min_tiqf_points": 3,
                "n_model_points": 3,
                "mode_search": 0,
                "mode_polish": 0,
                "polish_estimate": 0,
                "plan_check": 0,
                "plan_check_hypotheses": 2,
            },
        )
        self._check_task()
        check_reals(self, ("plan_sigma", "plan_mode_radius", "plan_risk_cap"), strict=True)
        check_reals(self, ("plan_within",), strict=False)
        check_reals(self, ("hit_offset",), strict=False)
        check_reals(self, ("confidence_radius",), strict=True)
        check_reals(self, ("normal_outlier", "converged_at"), strict=False)
        check_reals(self, ("surface_share", "mode_search_pairs"), strict=False)
        for name in (
            "normal_outlier",
            "converged_at",
            "surface_share",
            "plan_within",
            "mode_search_pairs",
        ):
            value = getattr(self, name)
            if value > 1.0:
                raise bad_value(name, value, "in [0, 1]")
        if not isinstance(self.plan_check_normals, bool):
            raise bad_value("plan_check_normals", self.plan_check_normals, "True or False")
        for name, choices in _BELIEF_CHOICES.items():
            if getattr(self, name) not in choices:
                expected = " or ".join(repr(c) for c in choices)
                raise bad_value(name, getattr(self, name), expected)
        if not isinstance(self.belief_kwargs, dict):
            raise bad_value("belief_kwargs", self.belief_kwargs, "a dict of PoseBelief arguments")

    @property
    def tip_radius(self) -> float:
        """The probe tip's radius (m): the task's ``tip_radius``."""
        return self.task.tip_radius

    @property
    def translation_range(self) -> float:
        """The prior's translation support (m, ± per axis): the task's
        ``prior_translation_range``, with the table's heights on the table task."""
        return support_translation_range(self.task)

    @property
    def rotation_range_deg(self) -> float:
        """The prior's rotation support (deg, ± per Euler axis): the task's
        ``prior_rotation_range_deg``."""
        return self.task.prior_rotation_range_deg
