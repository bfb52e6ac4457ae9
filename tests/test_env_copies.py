"""Copies of TactilePose-v0 mid-episode (deepcopy, pickle) continue it bit for bit; make_vec."""

import copy
import pickle

import gymnasium
import numpy as np
import pytest
from _gl import require_gl
from test_blocked_start import interior_actions
from test_env import OBS_KEYS, aimed_rays, assert_same, pose_matrix

import envs  # noqa: F401  (registers TactilePose-v0)

pytestmark = pytest.mark.slow

COPIES = {"deepcopy": copy.deepcopy, "pickle": lambda e: pickle.loads(pickle.dumps(e))}


def episode_actions(env, seed, n_hits, rng):
    """Reset ``env`` with ``seed``; (hits, a miss, a blocked start) actions for its true pose."""
    _, info = env.reset(seed=seed)
    T = pose_matrix(info["object_pose"])
    mesh = env.unwrapped.object_mesh
    miss = np.array([0.3, 0.0, 0.0, 1.0, 0.0, 0.0])
    return np.vstack([aimed_rays(mesh, T, n_hits, rng), miss, interior_actions(mesh, T, 1, rng)])


def steps(env, actions):
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, {**info, "terminated": terminated, "truncated": truncated}, reward))
    return out


@pytest.mark.parametrize("wrapped", [True, False], ids=["make", "unwrapped"])
@pytest.mark.parametrize("how", sorted(COPIES))
def test_copy_continues_the_episode(how, wrapped):
    original = gymnasium.make("TactilePose-v0")
    rng = np.random.default_rng(7)
    before = episode_actions(original, 31, 3, rng)
    after = episode_actions(original, 31, 4, rng)[::-1]
    original.reset(seed=31)
    original.action_space.seed(8)
    steps(original, before)  # mid-episode: hits, a miss, a blocked start
    source = original if wrapped else original.unwrapped
    clone = COPIES[how](source)
    u, c = original.unwrapped, clone.unwrapped
    assert c is not u and c.data is not u.data and c.model is not u.model
    assert c.np_random.bit_generator.state == u.np_random.bit_generator.state
    assert c.np_random_seed == u.np_random_seed == 31 and c.spec == u.spec
    assert c._touches == u._touches == len(before)
    if wrapped:  # the TimeLimit's count goes on too
        assert clone._elapsed_steps == original._elapsed_steps == len(before)
    for name in ("qpos", "qvel", "act", "ctrl", "mocap_pos", "mocap_quat", "time", "contact"):
        a, b = getattr(u.data, name), getattr(c.data, name)
        if name == "contact":
            a, b = a.pos, b.pos
        np.testing.assert_array_equal(a, b, err_msg=name)
    np.testing.assert_array_equal(c.model.body_pos, u.model.body_pos)
    np.testing.assert_array_equal(c.model.body_quat, u.model.body_quat)
    for x, y in zip(c.probe.search_region, u.probe.search_region, strict=True):
        np.testing.assert_array_equal(x, y)
    # Same actions on both, including the action space's own RNG: the same episode, bit for bit.
    tail = np.vstack([after, [clone.action_space.sample()]])
    assert np.array_equal(tail[-1], source.action_space.sample())
    assert_same(steps(original if wrapped else u, tail), steps(clone, tail))
    original.close()
    clone.close()


def test_copy_before_reset_and_with_rendering():
    """A copy of a never-reset env is a fresh env; a copy of a rendering env renders the same
    frame, its GL context made anew on its first render (the original's is not copied)."""
    fresh = copy.deepcopy(gymnasium.make("TactilePose-v0").unwrapped)
    assert fresh.reset(seed=0)[0].keys() == OBS_KEYS
    require_gl()
    e = gymnasium.make("TactilePose-v0", render_mode="rgb_array", width=96, height=64)
    actions = episode_actions(e, 5, 2, np.random.default_rng(5))
    e.reset(seed=5)
    steps(e, actions)
    e.unwrapped.set_overlay(points=[[0.0, 0.0, 0.1]], rays=[actions[0]])
    frame = e.render()
    clone = copy.deepcopy(e)
    assert clone.unwrapped._renderer._renderer is None  # no GL state copied
    np.testing.assert_array_equal(clone.render(), frame)
    e.close()
    clone.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode):
    """gymnasium.make_vec, sync and async with the spawn start method: reset and a step."""
    kwargs = {"vector_kwargs": {"context": "spawn"}} if mode == "async" else {}
    vec = gymnasium.make_vec("TactilePose-v0", num_envs=2, vectorization_mode=mode, **kwargs)
    try:
        obs, info = vec.reset(seed=[3, 4])
        assert obs["point"].shape == (2, 3) and info["object_pose"].shape == (2, 7)
        assert list(info["task"]["name"]) == ["standard", "standard"]  # the nested dict, stacked
        at = info["object_pose"][:, :3]  # aimed at the truth (0) and away from it (1)
        towards = np.r_[at[0] + [0.3, 0.01, 0.02], -1.0, 0.0, 0.0]
        away = np.r_[at[1] + [0.3, 0.0, 0.0], 1.0, 0.0, 0.0]
        actions = np.array([towards, away])
        obs, reward, terminated, truncated, info = vec.step(actions)
        assert list(obs["contact"]) == [1, 0] and not terminated.any() and not truncated.any()
        # true_point only with a contact: Gymnasium masks the env without one.
        assert list(info["_true_point"]) == [True, False]
        assert np.all(reward <= 0.0) and reward[1] == 0.0
    finally:
        vec.close()
