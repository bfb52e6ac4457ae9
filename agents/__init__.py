"""Touch agents for TactilePose: candidate rays, one-step lookahead, TIQF agents, the pose-belief
agents (``mi``, ``mi_random``), presets, ICP baseline: what a robot would run. Importing it loads
neither ``envs`` nor ``mujoco``; the experiment harness (episodes in the env, batches, reports) is
the subpackage :mod:`agents.harness`, which is not imported here.

>>> obs, info = env.reset(seed=0)  # doctest: +SKIP
>>> agent = make_agent("mi", env.unwrapped.object_mesh, rng, task=info["task"])  # doctest: +SKIP
>>> agent.reset(obs, info)  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
import trimesh

from agents import registry
from agents.agent import InfoGainAgent, RandomAgent, TouchAgent
from agents.base import AgentDiagnostics, BaseAgent, Decision, TactileAgent
from agents.belief_agent import BeliefAgent
from agents.icp import IcpEstimator
from agents.presets import get_preset
from agents.prior_agent import PriorAgent
from agents.task import Task

GAIN_CRITERIA = ("kl", "renyi", "fisher", "bhattacharyya", "wasserstein", "eig")
"""Information-gain criteria of :class:`InfoGainAgent` (keys of ``tiqf.divergences.DIVERGENCES``).
"""

BELIEF_AGENTS = ("mi", "mi_random")
"""Agents with a pose-hypothesis belief (:class:`BeliefAgent`): expected-information touches, and
random touches scored by the same belief and estimator (the control)."""

ANY_ROTATION_PAIR_SHARE = 0.5
"""The belief agents' ``mode_search_pairs`` on a task whose prior allows any 3-D rotation
(``prior_rotation_range_deg`` >= 180 about every axis, the object not resting on a table: the
``global`` task): half of the mode search's proposals from pairs of contacts
(:mod:`agents.pair_features`). Elsewhere 0: measured, the pairs gained nothing on the ``wide``
and ``table`` tasks and cost touches on ``standard`` (README, Current limits)."""

TABLE_HIT_OFFSET = 0.0
"""The belief agents' ``hit_offset`` on the ``table`` task (the object resting in a stable pose):
no sideways check of the candidate pool, so rays that pass beside a hypothesis's body and meet
only its thin parts (a mug's handle, a wrench's jaw) are candidates. Those are the rays that
tell a table pose's yaw and flip apart. Elsewhere the config's 1 cm: measured, dropping it there
did not help (the bracket lost on ``standard``, ``wide`` and ``global``; README, Current
limits)."""

AGENT_NAMES = ("prior", *GAIN_CRITERIA, "random", *BELIEF_AGENTS)
"""Every name :func:`make_agent` accepts; ``random`` is :class:`RandomAgent`, ``prior`` the
baseline that touches nothing (:class:`PriorAgent`)."""


def agent_settings(name: str, task: Task | dict | None = None, preset: str = "default") -> dict:
    """The settings of agent ``name`` that follow from ``task`` (default: the default task)
    besides the task itself (its ``task`` argument, which the configs embed): for the paper
    agents the ``preset``'s thresholds (:mod:`agents.config`); for the belief agents (which read
    the noise, the tip and the prior's support from the task) ``mode_search_pairs`` =
    :data:`ANY_ROTATION_PAIR_SHARE` when the prior allows any 3-D rotation, and ``hit_offset``
    = :data:`TABLE_HIT_OFFSET` on the table task; none for ``prior``."""
    task = Task() if task is None else Task.from_info(task)
    if name not in AGENT_NAMES:
        raise ValueError(f"agent name must be one of {AGENT_NAMES}, got {name!r}")
    if name == "prior":
        return {}
    if name in BELIEF_AGENTS:
        if task.truth_orientation == "stable":  # the table task
            return {"hit_offset": TABLE_HIT_OFFSET}
        if task.prior_rotation_range_deg >= 180.0:
            return {"mode_search_pairs": ANY_ROTATION_PAIR_SHARE}
        return {}
    return get_preset(preset).touch_agent_kwargs(task)


def register(name: str, factory) -> None:
    """Make ``make_agent(name, ...)`` call ``factory(mesh, rng, task=task, **fields)`` in this
    process (:mod:`agents.registry`: for batches, whose workers are other processes, use an
    entry point or a ``"module:Factory"`` name)."""
    registry.register(name, factory, builtin=AGENT_NAMES)


def _user_agent(name: str, object_mesh, rng, task: Task, fields: dict) -> TactileAgent:
    """An agent the benchmark does not bundle (:mod:`agents.registry`)."""
    factory = registry.find_factory(name)
    if factory is None:
        known = (*AGENT_NAMES, *registry.known_names())
        raise ValueError(
            f"agent name must be one of {known} or a 'package.module:Factory', got {name!r}"
        )
    return registry.check_agent(factory(object_mesh, rng, task=task, **fields), name)


def make_agent(
    name: str,
    object_mesh: trimesh.Trimesh,
    rng: np.random.Generator | None = None,
    task: Task | dict | None = None,
    preset: str = "default",
    **fields,
) -> TactileAgent:
    """Build the agent called ``name`` (one of :data:`AGENT_NAMES`) for ``task``.

    Args:
        name: ``"prior"``, an information-gain criterion, ``"random"``, ``"mi"`` or
            ``"mi_random"``; or a name of :mod:`agents.registry` (registered, an entry point,
            or ``"package.module:Factory"``), built as ``factory(mesh, rng, task=task,
            **fields)``.
        object_mesh: reference surface in the object frame (m).
        rng: the agent's generator.
        task: the env's ``info["task"]`` (or an :class:`agents.task.Task`): every setting that
            depends on the experiment (noise, tip radius, the prior's support) comes from it,
            and ``agent.reset(obs, info)`` checks that the episode is of this task. None: the
            default task (``standard``).
        preset: the paper agents' preset (a key of :data:`agents.presets.PRESETS`).
        **fields: the agent's own arguments and settings, over the task's (e.g.
            ``n_candidates=200``; :class:`agents.config.TouchAgentConfig` fields for the paper
            agents, :class:`agents.config.BeliefAgentConfig` fields for the belief agents).

    Returns:
        a :class:`agents.base.TactileAgent`: for the bundled names a
        :class:`agents.base.BaseAgent` (:class:`PriorAgent`, :class:`InfoGainAgent`,
        :class:`RandomAgent` or :class:`BeliefAgent`), else what the factory built.
    """
    task = Task() if task is None else Task.from_info(task)
    if name not in AGENT_NAMES:
        return _user_agent(name, object_mesh, rng, task, fields)
    kwargs = agent_settings(name, task, preset) | fields
    if name == "prior":
        return PriorAgent(object_mesh, rng, task=task, **kwargs)
    if name == "random":
        return RandomAgent(object_mesh, rng=rng, task=task, **kwargs)
    if name in BELIEF_AGENTS:
        choice = "mi" if name == "mi" else "random"
        return BeliefAgent(object_mesh, choice=choice, rng=rng, task=task, **kwargs)
    return InfoGainAgent(object_mesh, criterion=name, rng=rng, task=task, **kwargs)


__all__ = [
    "AGENT_NAMES",
    "AgentDiagnostics",
    "BELIEF_AGENTS",
    "BaseAgent",
    "BeliefAgent",
    "Decision",
    "GAIN_CRITERIA",
    "IcpEstimator",
    "InfoGainAgent",
    "RandomAgent",
    "TABLE_HIT_OFFSET",
    "TouchAgent",
    "PriorAgent",
    "TactileAgent",
    "Task",
    "agent_settings",
    "make_agent",
    "register",
]
