"""The ``table`` task (envs.table, envs.tasks, agents.table_prior): stable poses, draws on the
table, rays the table blocks, the belief's planar prior, an episode of each agent kind."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401  (registers TactilePose-v0)
from agents import make_agent
from agents.belief_moves import offsets_to_poses
from agents.table_prior import (
    TablePrior,
    TableRaySampler,
    ray_sampler,
    sample_offsets,
    support_translation_range,
)
from agents.task import Task
from envs import table as table_mod
from envs.objects import resolve_object
from envs.tasks import resolve_task
from tiqf.quaternion import pose_to_matrix

MM = 1e-3


def _lowest(mesh, T: np.ndarray) -> float:
    """Lowest z (m) of ``mesh``'s vertices at the pose T (4, 4)."""
    return float((mesh.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min())


@pytest.fixture(scope="module")
def table_env():
    env = gymnasium.make("TactilePose-v0", object="block", task="table", max_episode_steps=50)
    yield env
    env.close()


def test_stable_poses_rest_on_z0_and_are_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(table_mod, "_MEMO", {})
    mesh = resolve_object("block").reference_mesh
    transforms, probs = table_mod.stable_poses(mesh)
    assert len(probs) >= 2 and abs(probs.sum() - 1.0) < 1e-9 and np.all(np.diff(probs) <= 0)
    assert probs.min() >= table_mod.MIN_PROBABILITY
    for T in transforms:
        assert abs(_lowest(mesh, T)) < 1e-6 and np.allclose(T[:2, 3], 0.0)
    assert len(list((tmp_path / "tactilepose/objects/stable_poses").glob("*.json"))) == 1
    monkeypatch.setattr(table_mod, "_MEMO", {})  # a new process: read back from the disk cache
    again, again_probs = table_mod.stable_poses(mesh)
    np.testing.assert_allclose(again, transforms, atol=1e-12)
    np.testing.assert_allclose(again_probs, probs, atol=1e-15)


def test_the_table_task_knows_no_yaw():
    assert resolve_task("table").truth_orientation == "stable"
    with pytest.raises(ValueError, match="prior_rotation_range_deg=30"):
        resolve_task("table", prior_rotation_range_deg=30.0)
    with pytest.raises(ValueError, match="table must be None or"):
        Task(name="standard", table={"height": 0.0})  # a table needs the 'stable' rule
    assert "table" not in Task().to_dict()  # the other tasks' info["task"] is unchanged


def test_prior_hypotheses_are_on_the_table():
    lying = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0.02], [0, 0, 0, 1.0]])
    standing = np.diag([1.0, 1.0, 1.0, 1.0])
    standing[2, 3] = 0.05
    table = {
        "height": 0.1,
        "half_size": [0.4, 0.4, 0.01],
        "region": 0.1,
        "transforms": [lying.tolist(), standing.tolist()],
        "probabilities": [0.7, 0.3],
    }
    task = Task(prior_rotation_range_deg=180.0, truth_orientation="stable", name="t", table=table)
    prior = TablePrior.from_task(task)
    assert support_translation_range(task) == pytest.approx(0.05)  # max(0.05, 0.05 - 0.02)
    T0 = np.eye(4)
    T0[:3, 3] = [0.03, -0.02, 0.12]
    rng = np.random.default_rng(0)
    half = np.array([0.05] * 3 + [np.pi] * 3)
    theta = sample_offsets(T0, half, 400, rng, prior)
    poses = offsets_to_poses(T0, theta)
    heights = np.sort(np.unique(np.round(poses[:, 2, 3], 9)))
    np.testing.assert_allclose(heights, [0.12, 0.15], atol=1e-9)  # h + each pose's height
    assert np.all(np.abs(poses[:, :2, 3] - T0[:2, 3]) <= 0.05 + 1e-12)
    np.testing.assert_allclose(np.abs(poses[:, 2, :3]).max(axis=1), 1.0, atol=1e-9)  # no tilt
    share = np.mean(np.isclose(poses[:, 2, 3], 0.12))
    assert 0.6 < share < 0.8  # the probabilities


