"""TactilePoseArm-v0: the probe on the JACO arm (envs/arm_env.py, envs/arm_ik.py)."""

from __future__ import annotations

import copy
import csv
import math
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers the envs)

pytest.importorskip("mink")

ROOT = Path(__file__).resolve().parents[1]

# The far side of the table, pointing back at the arm: the wrist would be ~1.2 m from the
# shoulder (the JACO reaches ~0.9 m, plus the 0.26 m tool).
FAR_RAY = np.array([0.45, 0.0, 0.1, -1.0, 0.0, 0.0])
UNDER_TABLE_RAY = np.array([0.0, 0.0, -0.2, 0.0, 0.0, 1.0])  # the table is in the way


@pytest.fixture(scope="module")
def env():
    e = gymnasium.make("TactilePoseArm-v0")
    yield e
    e.close()


def _rays_at_object(pose: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 6) rays from 0.2 m around the object's position (upper half) aimed at it."""
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u[:, 2] = np.abs(u[:, 2])
    origin = pose[:3] + 0.2 * u
    return np.hstack([origin, -u])


def test_registered_with_the_table_task(env):
    obs, info = env.reset(seed=0)
    assert info["task"]["name"] == "table"
    assert info["reachable"] is True and info["arm_contact"] is False
    assert env.unwrapped.arm_configuration.shape == (6,)


@pytest.mark.slow  # over 1 s
def test_check_env_passes():
    e = gymnasium.make("TactilePoseArm-v0")
    check_env(e.unwrapped)
    e.close()


def test_unreachable_ray_is_a_step_without_a_touch(env):
    env.reset(seed=1)
    before = env.unwrapped.arm_configuration
    for ray in (FAR_RAY, UNDER_TABLE_RAY):
        assert not env.unwrapped.reachable(ray[None])[0]
        obs, reward, terminated, truncated, info = env.step(ray)
        assert info["reachable"] is False and obs["contact"] == 0
        assert info["travel"] == 0.0 and info["sim_time"] == 0.0 and reward == 0.0
        assert "true_point" not in info
    assert np.array_equal(env.unwrapped.arm_configuration, before)  # the arm stayed
    assert info["touches"] == 2


def test_reachable_rays_touch_the_object(env):
    obs, info = env.reset(seed=2)
    rays = _rays_at_object(info["object_pose"], 40, np.random.default_rng(0))
    ok = env.unwrapped.reachable(rays)
    assert 0 < ok.sum() < len(rays)  # the arm reaches one side of the object, not the other
    contacts = 0
    for _ in range(5):  # each from where the last left the arm
        ray = rays[np.argmax(env.unwrapped.reachable(rays))]
        obs, _, _, _, info = env.step(ray)
        assert info["reachable"] or info["arm_contact"]
        contacts += int(obs["contact"])
    assert contacts >= 3


def test_tool_pose_of_the_solution_is_on_the_ray(env):
    env.reset(seed=3)
    arm = env.unwrapped.arm
    ray = np.array([-0.1, 0.05, 0.25, 0.3, -0.1, -1.0])
    direction = ray[3:] / np.linalg.norm(ray[3:])
    q = arm.solve(ray[:3], direction)
    assert q is not None
    point, axis = arm.tool_pose(q)
    assert np.linalg.norm(point - ray[:3]) <= 1e-3
    assert math.acos(min(1.0, axis @ direction)) <= math.radians(0.6)
    lower, upper = env.unwrapped.arm_scene.lower, env.unwrapped.arm_scene.upper
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)


def test_reachable_agrees_with_step(env):
    """step's info["reachable"] is reachable() asked just before, unless the object got in the
    way of the arm (arm_contact)."""
    obs, info = env.reset(seed=4)
    rng = np.random.default_rng(1)
    rays = np.vstack([_rays_at_object(info["object_pose"], 30, rng), _sampled(env, 20, rng)])
    agree = 0
    for ray in rays:
        predicted = bool(env.unwrapped.reachable(ray[None])[0])
        _, _, _, truncated, info = env.step(ray)
        if info["arm_contact"]:
            assert not info["reachable"]
        else:
            assert info["reachable"] == predicted
            agree += 1
        if truncated:
            env.reset(seed=5)
    assert agree >= 40


