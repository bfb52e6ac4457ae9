"""Provenance of a batch for ``config.json``: package versions, git revision, machine, settings.

Everything here only reads: installed distributions (``importlib.metadata``), ``git rev-parse`` /
``git status`` of the source tree (None when not a checkout, e.g. installed from a wheel), the
platform, and the keyword defaults of the env, agent and ICP constructors merged with the batch's
settings, so that ``config.json`` records every setting, not only those given on the command line.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import platform
import subprocess
from collections.abc import Iterable
from dataclasses import asdict, fields
from importlib import metadata
from pathlib import Path

import numpy as np

from agents import AGENT_NAMES, BeliefAgent, IcpEstimator, TouchAgent, make_agent
from agents.config import BeliefAgentConfig, TouchAgentConfig
from agents.harness.rollout import RolloutSettings
from agents.registry import check_reset_agent
from tiqf.metrics import object_diameter

PACKAGES = (
    "tactilepose",
    "mujoco",
    "dm-control",
    "gymnasium",
    "numpy",
    "scipy",
    "trimesh",
    "embreex",
    "matplotlib",
    "imageio",
    "imageio-ffmpeg",
    "pillow",
    "tqdm",
    "ray",
)
"""Distributions whose versions go into ``config.json`` (None when not installed)."""


def package_versions(names: Iterable[str] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution in ``names`` (None when not installed)."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_revision(repo: Path | None = None) -> dict[str, str | bool | None]:
    """``{"revision": HEAD sha or None, "dirty": tracked files modified}`` of the source tree:
    the committed results and the README (``docs/``, ``README.md``) do not count, so a batch
    that runs while an earlier target rewrites its results still says it ran clean code."""
    repo = repo or Path(__file__).resolve().parents[2]  # the checkout's root (agents/harness/..)

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(
                ["git", *args], cwd=repo, capture_output=True, text=True, timeout=10, check=True
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip()

    rev = git("rev-parse", "HEAD")
    results = (":(exclude)docs", ":(exclude)README.md")
    status = (
        git("status", "--porcelain", "--untracked-files=no", "--", ".", *results) if rev else None
    )
    return {"revision": rev, "dirty": None if status is None else bool(status)}


def machine() -> dict:
    """What the numbers ran on: CPU model, core count, platform, Python, ``MUJOCO_GL``."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
    }


def _defaults(func) -> dict:
    """Keyword defaults of ``func`` (name -> value), for recording every setting in config.json."""
    params = inspect.signature(func).parameters.values()
    return {p.name: p.default for p in params if p.default is not inspect.Parameter.empty}


def _full_kwargs(agent_cls, config_cls, kwargs: dict) -> dict:
    """Every argument an agent gets: its keyword defaults, ``kwargs``, and its configuration
    dataclass expanded field by field (``config_cls`` with the fields in ``kwargs`` set), less
    the task (the provenance's ``"task"``, which the configs embed)."""
    args = _defaults(agent_cls.__init__) | kwargs
    names = {f.name for f in fields(config_cls)} - {"task"}
    own = {k: args.pop(k) for k in list(args) if k in names}
    args.pop("rng", None)
    args.pop("task", None)
    config = asdict(config_cls.from_kwargs(args.pop("config"), **own))
    return args | {k: v for k, v in config.items() if k != "task"}


def object_symmetry(asset) -> dict:
    """The object's declared symmetry (its ``meta.json`` key ``symmetry``; ``{"kind": "none"}``
    for an asset that declares none)."""
    return dict(getattr(asset, "symmetry", None) or {"kind": "none"})


def object_sha256(asset) -> str:
    """SHA-256 of what the rows depend on in the object: its reference surface (vertices, faces)
    and its collision hulls' files, so that ``--resume`` refuses a folder whose object changed
    under the same path or name."""
    digest = hashlib.sha256()
    mesh = asset.reference_mesh
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    for path in asset.collision_mesh_paths:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def success_metric(symmetry: dict) -> str:
    """The report's success metric for an object of ``symmetry`` (BOP convention): ``"add"``
    without symmetry, ``"adi"`` (ADD-S) for a symmetric object."""
    return "add" if symmetry.get("kind", "none") == "none" else "adi"


def try_user_agents(env, criteria: tuple[str, ...]) -> None:
    """Build and reset, on one reset of ``env``, every agent of ``criteria`` the benchmark does
    not bundle (:mod:`agents.registry`), so that a broken one is a one-line ValueError before
    the batch starts rather than a worker's traceback."""
    user = [c for c in criteria if c not in AGENT_NAMES]
    if not user:
        return
    obs, info = env.reset(seed=0)
    for name in user:
        try:
            mesh, rng = env.unwrapped.object_mesh, np.random.default_rng(0)
            agent = make_agent(name, mesh, rng, task=info["task"])
            agent.reset(obs, info)
            check_reset_agent(agent, name)
        except ValueError:
            raise
        except Exception as err:  # a user's code: any failure is a bad agent, said in one line
            raise ValueError(f"agent {name!r} failed to build or reset: {err!r}") from err


def describe_object_and_defaults(settings: RolloutSettings, criteria: tuple = ()) -> dict:
    """Object diameter (m) and symmetry, the report's success metric, the task the agents are
    told (``info["task"]``) and the full env and agent arguments (defaults + these settings).

    Builds the env once without rendering (safe before spawning workers).
    """
    import gymnasium

    import envs  # noqa: F401  (registers TactilePose-v0)
    from envs.tactile_pose_env import TactilePoseEnv

    kwargs = settings.env_kwargs(render=False)
    env = gymnasium.make(settings.env, **kwargs)
    try:
        try_user_agents(env, tuple(criteria))
        diameter = object_diameter(env.unwrapped.object_mesh.vertices)
        symmetry = object_symmetry(env.unwrapped.asset)
        content = object_sha256(env.unwrapped.asset)
        defaults = _defaults(TactilePoseEnv.__init__) | _defaults(type(env.unwrapped).__init__)
        env_args = defaults | kwargs
    finally:
        env.close()
    agent_args = _full_kwargs(TouchAgent, TouchAgentConfig, settings.agent_kwargs("random"))
    symmetric = success_metric(symmetry) == "adi"
    belief_kwargs = settings.agent_kwargs("mi", symmetric)
    belief_args = _full_kwargs(BeliefAgent, BeliefAgentConfig, belief_kwargs)
    return {
        "object_diameter_m": diameter,
        "object_sha256": content,
        "object_symmetry": symmetry,
        "success_metric": success_metric(symmetry),
        "task": settings.task_info(),
        "env_kwargs": env_args,
        "agent_kwargs": agent_args,
        "belief_agent_kwargs": belief_args,
        "icp_kwargs": _defaults(IcpEstimator.__init__),
    }
