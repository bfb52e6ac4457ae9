"""The guarded move's settings and the outcome of one touch (:class:`envs.probe.Probe`)."""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np


@dataclasses.dataclass(frozen=True)
class ProbeSettings:
    """Guarded-move settings (SI units).

    Attributes:
        probe_speed: setpoint speed inside the search region (m/s), i.e. the contact speed.
        approach_speed: setpoint speed outside the search region and for the retract (m/s).
        force_threshold: summed normal force that ends the approach (N).
        standoff: distance by which the search region reaches beyond the ball that holds the
            object (plus the tip radius): where the finger slows to ``probe_speed`` (m).
    """

    probe_speed: float = 0.25
    approach_speed: float = 1.0
    force_threshold: float = 1.0
    standoff: float = 0.02

    def __post_init__(self) -> None:
        for name in ("probe_speed", "approach_speed", "force_threshold", "standoff"):
            value = getattr(self, name)
            ok = isinstance(value, numbers.Real) and math.isfinite(value)
            if not (ok and (value >= 0.0 if name == "standoff" else value > 0.0)):
                bound = ">= 0" if name == "standoff" else "> 0"
                raise ValueError(f"{name}={value!r}: expected a finite number {bound}")


@dataclasses.dataclass(frozen=True)
class TouchResult:
    """Outcome of one touch.

    Attributes:
        contact: whether the force threshold was reached.
        point: (3,) noise-free contact point on the object surface, world m (NaN if no contact).
        normal: (3,) unit outward surface normal, world (NaN if no contact).
        force: peak summed normal force during the approach (N).
        travel: finger position along the ray at the end of the approach, from the ray origin
            (m); negative if the finger met the object before reaching the origin (blocked start).
        sim_time: simulated duration of approach plus retract (s).
        steps: number of physics steps.
    """

    contact: bool
    point: np.ndarray
    normal: np.ndarray
    force: float
    travel: float
    sim_time: float
    steps: int
