"""The Gymnasium environment ``TactilePoseAP-v0`` (see :class:`TactilePoseAPEnv`)."""

from __future__ import annotations

import copy
from collections.abc import Mapping

import gymnasium
import numpy as np
from gymnasium import spaces

from envs.pose_loss import PoseLoss, check_loss_settings, check_poses, surface_points, symmetry_kind
from envs.tactile_pose_env import TactilePoseEnv

LOSS_SEED = 0  # the model points of the loss are the same in every env of one object


class TactilePoseAPEnv(gymnasium.Env):
    r"""Active perception on ``TactilePose-v0``: each step touches and predicts the pose.

    ## Description
    The task of :class:`envs.tactile_pose_env.TactilePoseEnv` (its docstring is the physics and the
    observation) in the convention of ap_gym (active perception gym): the agent's action is a ray
    *and* a prediction of the object's true pose, and the reward is a small base reward minus the
    prediction's loss. A policy earns reward only by predicting the pose well, and it predicts well
    only by touching: the prior alone scores the prior's loss on every step.

    The prediction of step k is made with the ray, before its touch: it is what the agent believes
    after the observations of steps < k. The target is fixed through an episode.

    ## Action Space
    `Dict({"action": Box(6,) float32, "prediction": Box(-1, 1, (7,), float32)})`:

    * `"action"`: the ray, exactly the action of `TactilePose-v0` (same space, same checks).
    * `"prediction"`: a pose [x, y, z, qw, qx, qy, qz] (m; quaternion of any nonzero length, it is
      normalised; q and -q are one rotation), as `obs["prior_pose"]`. Any real dtype. The box
      bounds the workspace (+-0.5 m) and unit quaternions with a margin; predictions outside it
      are scored as they are (never clipped). `ValueError` naming `action['prediction']` for a
      wrong shape, a non-finite value, a zero quaternion or a position beyond +-1e6 m.

    The action must be a mapping with exactly these two keys. A refused action changes nothing:
    the prediction is checked before the touch, and the ray by the base env before it moves.

    ## Observation Space
    That of `TactilePose-v0`, unchanged: contact, point, normal, force, prior_pose.

    ## Rewards
    r_k = r_base,k − loss(prediction_k, truth), in metres:

    * r_base,k = −`time_cost` `sim_time`_k: touching costs `time_cost` m of reward per simulated
      second (0.01 m/s by default: a touch of ~1.2 s, typical of the `mi` agent, costs 1.2 cm,
      against the prior's ADD of ~6 cm per step on the bunny with the default prior ranges); a
      ray that misses the search region costs 0.
    * loss = ADD (objects without symmetry) or ADD-S / ADI (symmetric ones: "continuous" or
      "discrete" in the asset's symmetry declaration), mean over `loss_points` points sampled
      uniformly by area on `object_mesh` with a fixed seed (`envs.pose_loss`). `pose_loss`
      forces one metric for every object.

    ## Info
    The base env's info (`object_pose`, `true_point`, `travel`, `sim_time`, `touches`, ...) plus
    `prediction`: `{"target": (7,) true pose, "loss": float (m)}` (at `reset`: the target only)
    and `base_reward` (float, the time cost's reward; after a step only).

    ## Starting State, Episode End, Rendering
    As `TactilePose-v0`: `reset(seed=...)` draws everything from the base env's `np_random`
    (also this env's `np_random`); `terminated` is always False and the registration's TimeLimit
    truncates after 30 steps; `render`, `set_overlay` and `set_frame_callback` are the base env's.

    ## Arguments
    | Argument | Default | Bounds | Meaning |
    |----------|---------|--------|---------|
    | `time_cost` | 0.01 | finite, >= 0 | reward per simulated second of touching (m/s) |
    | `pose_loss` | `"auto"` | `auto`, `add`, `adi` | `auto`: ADD, or ADD-S for symmetric objects |
    | `loss_points` | 1000 | 1..100000 | model points of the loss (surface samples) |
    | `**env_kwargs` | | | every argument of `TactilePose-v0` (`object`, `noise_std`, ...) |

    A value out of bounds raises `ValueError` naming the keyword.

    ## Attributes (ap_gym's names)
    `inner_action_space` (the ray's Box), `prediction_space`, `prediction_target_space`,
    `loss_fn` (:class:`envs.pose_loss.PoseLoss`: `loss_fn(prediction, target)` in m, batched over
    leading axes), `base_env` (the `TactilePoseEnv`), `object_mesh`, `asset`, `symmetry`.

    ## Copies
    `copy.deepcopy` and pickle continue the episode bit for bit, as the base env's.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        time_cost: float = 0.01,
        pose_loss: str = "auto",
        loss_points: int = 1000,
        **env_kwargs,
    ):
        check_loss_settings(time_cost, pose_loss, loss_points)
        self.base_env = TactilePoseEnv(**env_kwargs)
        self.time_cost = float(time_cost)
        self.render_mode = self.base_env.render_mode
        self.symmetry = symmetry_kind(self.base_env.asset)
        if pose_loss == "auto":
            pose_loss = "add" if self.symmetry == "none" else "adi"
        points = surface_points(self.base_env.object_mesh, int(loss_points), LOSS_SEED)
        self.loss_fn = PoseLoss(points, pose_loss)

        self.inner_action_space = copy.deepcopy(self.base_env.action_space)
        self.prediction_space = spaces.Box(-1.0, 1.0, (7,), np.float32)
        self.prediction_target_space = spaces.Box(-1.0, 1.0, (7,), np.float64)
        self.action_space = spaces.Dict(
            {"action": self.inner_action_space, "prediction": self.prediction_space}
        )
        self.observation_space = self.base_env.observation_space

    # The one generator is the base env's: check_env and users see it as this env's.
    @property
    def _np_random(self):
        return self.base_env._np_random

    @_np_random.setter
    def _np_random(self, value) -> None:
        self.base_env._np_random = value

    @property
    def _np_random_seed(self):
        return self.base_env._np_random_seed

    @_np_random_seed.setter
    def _np_random_seed(self, value) -> None:
        self.base_env._np_random_seed = value

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.base_env.reset(seed=seed, options=options)
        info["prediction"] = {"target": info["object_pose"].copy()}
        return obs, info

    def step(self, action):
        if not isinstance(action, Mapping) or set(action) != {"action", "prediction"}:
            keys = sorted(action) if isinstance(action, Mapping) else type(action).__name__
            raise ValueError(f"action {keys!r}: expected a dict with keys 'action', 'prediction'")
        prediction = check_poses(action["prediction"], "action['prediction']")
        if prediction.shape != (7,):
            raise ValueError(f"action['prediction'] of shape {prediction.shape}: expected (7,)")
        obs, _, terminated, truncated, info = self.base_env.step(action["action"])
        target = info["object_pose"].copy()
        loss = self.loss_fn(prediction, target)
        base_reward = -self.time_cost * info["sim_time"]  # r_base = -c sim_time
        info["prediction"] = {"target": target, "loss": loss}
        info["base_reward"] = base_reward
        return obs, base_reward - loss, terminated, truncated, info  # r = r_base - loss

    # ------------------------------------------------------------- the base env's
    @property
    def object_mesh(self):
        """The object's reference surface (``trimesh.Trimesh``, object frame, m)."""
        return self.base_env.object_mesh

    @property
    def asset(self):
        """The object's asset (``envs.objects.ObjectAsset``)."""
        return self.base_env.asset

    def render(self):
        """uint8 (height, width, 3) with ``render_mode="rgb_array"``, else None (base env's)."""
        return self.base_env.render()

    def set_overlay(self, estimate=None, initial=None, rays=(), points=(), marks=()) -> None:
        """The base env's :meth:`~envs.tactile_pose_env.TactilePoseEnv.set_overlay`."""
        self.base_env.set_overlay(
            estimate=estimate, initial=initial, rays=rays, points=points, marks=marks
        )

    def set_frame_callback(self, callback, fps: float = 30.0) -> None:
        """The base env's :meth:`~envs.tactile_pose_env.TactilePoseEnv.set_frame_callback`."""
        self.base_env.set_frame_callback(callback, fps)

    def close(self) -> None:
        self.base_env.close()
