"""The agent interface: what the harness, the videos and a user's agent agree on.

:class:`TactileAgent` is the contract (a :class:`typing.Protocol`: any object with these members
is an agent, no base class needed)::

    agent.reset(obs, info)        # obs["prior_pose"] (7,); info["task"] checked
    action = agent.act()          # (6,) [origin (3) world m, unit direction (3)]
    obs, *_ = env.step(action)
    agent.observe(obs)            # the touch's contact, point (3,) and normal (3,)
    T_hat = agent.estimate        # (4, 4) T_world_object

:class:`AgentDiagnostics` lists what the harness reads when an agent has it (each optional):
``rotation_covariance()`` (3, 3) rad², ``points`` (k, 3) m, ``confidence`` in [0, 1],
``converged``, ``last_decide_ms`` and ``last_update_ms``.

:class:`BaseAgent` is the bundled agents' shared machinery: the argument checks, the episode
start (:func:`agents.task.start_episode`), the observation check (:mod:`agents.observation`),
the timing, the contact points and one typed record of the last decision (:class:`Decision`).
A subclass implements :meth:`BaseAgent._decide` and :meth:`BaseAgent._update` (and
:meth:`BaseAgent._start`, :meth:`BaseAgent._current_estimate` where it keeps more).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Protocol, runtime_checkable

import numpy as np
import trimesh

from agents.candidates import reachable_choice
from agents.observation import PointBounds, Touch, check_observation, point_bounds
from agents.task import DEFAULT_NOISE_STD, Task, start_episode

REQUIRED = ("reset", "act", "observe")
"""The methods every agent has when it is built; ``estimate`` must exist once it is reset."""


@runtime_checkable
class TactileAgent(Protocol):
    """An agent of the TactilePose benchmark (module docstring). ``isinstance(agent,
    TactileAgent)`` checks the members' presence; ``estimate`` exists once the agent is reset."""

    def reset(self, obs: dict, info: dict | None = None) -> None:
        """Start an episode from the env's reset ``obs`` and ``info``."""

    def act(self) -> np.ndarray:
        """The next touch: (6,) ``[origin (3) world m, direction (3)]``."""

    def observe(self, obs: dict) -> None:
        """Take the env's observation after the touch."""

    @property
    def estimate(self) -> np.ndarray:
        """(4, 4) T_world_object, the current pose estimate."""


class AgentDiagnostics(Protocol):
    """The optional members the harness reads when an agent has them (:func:`diagnostic`)."""

    points: np.ndarray  # (k, 3) world m: the contacts the estimate uses (videos)
    confidence: float  # in [0, 1]: how sure the agent is of its estimate
    converged: bool  # the agent's own "I know the pose" (results.csv column ``converged``)
    last_decide_ms: float  # wall time of the last act(), ms (``decide_ms``)
    last_update_ms: float  # wall time of the last observe()'s update, ms (``update_ms``)

    def rotation_covariance(self) -> np.ndarray:
        """(3, 3) rad²: covariance of the body-frame rotation error log(R̂ᵀ R) (``rot_nees``)."""


def diagnostic(agent: TactileAgent, name: str, default=None):
    """``agent``'s optional diagnostic ``name`` (:class:`AgentDiagnostics`), or ``default``."""
    return getattr(agent, name, default)


@dataclasses.dataclass(frozen=True)
class Decision:
    """The last :meth:`BaseAgent.act` of a bundled agent.

    Attributes:
        candidates: (C, 6) candidate rays [origin world m, unit direction].
        scores: (C,) the choice rule's scores (−inf where not scored; all −inf for a random
            choice).
        chosen: index of the ray taken.
        points: (C, 3) hypothetical contacts at the estimate (NaN = miss or dropped by the
            safeguards), or None for an agent that predicts none.
        decide_ms: wall time of the decision (ms).
    """

    candidates: np.ndarray
    scores: np.ndarray
    chosen: int
    points: np.ndarray | None = None
    decide_ms: float = float("nan")


def check_count(name: str, value, low: int) -> int:
    """``value`` as an int; ValueError unless it is an integer >= ``low``."""
    if not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


