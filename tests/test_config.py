"""Presets of the agents' settings (agents.config) and the settings the harness passes on."""

from __future__ import annotations

import pytest

from agents.config import TASK_SETTINGS, BeliefAgentConfig, TouchAgentConfig
from agents.harness.rollout import RolloutSettings
from agents.presets import PRESETS, get_preset
from agents.task import Task
from agents.task import Task as EnvSettings


def test_default_preset_derives_the_thresholds_from_the_env():
    paper_env = EnvSettings()
    kw = PRESETS["default"].touch_agent_kwargs(paper_env)
    assert kw["free_space_margin"] == pytest.approx(0.015)  # 3 σ at 5 mm: the old constant
    assert kw["prior_max_deg"] == pytest.approx(60.0)  # 2 x 30°: the old constant
    wide = PRESETS["default"].touch_agent_kwargs(EnvSettings(0.002, 0.004, 0.05, 45.0))
    assert wide["free_space_margin"] == pytest.approx(0.006)
    assert wide["prior_max_deg"] == pytest.approx(90.0)  # the ±45° Euler box reaches ~78°


def test_paper_preset_adds_nothing():
    kw = PRESETS["paper"].touch_agent_kwargs(EnvSettings())
    assert kw["hit_offset"] == 0.0 and kw["min_incidence_cos"] == 0.0
    assert kw["random_after_miss"] is False
    assert kw["free_space_margin"] is None and kw["prior_max_deg"] is None
    assert kw["tiqf_kwargs"] == {"restarts": 6, "restart_deg": 30.0, "prune_after": 5}


def test_harness_passes_env_settings_to_every_agent():
    s = RolloutSettings(prior_rotation_range_deg=20.0, tip_radius=0.005, preset="paper")
    assert s.env_kwargs()["prior_rotation_range_deg"] == 20.0
    assert s.env_kwargs()["tip_radius"] == 0.005
    mi = s.agent_kwargs("mi")
    task = Task.from_info(s.task_info())
    assert mi == {"n_candidates": s.candidates, "confidence_metric": "add"}  # no task restated
    assert s.agent_kwargs("mi", symmetric=True)["confidence_metric"] == "adi"
    cfg = BeliefAgentConfig(task=task)  # the agent's config reads them from the task
    assert cfg.rotation_range_deg == 20.0 and cfg.tip_radius == 0.005
    assert s.agent_kwargs("kl")["hit_offset"] == 0.0


def test_unknown_preset_and_bad_settings_raise():
    with pytest.raises(ValueError, match="preset"):
        get_preset("icra")
    with pytest.raises(ValueError, match="preset"):
        RolloutSettings(preset="icra")
    with pytest.raises(ValueError, match="tip_radius"):
        EnvSettings(tip_radius=0.0)


def test_touch_agent_config_is_the_one_place_for_settings():
    """Defaults = the default preset at the paper's settings; a preset gives a whole config;
    keyword settings replace fields; unknown or bad ones raise ValueError naming them."""
    assert PRESETS["default"].touch_agent_config(EnvSettings()) == TouchAgentConfig()
    paper = PRESETS["paper"].touch_agent_config(EnvSettings())
    assert paper.hit_offset == 0.0 and paper.tiqf_settings()["restarts"] == 6
    assert TouchAgentConfig.from_kwargs(paper, hit_offset=0.02).hit_offset == 0.02
    assert TouchAgentConfig.from_kwargs(paper, hit_offset=0.02).min_incidence_cos == 0.0
    with pytest.raises(ValueError, match="box_margin"):
        TouchAgentConfig.from_kwargs(box_margin=0.1)
    for name, bad in [
        ("noise_std", 0.0),
        ("min_incidence_cos", 1.0),
        ("hit_offset", -1e-3),
        ("pose_samples", 1.5),
        ("pose_inflation", float("nan")),
        ("free_space_margin", 0.0),
        ("prior_max_deg", -1.0),
        ("tiqf_kwargs", [("restarts", 2)]),
    ]:
        with pytest.raises(ValueError, match=name):
            TouchAgentConfig(**{name: bad})


