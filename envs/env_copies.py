"""The episode state of a :class:`envs.tactile_pose_env.TactilePoseEnv` that copies carry.

``copy.deepcopy`` and pickle rebuild the env from its constructor arguments (gymnasium's
``EzPickle``) and then put back what the episode changed, so that the copy continues it bit for
bit (a free object's state, ``envs.object_dynamics``, is in ``data``); the GL context and the
frame callback are not copied.
"""

from __future__ import annotations

import math

from envs._mujoco import mujoco


def episode_state(env) -> dict:
    """What the episode of ``env`` changed since construction (a dict of copies' inputs)."""
    return {
        "pose": env._pose,
        "prior": env._prior,
        "start_pose": env._start_pose,
        "touches": env._touches,
        "np_random": env._np_random,
        "np_random_seed": env._np_random_seed,
        "action_space": env.action_space,
        "observation_space": env.observation_space,
        "search_region": env.probe.search_region,
        "data": env.data,
        "drawn_region": env._renderer.search_region,
        "overlay": env._renderer.overlay,
        "frame_dt": env._frame_dt,
        "spec": env.spec,
    }


def restore_episode(env, ep: dict) -> None:
    """Put :func:`episode_state`'s ``ep`` back into ``env``, freshly built from the same
    constructor arguments."""
    env._pose, env._prior = ep["pose"].copy(), ep["prior"].copy()
    env._start_pose = ep.get("start_pose", ep["pose"]).copy()  # object_moved's origin
    env._touches, env._frame_dt, env.spec = ep["touches"], ep["frame_dt"], ep["spec"]
    env._np_random, env._np_random_seed = ep["np_random"], ep["np_random_seed"]
    env.action_space, env.observation_space = ep["action_space"], ep["observation_space"]
    env._place_object()
    if math.isfinite(ep["search_region"][1]):  # else never reset: all of space, as built
        env.probe.set_search_region(*ep["search_region"])
    env._renderer.search_region = ep["drawn_region"]
    env._renderer.set_overlay(**ep["overlay"])
    mujoco.mj_copyData(env.data, env.model, ep["data"])
