"""Touch agents for TactilePose: candidate rays, one-step lookahead, TIQF agents, the pose-belief
agents (``mi``, ``mi_random``), presets, ICP baseline: what a robot would run. Importing it loads
neither ``envs`` nor ``mujoco``; the experiment harness (episodes in the env, batches, reports) is
the subpackage :mod:`agents.harness`, which is not imported here.

>>> agent = make_agent("kl", env.unwrapped.object_mesh, np.random.default_rng(0))  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
import trimesh

from agents.agent import InfoGainAgent, RandomAgent, TouchAgent
from agents.belief_agent import BeliefAgent
from agents.icp import IcpEstimator

GAIN_CRITERIA = ("kl", "renyi", "fisher", "bhattacharyya", "wasserstein", "eig")
"""Information-gain criteria of :class:`InfoGainAgent` (keys of ``tiqf.divergences.DIVERGENCES``).
"""

BELIEF_AGENTS = ("mi", "mi_random")
"""Agents with a pose-hypothesis belief (:class:`BeliefAgent`): expected-information touches, and
random touches scored by the same belief and estimator (the control)."""

AGENT_NAMES = (*GAIN_CRITERIA, "random", *BELIEF_AGENTS)
"""Every name :func:`make_agent` accepts; ``random`` is :class:`RandomAgent`."""


def make_agent(
    name: str, object_mesh: trimesh.Trimesh, rng: np.random.Generator | None = None, **kwargs
) -> TouchAgent:
    """Build the agent called ``name`` (one of :data:`AGENT_NAMES`).

    Args:
        name: an information-gain criterion, ``"random"``, ``"mi"`` or ``"mi_random"``.
        object_mesh: reference surface in the object frame (m).
        rng: the agent's generator.
        **kwargs: passed to the agent (:class:`agents.agent.TouchAgent` for the paper agents,
            :class:`agents.belief_agent.BeliefAgent` for the belief agents; the harness builds
            them from the env's settings,
            :meth:`agents.harness.rollout.RolloutSettings.agent_kwargs`).
    """
    if name == "random":
        return RandomAgent(object_mesh, rng=rng, **kwargs)
    if name in BELIEF_AGENTS:
        choice = "mi" if name == "mi" else "random"
        return BeliefAgent(object_mesh, choice=choice, rng=rng, **kwargs)
    if name in GAIN_CRITERIA:
        return InfoGainAgent(object_mesh, criterion=name, rng=rng, **kwargs)
    raise ValueError(f"agent name must be one of {AGENT_NAMES}, got {name!r}")


__all__ = [
    "AGENT_NAMES",
    "BELIEF_AGENTS",
    "BeliefAgent",
    "GAIN_CRITERIA",
    "IcpEstimator",
    "InfoGainAgent",
    "RandomAgent",
    "TouchAgent",
    "make_agent",
]