def test_belief_agent_config_takes_the_env_and_checks_every_field():
    env = EnvSettings(0.002, 0.005, 0.04, 20.0)
    cfg = BeliefAgentConfig(task=env)
    assert (cfg.noise_std, cfg.tip_radius, cfg.translation_range, cfg.rotation_range_deg) == (
        0.002,
        0.005,
        0.04,
        20.0,
    )
    assert BeliefAgentConfig.from_kwargs(task=env.to_dict()).task == env  # info["task"] too
    assert BeliefAgentConfig.from_kwargs(cfg, task=None).task == env  # None keeps the config's
    assert BeliefAgentConfig.from_kwargs(cfg, n_plan=32).n_plan == 32
    with pytest.raises(ValueError, match="BeliefAgentConfig settings \\['n_moves'\\]"):
        BeliefAgentConfig.from_kwargs(n_moves=3)
    for name, bad in [
        ("n_hypotheses", 1),
        ("n_plan", 0),
        ("min_tiqf_points", 2),
        ("n_model_points", 2.5),
        ("plan_sigma", float("inf")),
        ("hit_offset", -0.01),
        ("task", {"noise_std": 0.002}),
        ("estimator", "median"),
        ("aim", "prior"),
        ("belief_kwargs", None),
    ]:
        with pytest.raises(ValueError, match=name):
            BeliefAgentConfig(**{name: bad})


def test_setting_a_config_field_on_an_agent_raises_instead_of_doing_nothing():
    """``agent.n_plan = 16`` used to add an unread attribute (the bench's mi scaling measured
    n_plan = 64 four times); the way to change a setting is to replace the frozen config."""
    import dataclasses

    import numpy as np
    import trimesh

    from agents import make_agent

    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    for name, field in (("mi", "n_plan"), ("kl", "pose_samples")):
        agent = make_agent(name, mesh, np.random.default_rng(0), n_candidates=8)
        with pytest.raises(AttributeError, match=f"'{field}' is a setting of .*replace"):
            setattr(agent, field, 16)
        assert field not in vars(agent)
        with pytest.raises(AttributeError, match=r"agent = agent.replace"):
            agent.config = dataclasses.replace(agent.config, **{field: 16})  # was ignored
        new = agent.replace(**{field: 16}, n_candidates=9)
        assert type(new) is type(agent) and getattr(new.config, field) == 16
        assert new.n_candidates == 9 and new.task == agent.task and new.rng is agent.rng
        agent.n_candidates = 7  # an attribute of the agent itself
        assert agent.n_candidates == 7
        with pytest.raises(ValueError, match="unknown .* settings \\['bogus'\\]"):
            agent.replace(bogus=1)
    kl = make_agent("kl", mesh, np.random.default_rng(0))
    kl = kl.replace(task=dataclasses.replace(kl.task, noise_std=0.001))
    assert kl.filter.rho == pytest.approx(8e-6)  # read at construction: ρ = 8σ²
    assert kl.task.noise_std == kl.config.noise_std == 0.001  # one source
    mi = make_agent("mi", mesh, np.random.default_rng(0)).replace(n_hypotheses=200)
    obs = {"prior_pose": np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])}
    mi.reset(obs)
    assert len(mi.belief.weights) == 200  # K read at construction


@pytest.mark.parametrize("name", ["noise_std", "tip_radius", "translation_range"])
def test_the_task_settings_are_the_tasks_with_advice_under_their_old_names(name):
    """The configs embed the task: noise, tip and prior support are read from it, and giving
    one under its old config name says how to change the task instead."""
    import numpy as np
    import trimesh

    from agents import make_agent

    task = Task(noise_std=0.002, tip_radius=0.005, prior_translation_range=0.04)
    cfg = BeliefAgentConfig(task=task)
    field = TASK_SETTINGS[name]
    assert getattr(cfg, name) == getattr(task, field)
    with pytest.raises(ValueError, match=rf"task=dataclasses.replace\(task, {field}=\.\.\.\)"):
        BeliefAgentConfig.from_kwargs(**{name: 0.01})
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    agent = make_agent("mi", mesh, np.random.default_rng(0), task=task, n_candidates=8)
    assert agent.config.task == agent.task == task  # one task: the agent's is its config's
    for call in (
        lambda: make_agent("mi", mesh, np.random.default_rng(0), **{name: 0.01}),
        lambda: agent.replace(**{name: 0.01}),
        lambda: setattr(agent, name, 0.01),
    ):
        with pytest.raises(ValueError, match="settings of the task"):
            call()
    assert TouchAgentConfig(task=task).noise_std == 0.002
