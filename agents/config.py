"""Named presets of the agents' settings, with thresholds derived from the env's settings.

Two presets for the paper's agents (the five criteria, ``eig`` and ``random``,
:class:`agents.agent.TouchAgent`):

* ``"paper"``: the paper's protocol with nothing added (§III): 3 random touches, then the
  one-step lookahead at the estimate; every hit counts (no grazing or edge check), no random touch
  after a miss, TIQF with its own defaults and no consistency penalties. Use it to reproduce the
  paper honestly.
* ``"default"``: the project's agents, the paper plus the safeguards of :mod:`agents.agent`
  (grazing hits and hits within ``hit_offset`` of an edge count as misses, a random hit after a
  miss) and the registration-consistency evidence of :mod:`agents.consistency`.

Thresholds that depend on the experiment are derived from the env's settings, never fixed for
the paper's: the free-space tolerance is 3 σ (``noise_std``) and the prior's rotation support is
twice the env's per-axis range (the farthest rotation of an xyz Euler box of half width a is
below 2a: 52° for a = 30°, 78° for 45°). With the paper's settings these are the values the
agents used before presets existed (15 mm, 60°), so ``"default"`` rows are unchanged.

The belief agents (``mi``, ``mi_random``, :class:`agents.belief_agent.BeliefAgent`) read the same
env settings (noise, tip radius, the prior's support) and have no preset-specific knobs.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import asdict, dataclass

from agents.agent import DEFAULT_TIQF_KWARGS
from tiqf import TIQF

_TIQF_OWN_DEFAULTS = {
    k: inspect.signature(TIQF.__init__).parameters[k].default for k in DEFAULT_TIQF_KWARGS
}  # TIQF's own restart settings, replacing the agents' (paper preset)


@dataclass(frozen=True)
class EnvSettings:
    """What the agents know of the experiment: the env's settings (SI units, degrees).

    Attributes:
        noise_std: contact noise std per axis (m), the env's ``noise_std``.
        tip_radius: the probe tip's radius (m), the env's ``tip_radius``.
        prior_translation_range: the prior's translation offset, uniform ± per axis (m).
        prior_rotation_range_deg: the prior's xyz Euler offset, uniform ± per axis (deg).
    """

    noise_std: float = 0.005
    tip_radius: float = 0.004
    prior_translation_range: float = 0.05
    prior_rotation_range_deg: float = 30.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}={value!r}: expected a finite number >= 0")
        if self.noise_std <= 0.0 or self.tip_radius <= 0.0:
            raise ValueError(
                f"noise_std={self.noise_std!r} and tip_radius={self.tip_radius!r} must be > 0 m"
            )


@dataclass(frozen=True)
class Preset:
    """The paper agents' safeguards (see the module docstring).

    Attributes:
        name: the preset's name.
        min_incidence_cos, hit_offset (m), random_after_miss: the miss safeguards of
            :class:`agents.agent.TouchAgent`.
        consistency: the free-space and prior-support penalties of :mod:`agents.consistency`
            (with :data:`agents.agent.DEFAULT_TIQF_KWARGS`); False: TIQF with its own defaults.
    """

    name: str
    min_incidence_cos: float
    hit_offset: float
    random_after_miss: bool
    consistency: bool

    def touch_agent_kwargs(self, env: EnvSettings) -> dict:
        """Keyword arguments of :class:`agents.agent.TouchAgent` for ``env``'s settings."""
        kwargs = {
            "noise_std": env.noise_std,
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
            "tiqf_kwargs": dict(_TIQF_OWN_DEFAULTS),
        }


PRESETS = {
    "paper": Preset("paper", 0.0, 0.0, False, False),
    "default": Preset("default", 0.3, 0.01, True, True),
}
"""The named presets; ``"default"`` is what the agents do when nothing is said."""


def belief_agent_kwargs(env: EnvSettings) -> dict:
    """Keyword arguments of :class:`agents.belief_agent.BeliefAgent` for ``env``'s settings."""
    return {
        "noise_std": env.noise_std,
        "tip_radius": env.tip_radius,
        "translation_range": env.prior_translation_range,
        "rotation_range_deg": env.prior_rotation_range_deg,
    }


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (a key of :data:`PRESETS`)."""
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {name!r}")
    return PRESETS[name]