@pytest.mark.slow
def test_draws_rest_on_the_table(table_env):
    mesh = table_env.unwrapped.object_mesh
    for seed in range(20):
        obs, info = table_env.reset(seed=seed)
        table = info["task"]["table"]
        T, P = pose_to_matrix(info["object_pose"]), pose_to_matrix(obs["prior_pose"])
        assert abs(_lowest(mesh, T) - table["height"]) < 1 * MM
        assert abs(_lowest(mesh, P) - table["height"]) < 1 * MM
        assert np.all(np.abs(T[:2, 3]) <= table["region"] + 1e-12)
        assert np.all(np.abs(P[:2, 3] - T[:2, 3]) <= info["task"]["prior_translation_range"])


@pytest.mark.slow
def test_the_table_blocks_rays_and_cannot_be_entered(table_env):
    obs, info = table_env.reset(seed=3)
    centre = info["object_pose"][:3]
    down = np.concatenate([[centre[0], centre[1], 0.4], [0.0, 0.0, -1.0]])
    up = np.concatenate([[centre[0], centre[1], -0.3], [0.0, 0.0, 1.0]])
    inside = np.concatenate([[centre[0] + 0.1, centre[1], -0.005], [-1.0, 0.0, 0.0]])
    obs, *_, step = table_env.step(down)
    assert obs["contact"] == 1
    obs, *_, step = table_env.step(up)  # blocked by the table under the object: a miss
    assert obs["contact"] == 0 and obs["force"][0] > 0.0 and 0.25 < step["travel"] < 0.3
    obs, *_, step = table_env.step(inside)  # the tip cannot start inside the table: no move
    assert obs["contact"] == 0 and step["travel"] == 0.0 and step["sim_time"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mi", "kl", "prior"])
def test_an_episode_runs_and_the_belief_starts_on_the_table(table_env, name):
    obs, info = table_env.reset(seed=0)
    mesh = table_env.unwrapped.object_mesh
    agent = make_agent(name, mesh, np.random.default_rng(0), task=info["task"])
    agent.reset(obs, info)
    if name == "mi":
        prior = pose_to_matrix(obs["prior_pose"])
        for T in agent.belief.poses:
            assert abs(_lowest(mesh, T) - info["task"]["table"]["height"]) < 1 * MM
            assert np.all(np.abs(T[:2, 3] - prior[:2, 3]) <= 0.05 + 1e-9)
    for _ in range(4):
        obs, *_ = table_env.step(agent.act())
        agent.observe(obs)
    assert agent.estimate.shape == (4, 4) and np.all(np.isfinite(agent.estimate))
    if name == "mi":  # moved, resampled and re-seeded: still on the table, and so the estimate
        height = info["task"]["table"]["height"]
        for T in [*agent.belief.poses, agent.estimate]:
            assert abs(_lowest(mesh, T) - height) < 1 * MM


def test_candidate_rays_start_above_the_table():
    table = {"height": 0.0, "transforms": [np.eye(4).tolist()], "probabilities": [1.0]}
    task = Task(prior_rotation_range_deg=180.0, truth_orientation="stable", name="t", table=table)
    sampler = ray_sampler(np.array([[-0.05, -0.05, -0.03], [0.05, 0.05, 0.03]]), task)
    assert isinstance(sampler, TableRaySampler)
    assert not isinstance(ray_sampler(sampler.bounds, Task()), TableRaySampler)  # no table
    T = np.eye(4)
    T[2, 3] = 0.03  # the box rests on the table
    rays = sampler.sample(T, 2000, np.random.default_rng(0))
    assert rays[:, 2].min() >= 2 * task.tip_radius and np.all(np.abs(rays[:, :3]) < 0.5)
    poses = np.repeat(T[None], 300, axis=0)
    rays, o_obj, d_obj = sampler.sample_at(poses, np.random.default_rng(1))
    assert rays[:, 2].min() >= 2 * task.tip_radius
    np.testing.assert_allclose(rays[:, :3], o_obj + T[:3, 3], atol=1e-12)  # the same lines
