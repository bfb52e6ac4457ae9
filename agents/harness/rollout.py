"""One episode of the closed loop: ``TactilePose-v0`` + an agent + the ICP baseline -> CSV rows.

Paired design (paper §III compares criteria on the same episodes): run ``r`` of a batch with base
seed ``S`` uses the per-run seed :func:`run_seed` ``(S, r)`` for every criterion. That seed resets
the env (true pose, prior and contact-noise stream) and seeds the agent's generator
(:func:`agent_rng`), so the random first touches are the same too and criteria differ only in
their choices from the first registration touch on. The ADD/ADI model points are sampled once from
the reference surface with the fixed seed :data:`METRIC_POINTS_SEED`, the same in every process
and episode.

One row per touch (columns :data:`CSV_COLUMNS`): the error of the agent's TIQF estimate and of the
ICP baseline (fed the same contacts) after that touch, SI units except rotation in degrees.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np
from scipy.spatial import cKDTree

from agents import AGENT_NAMES, BELIEF_AGENTS, IcpEstimator, Task, agent_settings, make_agent
from agents.base import TactileAgent, diagnostic
from agents.checks import check_integers, check_reals
from agents.harness.episode_metrics import rotation_nees
from agents.presets import get_preset
from agents.registry import check_reset_agent
from agents.task import DEFAULT_NOISE_STD, DEFAULT_TIP_RADIUS
from tiqf import metrics
from tiqf.quaternion import pose_to_matrix

CSV_COLUMNS = (
    "criterion",
    "run",
    "seed",
    "touch",
    "pos_err_m",
    "rot_err_deg",
    "add_m",
    "adi_m",
    "contact",
    "decide_ms",
    "update_ms",
    "icp_pos_err_m",
    "icp_rot_err_deg",
    "icp_add_m",
    "icp_adi_m",
    "rot_nees",
    "converged",
    "reachable",
    "arm_contact",
    "object_moved_m",
    "object_moved_deg",
)
"""Columns of ``results.csv``, in order: the design's columns (``rot_err_deg`` taken modulo the
object's declared symmetry, ``meta.json``; ADD and ADI both kept), the ICP baseline extras, then
``rot_nees``, the normalized estimation error squared eᵀ P⁻¹ e of the rotation (e the body-frame
rotation vector log(R̂ᵀ R), R the truth modulo the object's symmetry, P the agent's covariance
of it; 3 on average when consistent), and
``converged``: 1 if the agent says it is sure of its estimate (``agent.converged``), 0 if not,
NaN for agents that say nothing; ``reachable`` and ``arm_contact`` (0/1): the env's
``info["reachable"]`` and ``info["arm_contact"]`` (``TactilePoseArm-v0``; 1 and 0 for an env
without an arm); ``object_moved_m``, ``object_moved_deg``: how far the object's true pose is from
the pose after reset (``info["object_moved"]``; 0 for a fixed object)."""

ENV_IDS = ("TactilePose-v0", "TactilePoseArm-v0")
"""The envs the harness runs (``envs``)."""

METRIC_POINTS_SEED = 0
"""Seed of the surface samples used by ADD/ADI (fixed: identical in every process and episode)."""


@dataclass(frozen=True)
class RolloutSettings:
    """Everything an episode needs besides its criterion and seed.

    Attributes:
        env: the Gymnasium id of the env: ``TactilePose-v0`` (the floating probe) or
            ``TactilePoseArm-v0`` (the probe on an arm; the agents then take only the rays it
            can reach, ``agents.base.BaseAgent.ray_filter``).
        object: bundled object name or path to a mesh file (the env's ``object``).
        task: the env's named task (``paper``, ``standard``, ``wide``, ``global``;
            ``envs.tasks``): where the truth is drawn and the prior's ranges.
        noise_std: contact-point noise, standard deviation per axis (m); env and filter.
        prior_translation_range, prior_rotation_range_deg: the prior's offsets (m, deg) when
            they differ from the task's (None: the task's).
        tip_radius: the probe tip's radius (m).
        preset: the paper agents' preset, a key of :data:`agents.presets.PRESETS`.
        touches: touches per episode (the env's episode length).
        candidates: candidate rays per decision.
        n_random_touches: random touches before registration starts (paper: 3).
        n_metric_points: surface samples for ADD/ADI.
        width, height: video frame size (pixels, multiples of 16).
        fps: video frames per second of simulated time (20: smooth enough for a probe moving
            at 0.2-1 m/s, and a 30-touch video renders in ~25 s on one CPU core).
        object_dynamics: the env's ``"fixed"`` (default) or ``"free"`` (``table`` task: touches
            may push the object; the rows' errors are against its current pose).

    The agents are told the task through the env's reset ``info["task"]``
    (:meth:`task_info` gives the same dict without an env).
    """

    env: str = "TactilePose-v0"
    object: str = "bunny"
    task: str = "standard"
    noise_std: float = DEFAULT_NOISE_STD
    prior_translation_range: float | None = None
    prior_rotation_range_deg: float | None = None
    tip_radius: float = DEFAULT_TIP_RADIUS
    preset: str = "default"
    touches: int = 30
    candidates: int = 500
    n_random_touches: int = 3
    n_metric_points: int = 1000
    width: int = 640
    height: int = 480
    fps: float = 20.0
    object_dynamics: str = "fixed"

    def __post_init__(self) -> None:
        positive = ("touches", "candidates", "n_metric_points", "width", "height")
        check_integers(self, dict.fromkeys(positive, 1) | {"n_random_touches": 0})
        check_reals(self, ("noise_std", "fps"), strict=True)  # m, frames per s
        if self.env not in ENV_IDS:
            raise ValueError(f"env={self.env!r}: expected one of {', '.join(ENV_IDS)}")
        if self.object_dynamics not in ("fixed", "free"):
            raise ValueError(f"object_dynamics={self.object_dynamics!r}: expected fixed or free")
        get_preset(self.preset)
        Task.from_info(self.task_info())  # validates the task, its ranges and the tip radius

    def to_dict(self) -> dict:
        return asdict(self)

    def env_kwargs(self, render: bool = False) -> dict:
        """Keyword arguments of ``gymnasium.make(self.env, ...)`` for these settings."""
        return {
            "object": self.object,
            "task": self.task,
            "noise_std": self.noise_std,
            "prior_translation_range": self.prior_translation_range,
            "prior_rotation_range_deg": self.prior_rotation_range_deg,
            "tip_radius": self.tip_radius,
            "render_mode": "rgb_array" if render else None,
            "width": self.width,
            "height": self.height,
            "max_episode_steps": self.touches,
            "object_dynamics": self.object_dynamics,
        }

    def task_info(self) -> dict:
        """The env's ``info["task"]`` for these settings (``envs.tasks.task_info``); ValueError
        for an unknown task or a range out of the env's bounds."""
        from envs.env_args import check_scalars
        from envs.tasks import resolve_task, task_info

        spec = resolve_task(
            self.task,
            prior_translation_range=self.prior_translation_range,
            prior_rotation_range_deg=self.prior_rotation_range_deg,
        )
        check_scalars(
            prior_translation_range=spec.prior_translation_range,
            prior_rotation_range_deg=spec.prior_rotation_range_deg,
            tip_radius=self.tip_radius,
        )
        return task_info(spec, self.noise_std, self.tip_radius)

    def agent_fields(self, criterion: str, symmetric: bool = False) -> dict:
        """The agent arguments that the batch sets (besides name, mesh, rng, task and preset):
        the candidate count, the random touches of the paper agents, and for the belief agents
        the metric of their confidence (ADD-S for a ``symmetric`` object, else ADD: the
        report's success metric)."""
        if criterion == "prior" or criterion not in AGENT_NAMES:  # a user's agent: its own
            return {}
        if criterion in BELIEF_AGENTS:
            return {"n_candidates": self.candidates, "confidence_metric": _metric(symmetric)}
        return {"n_candidates": self.candidates, "n_random_touches": self.n_random_touches}

    def agent_kwargs(self, criterion: str = "random", symmetric: bool = False) -> dict:
        """Every keyword argument the batch's agent ``criterion`` is built with besides name,
        mesh and rng: the task's settings (:func:`agents.agent_settings`) and
        :meth:`agent_fields`."""
        task = self.task_info()
        fields = self.agent_fields(criterion, symmetric)
        return agent_settings(criterion, task, self.preset) | fields


def _converged(agent: TactileAgent) -> float:
    """1.0 / 0.0: the agent says it is sure / unsure (``agent.converged``); NaN: it says nothing."""
    flag = diagnostic(agent, "converged")
    return float("nan") if flag is None else float(bool(flag))


def _metric(symmetric: bool) -> str:
    return "adi" if symmetric else "add"


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a batch: ``criterion`` on run ``run`` with per-run seed ``seed``."""

    criterion: str
    run: int
    seed: int

    def __post_init__(self) -> None:
        if not isinstance(self.criterion, str) or not self.criterion:
            raise ValueError(f"criterion must be an agent name, got {self.criterion!r}")
        if not isinstance(self.run, int | np.integer) or self.run < 0:
            raise ValueError(f"run must be an integer >= 0, got {self.run!r}")


def run_seed(base_seed: int, run: int) -> int:
    """Per-run seed (uint32) shared by all criteria's run ``run`` of a batch with ``base_seed``."""
    if not isinstance(base_seed, int | np.integer) or base_seed < 0:
        raise ValueError(f"base_seed must be an integer >= 0, got {base_seed!r}")
    if not isinstance(run, int | np.integer) or run < 0:
        raise ValueError(f"run must be an integer >= 0, got {run!r}")
    seq = np.random.SeedSequence(int(base_seed), spawn_key=(int(run),))
    return int(seq.generate_state(1, dtype=np.uint32)[0])


def agent_rng(seed: int) -> np.random.Generator:
    """The agent's generator for an episode with per-run seed ``seed`` (apart from the env's)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(1,)))


def metric_points(mesh, n: int) -> np.ndarray:
    """(n, 3) surface samples of ``mesh`` (object frame, m) for ADD/ADI, fixed seed."""
    import trimesh

    rng = np.random.default_rng(METRIC_POINTS_SEED)
    points, _ = trimesh.sample.sample_surface(mesh, n, seed=rng)
    return np.asarray(points, dtype=np.float64)


class EpisodeHooks(Protocol):
    """Callbacks of :meth:`EpisodeRunner.run` (used by :mod:`agents.harness.video`)."""

    def on_reset(self, obs: dict, info: dict, agent: TactileAgent) -> None: ...

    def before_touch(self, touch: int, action: np.ndarray, agent: TactileAgent) -> None: ...

    def after_touch(
        self, touch: int, obs: dict, info: dict, agent: TactileAgent, row: dict
    ) -> None: ...


class EpisodeRunner:
    """The env, the ICP baseline and the metric points, built once and reused across episodes.

    Create one per process (it holds a MuJoCo model and, with ``render=True``, a GL context); agents
    are built per episode from the episode's seed, so a result never depends on which process or in
    which order episodes ran.

    Args:
        settings: the batch's :class:`RolloutSettings`.
        render: make the env with ``render_mode="rgb_array"`` (for videos).
    """

    def __init__(self, settings: RolloutSettings, render: bool = False) -> None:
        import gymnasium

        import envs  # noqa: F401  (registers TactilePose-v0)
        from envs.symmetry import symmetry_args

        self.settings = settings
        self.env = gymnasium.make(settings.env, **settings.env_kwargs(render))
        self._ray_filter = getattr(self.env.unwrapped, "reachable", None)  # the arm's, or None
        self.mesh = self.env.unwrapped.object_mesh
        self.metric_points = metric_points(self.mesh, settings.n_metric_points)
        self._metric_tree = cKDTree(self.metric_points)  # ADI queries, built once
        self._symmetry_args = symmetry_args(self.env.unwrapped.asset.symmetry)
        self._symmetric = bool(self._symmetry_args)
        # ICP starts when TIQF does: at contact n_random_touches + 1 (>= 3 points for Procrustes).
        self.icp = IcpEstimator(self.mesh, min_points=max(3, settings.n_random_touches + 1))
        self._agents: dict = {}
        self._errors: dict = {}  # (T_gt, T_est, add) bytes -> errors() of the last few calls

    def agent(self, criterion: str, rng: np.random.Generator, task: dict) -> TactileAgent:
        """The agent for ``criterion``, built for ``task`` (the env's ``info["task"]``) once per
        runner (embree BVH, KD-tree over the 20 000 model points that :mod:`agents.samples`
        draws once per process: ~15 ms, ~100 ms for the first) and reused;
        ``reset(obs, info, rng=...)`` clears its episode state and checks the task."""

        if criterion not in self._agents:
            fields = self.settings.agent_fields(criterion, self._symmetric)
            preset = self.settings.preset
            agent = make_agent(criterion, self.mesh, rng, task=task, preset=preset, **fields)
            self._agents[criterion] = agent
        return self._agents[criterion]

    def errors(
        self, T_gt: np.ndarray, T_est: np.ndarray, add: bool = True
    ) -> tuple[float, float, float, float]:
        """(position m, rotation deg modulo the object's symmetry, ADD m, ADI m) of ``T_est``
        against ``T_gt`` (4x4 each).

        ``add=False`` skips ADD (NaN in its place). The last few answers are kept: a touch that
        misses leaves both estimates where they were, so their errors are looked up, not redone.
        """

        key = (T_gt.tobytes(), np.asarray(T_est, dtype=np.float64).tobytes(), add)
        if key in self._errors:
            return self._errors[key]
        value = metrics.pose_errors(T_gt, T_est, self.metric_points, self._metric_tree, add)
        if self._symmetry_args:  # the rotation error modulo the object's symmetry
            rot = metrics.rotation_error_sym_deg(T_gt, T_est, **self._symmetry_args)
            value = (value[0], rot, value[2], value[3])
        if len(self._errors) >= 4:  # the agent's and the ICP estimate, this touch and the last
            del self._errors[next(iter(self._errors))]
        self._errors[key] = value
        return value

    def run(self, spec: EpisodeSpec, hooks: EpisodeHooks | None = None) -> list[dict]:
        """Play one episode; returns ``settings.touches`` rows keyed by :data:`CSV_COLUMNS`."""

        rng = agent_rng(spec.seed)
        obs, info = self.env.reset(seed=int(spec.seed))
        T_gt = pose_to_matrix(np.asarray(info["object_pose"], dtype=np.float64))
        if spec.criterion in AGENT_NAMES:  # built once per runner, the episode's rng at reset
            agent = self.agent(spec.criterion, rng, info["task"])
            agent.reset(obs, info, rng=rng)
            agent.ray_filter = self._ray_filter
        else:  # a user's agent (agents.registry): built per episode with the episode's rng
            agent = make_agent(spec.criterion, self.mesh, rng, task=info["task"])
            agent.reset(obs, info)
            check_reset_agent(agent, spec.criterion)
            if hasattr(agent, "ray_filter"):  # e.g. a BaseAgent subclass: the arm's reach too
                agent.ray_filter = self._ray_filter
        T_icp = pose_to_matrix(np.asarray(obs["prior_pose"], dtype=np.float64))
        self.icp.reset(T_icp)
        if hooks is not None:
            hooks.on_reset(obs, info, agent)
        rows = []
        for touch in range(1, self.settings.touches + 1):
            action = agent.act()
            if hooks is not None:
                hooks.before_touch(touch, action, agent)
            obs, _, _, _, info = self.env.step(action)
            T_gt = pose_to_matrix(np.asarray(info["object_pose"], dtype=np.float64))  # it may move
            self._observe(agent, obs)
            contact = int(obs["contact"])
            if contact:
                T_icp = self.icp.update(np.asarray(obs["point"], dtype=np.float64)[None])
            pos, rot, add, adi = self.errors(T_gt, agent.estimate)
            icp_pos, icp_rot, icp_add, icp_adi = self.errors(T_gt, T_icp)
            row = {
                "criterion": spec.criterion,
                "run": int(spec.run),
                "seed": int(spec.seed),
                "touch": touch,
                "pos_err_m": pos,
                "rot_err_deg": rot,
                "add_m": add,
                "adi_m": adi,
                "contact": contact,
                "decide_ms": float(diagnostic(agent, "last_decide_ms", float("nan"))),
                "update_ms": float(diagnostic(agent, "last_update_ms", float("nan"))),
                "icp_pos_err_m": icp_pos,
                "icp_rot_err_deg": icp_rot,
                "icp_add_m": icp_add,
                "icp_adi_m": icp_adi,
                "rot_nees": rotation_nees(agent, T_gt, self._symmetry_args),
                "converged": _converged(agent),
                "reachable": int(info.get("reachable", True)),
                "arm_contact": int(info.get("arm_contact", False)),
                "object_moved_m": float(info.get("object_moved", (0.0, 0.0))[0]),
                "object_moved_deg": float(info.get("object_moved", (0.0, 0.0))[1]),
            }
            rows.append(row)
            if hooks is not None:
                hooks.after_touch(touch, obs, info, agent, row)
        return rows

    def _observe(self, agent: TactileAgent, obs: dict) -> None:
        """``agent.observe(obs)``. With a free object a touch the agent refuses (ValueError: a
        contact where its task says the object cannot be, because a touch pushed it there) is
        left out and the episode goes on, as ``observe`` allows (a refusal changes nothing); a
        fixed object's refusal is raised."""
        try:
            agent.observe(obs)
        except ValueError:
            if self.settings.object_dynamics != "free":
                raise

    def close(self) -> None:
        self.env.close()
