"""Agents are told the task (agents.task): built from info["task"], checked at reset; `prior`."""

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401  (registers TactilePose-v0)
from agents import (
    AGENT_NAMES,
    ANY_ROTATION_PAIR_SHARE,
    TABLE_HIT_OFFSET,
    Task,
    agent_settings,
    make_agent,
)
from tiqf.quaternion import pose_to_matrix


@pytest.fixture(scope="module")
def wide():
    e = gymnasium.make("TactilePose-v0", task="wide", max_episode_steps=3)
    yield e
    e.close()


def test_task_from_info_round_trips_and_names_bad_keys(wide):
    _, info = wide.reset(seed=0)
    task = Task.from_info(info["task"])
    assert task.name == "wide" and task.prior_rotation_range_deg == 90.0
    assert task.to_dict() == info["task"]
    with pytest.raises(ValueError, match=r"missing keys \['tip_radius'\]"):
        Task.from_info({k: v for k, v in info["task"].items() if k != "tip_radius"})
    with pytest.raises(ValueError, match="truth_orientation must be"):
        Task(truth_orientation="tilted")


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_every_agent_takes_the_task_and_refuses_another(wide, name):
    obs, info = wide.reset(seed=1)
    mesh = wide.unwrapped.object_mesh
    agent = make_agent(name, mesh, np.random.default_rng(0), task=info["task"], n_candidates=50)
    assert agent.task == Task.from_info(info["task"])
    agent.reset(obs, info)  # the same task: fine
    default = make_agent(name, mesh, np.random.default_rng(0), n_candidates=50)
    with pytest.raises(ValueError, match="prior_translation_range=0.05.*'wide' has"):
        default.reset(obs, info)
    with pytest.raises(ValueError, match="info must be the env's reset info dict"):
        agent.reset(obs, np.random.default_rng(1))  # the old reset(obs, rng) call


def test_settings_follow_the_task():
    task = Task(prior_translation_range=0.1, prior_rotation_range_deg=90.0, noise_std=0.002)
    mesh = gymnasium.make("TactilePose-v0").unwrapped.object_mesh
    mi = make_agent("mi", mesh, np.random.default_rng(0), task=task)
    assert mi.config.rotation_range_deg == 90.0 and mi.config.translation_range == 0.1
    kl = make_agent("kl", mesh, np.random.default_rng(0), task=task, hit_offset=0.0)
    assert kl.config.prior_max_deg == 180.0 and kl.config.noise_std == 0.002
    assert kl.config.hit_offset == 0.0  # a field given overrides the task's


def test_the_pair_proposals_follow_a_prior_of_any_3d_rotation():
    mesh = gymnasium.make("TactilePose-v0").unwrapped.object_mesh
    rng = np.random.default_rng(0)
    for rot, share in ((30.0, 0.0), (90.0, 0.0), (180.0, ANY_ROTATION_PAIR_SHARE)):
        task = Task(prior_translation_range=0.1, prior_rotation_range_deg=rot)
        for name in ("mi", "mi_random"):
            agent = make_agent(name, mesh, rng, task=task)
            assert agent.config.mode_search_pairs == share
            assert agent.searcher.pair_share == share
    table = gymnasium.make("TactilePose-v0", task="table").reset(seed=0)[1]["task"]
    assert Task.from_info(table).prior_rotation_range_deg == 180.0  # any yaw, on the table
    assert make_agent("mi", mesh, rng, task=table).searcher.pair_share == 0.0
    task = Task(prior_translation_range=0.1, prior_rotation_range_deg=180.0)
    off = make_agent("mi", mesh, rng, task=task, mode_search_pairs=0.0)  # a field overrides it
    assert off.searcher.pair_share == 0.0
    assert "mode_search_pairs" not in agent_settings("kl", task)  # the paper agents have none


def test_the_candidate_pools_sideways_check_is_off_on_the_table_task():
    """On the table task the belief agents' pool keeps rays that meet a hypothesis without the
    1 cm sideways check; on every other task the config's 1 cm stays; a field overrides it."""
    mesh = gymnasium.make("TactilePose-v0").unwrapped.object_mesh
    rng = np.random.default_rng(0)
    table = gymnasium.make("TactilePose-v0", task="table").reset(seed=0)[1]["task"]
    for name in ("mi", "mi_random"):
        assert make_agent(name, mesh, rng, task=table).config.hit_offset == TABLE_HIT_OFFSET
        for other in (Task(), Task(prior_translation_range=0.1, prior_rotation_range_deg=180.0)):
            assert make_agent(name, mesh, rng, task=other).config.hit_offset == 0.01
    assert make_agent("mi", mesh, rng, task=table, hit_offset=0.01).config.hit_offset == 0.01
    assert agent_settings("kl", table)["hit_offset"] == 0.01  # the paper agents: their preset


def test_prior_agent_touches_nothing_and_answers_the_prior(wide):
    obs, info = wide.reset(seed=2)
    agent = make_agent("prior", wide.unwrapped.object_mesh, task=info["task"])
    agent.reset(obs, info)
    prior = pose_to_matrix(obs["prior_pose"])
    for _ in range(3):
        action = agent.act()
        assert np.all(np.abs(action[:3]) < 0.5)
        obs, reward, _, _, step_info = wide.step(action)
        agent.observe(obs)
        assert obs["contact"] == 0 and step_info["travel"] == 0.0 and reward == 0.0
        np.testing.assert_array_equal(agent.estimate, prior)
    assert agent.points.shape == (0, 3)
    np.testing.assert_allclose(np.diag(agent.rotation_covariance()), np.radians(90.0) ** 2 / 3)