@pytest.mark.slow  # 0.4-0.6 s: test-fast keeps under 25 s
def test_reachable_is_a_function_of_the_ray(env):
    obs, info = env.reset(seed=8)
    rays = _rays_at_object(info["object_pose"], 30, np.random.default_rng(3))
    first = env.unwrapped.reachable(rays)
    for ray in rays[first][:3]:
        env.step(ray)
    env.unwrapped.arm._cache.clear()  # solved afresh, after other touches
    np.testing.assert_array_equal(env.unwrapped.reachable(rays[::-1])[::-1], first)
    other = gymnasium.make("TactilePoseArm-v0", object="block")  # another object, same arm
    other.reset(seed=9)
    np.testing.assert_array_equal(other.unwrapped.reachable(rays), first)
    other.close()


def _sampled(env, n: int, rng: np.random.Generator) -> np.ndarray:
    low, high = env.action_space.low, env.action_space.high
    return rng.uniform(low, high, (n, 6))


@pytest.mark.slow  # over 1 s
def test_sampled_actions_step(env):
    env.action_space.seed(0)
    env.reset(seed=6)
    for i in range(1000):
        _, reward, _, truncated, info = env.step(env.action_space.sample())
        assert reward <= 0.0 and isinstance(info["reachable"], bool)
        if truncated:
            env.reset(seed=6 + i)


@pytest.mark.slow  # 0.4-0.6 s: test-fast keeps under 25 s
def test_deepcopy_continues_with_the_arm(env):
    obs, info = env.reset(seed=7)
    rays = _rays_at_object(info["object_pose"], 20, np.random.default_rng(2))
    env.step(rays[np.argmax(env.unwrapped.reachable(rays))])
    twin = copy.deepcopy(env)
    assert np.array_equal(twin.unwrapped.arm_configuration, env.unwrapped.arm_configuration)
    for ray in rays[:6]:
        a, b = env.step(ray), twin.step(ray)
        assert a[4]["reachable"] == b[4]["reachable"]
        np.testing.assert_array_equal(a[0]["point"], b[0]["point"])
    twin.close()


@pytest.mark.slow  # over 1 s
def test_pickle_continues_and_make_vec_steps():
    import pickle

    e = gymnasium.make("TactilePoseArm-v0")
    _, info = e.reset(seed=12)
    ray = np.r_[info["object_pose"][:3] + [0.0, 0.0, 0.2], 0.0, 0.0, -1.0]  # from above
    e.step(ray)
    twin = pickle.loads(pickle.dumps(e))
    a, b = e.step(ray), twin.step(ray)
    assert a[4]["reachable"] and b[4]["reachable"]
    np.testing.assert_array_equal(a[0]["point"], b[0]["point"])
    e.close()
    twin.close()
    vec = gymnasium.make_vec("TactilePoseArm-v0", num_envs=2, vectorization_mode="sync")
    vec.reset(seed=0)
    info = vec.step(vec.action_space.sample())[4]
    assert info["reachable"].shape == (2,) and info["arm_contact"].dtype == bool
    vec.close()


def test_reachable_refuses_bad_rays(env):
    with pytest.raises(ValueError, match="expected"):
        env.unwrapped.reachable(np.zeros(6))
    with pytest.raises(ValueError, match="direction"):
        env.unwrapped.reachable(np.zeros((1, 6)))


@pytest.mark.slow
def test_ten_thousand_sampled_actions_step():
    e = gymnasium.make("TactilePoseArm-v0", max_episode_steps=10**4)
    e.action_space.seed(1)
    e.reset(seed=0)
    reachable = 0
    for _ in range(10**4):
        info = e.step(e.action_space.sample())[4]
        reachable += info["reachable"]
    assert reachable > 0
    e.close()


