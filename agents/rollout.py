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

import math
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

from agents import AGENT_NAMES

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
    "icp_adi_m",
)
"""Columns of ``results.csv``, in order (DESIGN.md §2, then the ICP baseline extras)."""

CRITERIA = AGENT_NAMES
"""Every criterion name an episode accepts (``random`` = :class:`agents.RandomAgent`)."""

METRIC_POINTS_SEED = 0
"""Seed of the surface samples used by ADD/ADI (fixed: identical in every process and episode)."""


@dataclass(frozen=True)
class RolloutSettings:
    """Everything an episode needs besides its criterion and seed.

    Attributes:
        object: bundled object name or path to a mesh file (the env's ``object``).
        noise_std: contact-point noise, standard deviation per axis (m); env and filter.
        touches: touches per episode (the env's episode length).
        candidates: candidate rays per decision.
        n_random_touches: random touches before registration starts (paper: 3).
        n_metric_points: surface samples for ADD/ADI.
        width, height: video frame size (pixels, multiples of 16).
        fps: video frames per second of simulated time (20: smooth enough for a probe moving
            at 0.2-1 m/s, and a 30-touch video renders in ~25 s on one CPU core).
    """

    object: str = "bunny"
    noise_std: float = 0.005
    touches: int = 30
    candidates: int = 500
    n_random_touches: int = 3
    n_metric_points: int = 1000
    width: int = 640
    height: int = 480
    fps: float = 20.0

    def __post_init__(self) -> None:
        for name in ("touches", "candidates", "n_metric_points", "width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if not isinstance(self.n_random_touches, int | np.integer) or self.n_random_touches < 0:
            raise ValueError(
                f"n_random_touches must be an integer >= 0, got {self.n_random_touches!r}"
            )
        if not (math.isfinite(self.noise_std) and self.noise_std > 0):
            raise ValueError(f"noise_std must be a positive length in m, got {self.noise_std!r}")
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps must be a positive frame rate, got {self.fps!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    def env_kwargs(self, render: bool = False) -> dict:
        """Keyword arguments of ``gymnasium.make("TactilePose-v0", ...)`` for these settings."""
        return {
            "object": self.object,
            "noise_std": self.noise_std,
            "render_mode": "rgb_array" if render else None,
            "width": self.width,
            "height": self.height,
            "max_episode_steps": self.touches,
        }

    def agent_kwargs(self) -> dict:
        """Keyword arguments of :func:`agents.make_agent` (besides name, mesh and rng)."""
        return {
            "n_candidates": self.candidates,
            "n_random_touches": self.n_random_touches,
            "noise_std": self.noise_std,
        }


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a batch: ``criterion`` on run ``run`` with per-run seed ``seed``."""

    criterion: str
    run: int
    seed: int

    def __post_init__(self) -> None:
        if self.criterion not in CRITERIA:
            raise ValueError(f"criterion must be one of {CRITERIA}, got {self.criterion!r}")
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
    """Callbacks of :meth:`EpisodeRunner.run` (used by :mod:`agents.video`)."""

    def on_reset(self, obs: dict, info: dict, agent) -> None: ...

    def before_touch(self, touch: int, action: np.ndarray, agent) -> None: ...

    def after_touch(self, touch: int, obs: dict, info: dict, agent, row: dict) -> None: ...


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
        from scipy.spatial import cKDTree

        import envs  # noqa: F401  (registers TactilePose-v0)
        from agents import IcpEstimator

        self.settings = settings
        self.env = gymnasium.make("TactilePose-v0", **settings.env_kwargs(render))
        self.mesh = self.env.unwrapped.object_mesh
        self.metric_points = metric_points(self.mesh, settings.n_metric_points)
        self._metric_tree = cKDTree(self.metric_points)  # ADI queries, built once
        # ICP starts when TIQF does: at contact n_random_touches + 1 (>= 3 points for Procrustes).
        self.icp = IcpEstimator(self.mesh, min_points=max(3, settings.n_random_touches + 1))
        self._agents: dict = {}

    def agent(self, criterion: str, rng: np.random.Generator):
        """The agent for ``criterion``: built once per runner (embree BVH, 20 000 model points,
        KD-tree: ~65 ms) and reused; ``reset(obs, rng=...)`` clears its episode state."""
        from agents import make_agent

        if criterion not in self._agents:
            self._agents[criterion] = make_agent(
                criterion, self.mesh, rng, **self.settings.agent_kwargs()
            )
        return self._agents[criterion]

    def errors(self, T_gt: np.ndarray, T_est: np.ndarray) -> tuple[float, float, float, float]:
        """(position m, rotation deg, ADD m, ADI m) of ``T_est`` against ``T_gt`` (4x4 each)."""
        from tiqf import metrics

        pts = self.metric_points
        return (
            float(metrics.translation_error(T_gt, T_est)),
            float(metrics.rotation_error_deg(T_gt, T_est)),
            float(metrics.add(T_gt, T_est, pts)),
            float(metrics.adi(T_gt, T_est, pts, tree=self._metric_tree)),
        )

    def run(self, spec: EpisodeSpec, hooks: EpisodeHooks | None = None) -> list[dict]:
        """Play one episode; returns ``settings.touches`` rows keyed by :data:`CSV_COLUMNS`."""
        from tiqf.quaternion import pose_to_matrix

        rng = agent_rng(spec.seed)
        agent = self.agent(spec.criterion, rng)
        obs, info = self.env.reset(seed=int(spec.seed))
        T_gt = pose_to_matrix(np.asarray(info["object_pose"], dtype=np.float64))
        agent.reset(obs, rng=rng)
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
            agent.observe(obs)
            contact = int(obs["contact"])
            if contact:
                T_icp = self.icp.update(np.asarray(obs["point"], dtype=np.float64)[None])
            pos, rot, add, adi = self.errors(T_gt, agent.estimate)
            icp_pos, icp_rot, _, icp_adi = self.errors(T_gt, T_icp)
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
                "decide_ms": float(agent.last_decide_ms),
                "update_ms": float(agent.last_update_ms),
                "icp_pos_err_m": icp_pos,
                "icp_rot_err_deg": icp_rot,
                "icp_adi_m": icp_adi,
            }
            rows.append(row)
            if hooks is not None:
                hooks.after_touch(touch, obs, info, agent, row)
        return rows

    def close(self) -> None:
        self.env.close()
