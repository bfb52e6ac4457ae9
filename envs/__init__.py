"""TactilePose simulation: MuJoCo scene, probe touches and the Gymnasium env ``TactilePose-v0``.

``import envs`` registers ``TactilePose-v0`` and its active-perception variant ``TactilePoseAP-v0``
(``envs.ap_env``: the action also predicts the pose, the reward is minus the prediction's loss);
``gymnasium.make("envs:TactilePose-v0")`` imports this package itself. ``MUJOCO_GL`` defaults to
``egl`` (headless offscreen rendering) unless set already; MuJoCo and dm_control are imported
without loading any GL library, which is loaded at the first ``render()`` only (``envs._gl``
explains why).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

from envs._gl import import_without_gl  # noqa: E402

import_without_gl()

from gymnasium.envs.registration import register, registry  # noqa: E402

ENV_ID = "TactilePose-v0"
AP_ENV_ID = "TactilePoseAP-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="envs.tactile_pose_env:TactilePoseEnv",
        max_episode_steps=30,
    )
if AP_ENV_ID not in registry:
    register(
        id=AP_ENV_ID,
        entry_point="envs.ap_env:TactilePoseAPEnv",
        max_episode_steps=30,
    )

__all__ = ["AP_ENV_ID", "ENV_ID"]