@pytest.mark.slow
def test_rollouts_on_the_arm_write_reachable_and_arm_contact(tmp_path):
    out = tmp_path / "arm"
    cmd = [sys.executable, str(ROOT / "scripts" / "rollouts.py"), "--env", "TactilePoseArm-v0"]
    cmd += ["--task", "table", "--criteria", "prior,mi", "--runs", "2", "--touches", "4"]
    cmd += ["--workers", "1", "--videos", "0", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2 * 4
    assert {r["reachable"] for r in rows} <= {"0", "1"}
    assert {r["arm_contact"] for r in rows} <= {"0", "1"}
    mi = [r for r in rows if r["criterion"] == "mi"]
    assert sum(r["reachable"] == "1" for r in mi) >= 6  # mi takes the rays the arm reaches
    prior = [r for r in rows if r["criterion"] == "prior"]
    assert all(r["contact"] == "0" for r in prior)


@pytest.mark.slow  # over 1 s
def test_the_arm_is_drawn_where_it_touched():
    from _gl import require_gl

    require_gl()
    e = gymnasium.make("TactilePoseArm-v0", render_mode="rgb_array", width=160, height=120)
    obs, info = e.reset(seed=10)
    rest = e.render()
    rays = _rays_at_object(info["object_pose"], 20, np.random.default_rng(4))
    ray = rays[np.argmax(e.unwrapped.reachable(rays))]
    obs, _, _, _, info = e.step(ray)
    assert info["reachable"]
    moved = e.render()
    assert rest.shape == (120, 160, 3) and rest.std() > 10.0
    assert np.mean(np.any(rest != moved, axis=2)) > 0.01  # the arm went to the ray's start
    e.close()


@pytest.mark.slow  # 0.4-0.6 s: test-fast keeps under 25 s
def test_the_arm_visuals_change_no_touch():
    """The visual copies (mocap bodies without contact) leave the touch bit for bit."""
    from envs.probe import Probe

    arm = gymnasium.make("TactilePoseArm-v0").unwrapped
    plain = gymnasium.make("TactilePose-v0", task="table").unwrapped
    _, info = arm.reset(seed=11)
    plain.reset(seed=11)
    assert isinstance(plain.probe, Probe) and arm.probe.skip_free_collisions
    rays = _rays_at_object(info["object_pose"], 20, np.random.default_rng(5))
    for ray in rays[arm.reachable(rays)][:4]:
        a, b = arm.step(ray), plain.step(ray)
        np.testing.assert_array_equal(a[0]["point"], b[0]["point"])
        assert a[4]["sim_time"] == b[4]["sim_time"]
    arm.close()
    plain.close()


@pytest.mark.slow  # over 1 s
def test_the_readme_arm_picture_script_draws_the_marks():
    """docs/examples/arm_frame.py (the README's arm picture) draws a frame with its touch marks."""
    import importlib.util

    from _gl import require_gl

    from envs.render import HIT_RGB, MISS_RGB

    require_gl()
    path = ROOT / "docs" / "examples" / "arm_frame.py"
    spec = importlib.util.spec_from_file_location("arm_frame", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    frame = module.arm_frame("bunny", seed=1, touches=2)
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.std() > 10.0
    marks = [np.all(np.abs(frame.astype(int) - c) < 30, axis=2).sum() for c in (HIT_RGB, MISS_RGB)]
    assert sum(marks) > 20  # two marks, a few dozen pixels each


@pytest.mark.slow  # over 1 s
def test_a_users_base_agent_on_the_arm_gets_the_reach_filter():
    """A user's agent with a ``ray_filter`` (a BaseAgent subclass) takes only reachable rays
    too: the harness hands it the arm's ``reachable`` as it does the bundled agents."""
    from agents import make_agent, registry
    from agents.harness.rollout import EpisodeRunner, EpisodeSpec, RolloutSettings

    def factory(mesh, rng, task=None, **fields):
        return make_agent("random", mesh, rng, task=task, **fields)

    seen = []

    class Hooks:
        def on_reset(self, obs, info, agent):
            seen.append(agent.ray_filter)

        def before_touch(self, *args):
            pass

        def after_touch(self, touch, obs, info, agent, row):
            seen.append(row["reachable"])

    registry.register("users_random", factory)
    try:
        settings = RolloutSettings(env="TactilePoseArm-v0", task="table", touches=3)
        runner = EpisodeRunner(settings)
        runner.run(EpisodeSpec(criterion="users_random", run=0, seed=3), Hooks())
    finally:
        registry.unregister("users_random")
    assert seen[0] is not None  # the env's reachable, not "every ray"
    assert all(r == 1 for r in seen[1:])  # every chosen ray could be made