class BaseAgent:
    """Shared machinery of the bundled agents (module docstring).

    Args:
        object_mesh: the object's reference surface, object frame (m); copied.
        rng: the agent's only source of randomness (None: a fresh generator).
        task: the task the agent is built for (:class:`agents.task.Task` or ``info["task"]``);
            None: no task check at :meth:`reset`.
        n_candidates: candidate rays per decision (an integer >= 1).

    Attributes:
        last_decision: the :class:`Decision` of the last :meth:`act` (None before one).
        last_decide_ms: wall time of the last :meth:`act`, ms.
        last_update_ms: wall time of the update in the last :meth:`observe`, ms; NaN when
            that touch updated nothing.
        ray_filter: None (every ray can be made), or a callable (N, 6) rays -> (N,) bool that
            says which rays can be made (the harness sets the arm env's ``reachable``); then
            :meth:`act` takes the best candidate that passes
            (:func:`agents.candidates.reachable_choice`).
    """

    requires_action = False
    """Whether :meth:`observe` must follow :meth:`act` (the update needs the touch's ray)."""

    def __init__(
        self,
        object_mesh: trimesh.Trimesh,
        rng: np.random.Generator | None,
        task: Task | dict | None,
        n_candidates: int,
    ) -> None:
        if not isinstance(object_mesh, trimesh.Trimesh):
            raise ValueError(f"object_mesh must be a trimesh.Trimesh, got {type(object_mesh)!r}")
        self.n_candidates = check_count("n_candidates", n_candidates, 1)
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a np.random.Generator or None, got {type(rng)!r}")
        self.task = None if task is None else Task.from_info(task)
        self.rng = np.random.default_rng() if rng is None else rng
        self.mesh = object_mesh.copy()
        self._reach = float(np.linalg.norm(self.mesh.vertices, axis=1).max())  # m, object frame
        self._point_bounds: PointBounds | None = None
        self._prior: np.ndarray | None = None
        self._points = np.empty((0, 3))
        self._last_action: np.ndarray | None = None
        self.last_decision: Decision | None = None
        self.last_decide_ms = float("nan")
        self.last_update_ms = float("nan")
        self.ray_filter = None

    # ------------------------------------------------------------------ episode protocol
    def reset(
        self, obs: dict, info: dict | None = None, rng: np.random.Generator | None = None
    ) -> None:
        """Start an episode from ``obs["prior_pose"]`` (7,) [x, y, z, qw, qx, qy, qz].

        Args:
            obs: the env's reset observation.
            info: the env's reset info; its ``"task"`` must be the agent's :attr:`task`
                (ValueError naming the setting that differs).
            rng: if given, the generator for this episode onward (replaces the agent's).
        """
        prior = start_episode(self.task, obs, info, rng)
        if rng is not None:
            self.rng = rng
        self._start(prior)
        self._prior = prior
        self._point_bounds = point_bounds(self.task, prior, self._reach, self._noise_std())
        self._points = np.empty((0, 3))
        self._last_action = None
        self.last_decision = None
        self.last_decide_ms = self.last_update_ms = float("nan")

    def act(self) -> np.ndarray:
        """Choose the next ray: (6,) float64 ``[origin (3) world m, unit direction (3)]``."""
        self._require_reset()
        start = time.perf_counter()
        decision = self._decide()
        if self.ray_filter is not None:
            chosen = reachable_choice(
                decision.candidates,
                decision.scores,
                decision.chosen,
                decision.points,
                self.ray_filter,
                self.rng,
            )
            decision = dataclasses.replace(decision, chosen=chosen)
        ms = 1e3 * (time.perf_counter() - start)
        self.last_decide_ms = ms
        self.last_decision = dataclasses.replace(decision, decide_ms=ms)
        self._last_action = decision.candidates[decision.chosen].copy()
        return self._last_action.copy()

    def observe(self, obs: dict) -> None:
        """Take the env's observation after a touch.

        The observation is checked first (:func:`agents.observation.check_observation`: the
        env's observation space and the task's geometry); a refused one raises ValueError and
        changes nothing, so the episode goes on with the next good one.
        """
        self._require_reset()
        touch = check_observation(obs, self._point_bounds)
        if self.requires_action and self._last_action is None:
            raise ValueError("observe() must follow act(): the update needs the touch's ray")
        ray = self._last_action if self._last_action is not None else np.full(6, np.nan)
        points = self._points
        if touch.contact:
            self._points = np.vstack([points, touch.point])
        restore = self._checkpoint()
        try:
            start = time.perf_counter()
            updated = self._update(ray, touch)
        except BaseException:
            self._points = points  # the agent's own state stays as it was
            restore()
            raise
        self.last_update_ms = 1e3 * (time.perf_counter() - start) if updated else float("nan")
        self._last_action = None

    # ------------------------------------------------------------------ state
    @property
    def estimate(self) -> np.ndarray:
        """Current (4, 4) T_world_object."""
        self._require_reset()
        return self._current_estimate()

    @property
    def points(self) -> np.ndarray:
        """(k, 3) contact points so far (world, m)."""
        return self._points.copy()

    @property
    def observation_bounds(self) -> PointBounds:
        """Where this episode's measured points may lie (:func:`agents.observation.point_bounds`;
        the geometry's only when the agent knows its task)."""
        self._require_reset()
        return self._point_bounds

    # ------------------------------------------------------------------ for subclasses
    def _start(self, prior: np.ndarray) -> None:
        """Clear the subclass's episode state for the prior (4, 4) (the rng is the episode's)."""

    def _decide(self) -> Decision:
        """The decision of :meth:`act` (``decide_ms`` is filled in by :meth:`act`)."""
        raise NotImplementedError

    def _update(self, ray: np.ndarray, touch: Touch) -> bool:
        """Take the checked ``touch`` made along ``ray`` (6,) (NaN when :meth:`observe` came
        without :meth:`act`); :attr:`points` already holds a contact. Returns whether anything
        was updated (timed as ``last_update_ms``). What it changes before raising, it undoes or
        :meth:`_checkpoint` puts back."""
        raise NotImplementedError

    def _checkpoint(self):
        """A function that puts back what :meth:`_update` may change (called if it raises);
        nothing to put back unless overridden."""
        return lambda: None

    def _current_estimate(self) -> np.ndarray:
        """A fresh (4, 4) array: the estimate (the prior unless overridden)."""
        return self._prior.copy()

    def _noise_std(self) -> float:
        """The contact noise (m per axis) of the observation check: the task's, else the
        agent's config's, else the default task's."""
        if self.task is not None:
            return self.task.noise_std
        config = self.__dict__.get("config")
        return DEFAULT_NOISE_STD if config is None else config.noise_std

    def _require_reset(self) -> None:
        if self._prior is None:
            raise ValueError("call reset(obs) before act(), observe() or estimate")
