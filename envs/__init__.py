"""TactilePose simulation: MuJoCo scene, probe touches and the Gymnasium env ``TactilePose-v0``.

``import envs`` registers ``TactilePose-v0`` and its active-perception variant ``TactilePoseAP-v0``
(``envs.ap_env``: the action also predicts the pose, the reward is minus the prediction's loss)
and ``TactilePoseArm-v0`` (``envs.arm_env``: the probe on a Kinova JACO arm, the ``table`` task);
``gymnasium.make("envs:TactilePose-v0")`` imports this package itself. Importing it changes
nothing in the process: it neither reads nor writes ``os.environ`` and imports neither MuJoCo nor
dm_control (the env's modules do, without loading a GL library: ``envs._gl``). The GL backend
is chosen at the first ``render()``: ``MUJOCO_GL`` (``egl``, ``osmesa`` or ``glfw``) as set
then, ``egl`` (headless offscreen) when unset.
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "TactilePose-v0"
AP_ENV_ID = "TactilePoseAP-v0"
ARM_ENV_ID = "TactilePoseArm-v0"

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

if ARM_ENV_ID not in registry:
    register(
        id=ARM_ENV_ID,
        entry_point="envs.arm_env:TactilePoseArmEnv",
        max_episode_steps=30,
    )

__all__ = ["AP_ENV_ID", "ARM_ENV_ID", "ENV_ID"]
