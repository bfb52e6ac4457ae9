"""The paper agents' presets (``--preset``), named sets of their safeguards.

Two presets for the paper's agents (the five criteria, ``eig`` and ``random``,
:class:`agents.agent.TouchAgent`):

* ``"paper"``: the paper's protocol with nothing added (§III): 3 random touches, then the
  one-step lookahead at the estimate; every hit counts (no grazing or edge check), no random touch
  after a miss, TIQF with its own defaults and no consistency penalties. Use it to reproduce the
  paper honestly.
* ``"default"``: the project's agents, the paper plus the safeguards of :mod:`agents.agent`
  (grazing hits and hits within ``hit_offset`` of an edge count as misses, a random hit after a
  miss) and the registration-consistency evidence of :mod:`agents.consistency`.
"""

from __future__ import annotations

from dataclasses import dataclass

from agents.config import MIN_INCIDENCE_COS, TIQF_OWN_DEFAULTS, TouchAgentConfig
from agents.task import Task


@dataclass(frozen=True)
class Preset:
    """The paper agents' safeguards (the module docstring).

    Attributes:
        name: the preset's name.
        min_incidence_cos, hit_offset (m), random_after_miss: the miss safeguards of
            :class:`agents.agent.TouchAgent`.
        consistency: the free-space and prior-support penalties of :mod:`agents.consistency`
            (with :data:`agents.config.DEFAULT_TIQF_KWARGS`); False: TIQF with its own defaults.
    """

    name: str
    min_incidence_cos: float
    hit_offset: float
    random_after_miss: bool
    consistency: bool

    def touch_agent_config(self, env: Task) -> TouchAgentConfig:
        """The paper agents' :class:`TouchAgentConfig` for the task ``env``."""
        return TouchAgentConfig(task=env, **self.touch_agent_kwargs(env))

    def touch_agent_kwargs(self, env: Task) -> dict:
        """The :class:`TouchAgentConfig` fields this preset derives from the task ``env``
        (keyword arguments of :class:`agents.agent.TouchAgent`; the task itself is its own
        argument)."""
        kwargs = {
            "min_incidence_cos": self.min_incidence_cos,
            "hit_offset": self.hit_offset,
            "random_after_miss": self.random_after_miss,
        }
        if self.consistency:
            return kwargs | {
                "free_space_margin": 3.0 * env.noise_std,  # 3 σ
                "prior_max_deg": 2.0 * env.prior_rotation_range_deg,  # > the Euler box's reach
            }
        return kwargs | {
            "free_space_margin": None,
            "prior_max_deg": None,
            "tiqf_kwargs": dict(TIQF_OWN_DEFAULTS),
        }


PRESETS = {
    "paper": Preset("paper", 0.0, 0.0, False, False),
    "default": Preset("default", MIN_INCIDENCE_COS, 0.01, True, True),
}
"""The named presets; ``"default"`` is what the agents do when nothing is said."""


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (a key of :data:`PRESETS`)."""
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {name!r}")
    return PRESETS[name]
