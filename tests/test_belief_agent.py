"""The belief agents `mi` and `mi_random`: protocol, determinism, and that choosing pays off."""

from __future__ import annotations

import numpy as np
import pytest

from agents import BeliefAgent, make_agent
from agents.harness.comparison import touches_to_stay
from agents.harness.rollout import EpisodeRunner, EpisodeSpec, RolloutSettings, run_seed
from agents.task import Task
from envs.objects import resolve_object

MESH = resolve_object("bunny").reference_mesh
PRIOR = {"prior_pose": np.array([0.01, -0.02, 0.0, 1.0, 0.0, 0.0, 0.0])}


@pytest.fixture(scope="module")
def mi_agent():
    return make_agent("mi", MESH, np.random.default_rng(0), n_candidates=80, n_hypotheses=100)


def test_make_agent_builds_both_belief_agents(mi_agent):
    assert isinstance(mi_agent, BeliefAgent) and mi_agent.criterion == "mi"
    control = make_agent("mi_random", MESH, np.random.default_rng(0), n_candidates=20)
    assert control.criterion == "mi_random" and control.choice == "random"


def test_protocol_and_valid_actions(mi_agent):
    mi_agent.reset(PRIOR, rng=np.random.default_rng(1))
    np.testing.assert_allclose(mi_agent.estimate[:3, 3], PRIOR["prior_pose"][:3])
    action = mi_agent.act()
    assert action.shape == (6,) and np.all(np.abs(action[:3]) < 0.5)
    assert np.linalg.norm(action[3:]) == pytest.approx(1.0)
    assert np.isfinite(mi_agent.last_decision.scores).any()
    mi_agent.observe({"contact": 0, "point": np.zeros(3), "normal": np.zeros(3)})
    assert mi_agent.estimate.shape == (4, 4) and np.isfinite(mi_agent.last_update_ms)
    with pytest.raises(ValueError, match="follow act"):
        mi_agent.observe({"contact": 0, "point": np.zeros(3)})
    assert np.all(np.linalg.eigvalsh(mi_agent.rotation_covariance()) >= 0.0)


@pytest.mark.slow
def test_same_rng_same_choices():
    def actions(seed):
        agent = make_agent(
            "mi", MESH, np.random.default_rng(seed), n_candidates=50, n_hypotheses=80
        )
        agent.reset(PRIOR)
        out = []
        for k in range(3):
            out.append(agent.act())
            p = out[-1][:3] + 0.2 * out[-1][3:]
            agent.observe({"contact": k % 2, "point": p, "normal": -out[-1][3:]})
        return np.array(out)

    np.testing.assert_array_equal(actions(4), actions(4))
    assert not np.array_equal(actions(4), actions(5))


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="choice"):
        BeliefAgent(MESH, choice="entropy")
    with pytest.raises(ValueError, match="n_plan"):
        BeliefAgent(MESH, n_plan=0)
    with pytest.raises(ValueError, match="estimator"):  # was silently the mode mean
        BeliefAgent(MESH, estimator="median")
    with pytest.raises(ValueError, match="kappa"):  # an unknown setting is named
        BeliefAgent(MESH, kappa=5.0)
    agent = BeliefAgent(MESH, n_candidates=10, n_hypotheses=20)
    with pytest.raises(ValueError, match="reset"):
        agent.act()


@pytest.mark.slow
def test_mi_needs_fewer_touches_to_1cm_than_random_on_fixed_seeds():
    """Statistical check on 6 paired runs of the real env (bunny, paper setup, 10 touches)."""
    settings = RolloutSettings(touches=10, candidates=200)
    runner = EpisodeRunner(settings)
    reach = {}
    try:
        for name in ("mi", "random"):
            adi = np.array(
                [
                    [row["adi_m"] for row in runner.run(EpisodeSpec(name, r, run_seed(7, r)))]
                    for r in range(6)
                ]
            )
            stay = touches_to_stay(adi, np.arange(1, 11), 0.01)
            reach[name] = np.where(np.isfinite(stay), stay, 11)
    finally:
        runner.close()
    assert reach["mi"].mean() < reach["random"].mean() - 2.0, reach
    assert np.sum(reach["mi"] <= reach["random"]) >= 5, reach


def test_confidence_is_reported_and_checked(mi_agent):
    mi_agent.reset(PRIOR, rng=np.random.default_rng(2))
    assert 0.0 <= mi_agent.confidence <= 1.0 and not mi_agent.converged
    action = mi_agent.act()
    mi_agent.observe({"contact": 1, "point": action[:3] + 0.3 * action[3:], "normal": -action[3:]})
    assert 0.0 <= mi_agent.confidence <= 1.0
    assert mi_agent.converged == (mi_agent.confidence >= mi_agent.config.converged_at)
    with pytest.raises(ValueError, match="converged_at"):
        BeliefAgent(MESH, converged_at=1.5)


@pytest.mark.slow  # ~1.3 s: it builds a whole `mi` and 200 search rays
def test_until_the_first_contact_mi_searches_with_axis_rays_inside_the_workspace():
    task = Task(prior_translation_range=0.1, prior_rotation_range_deg=180.0)
    settings = {"n_hypotheses": 60, "search": "hit"}
    agent = make_agent("mi", MESH, np.random.default_rng(3), n_candidates=40, task=task, **settings)
    agent.reset({"prior_pose": np.array([0.45, -0.45, 0.0, 1.0, 0.0, 0.0, 0.0])})
    assert agent._searching()
    rays = agent._search_rays(200)
    assert np.all(np.abs(rays[:, :3]) < 0.5)  # the env refuses origins outside
    np.testing.assert_allclose(np.abs(rays[:, 3:]).sum(axis=1), 1.0)  # a world axis each
    action = agent.act()
    assert len(agent.last_decision.candidates) == 60  # 40 box rays + 20 search rays
    agent.observe({"contact": 1, "point": action[:3] + 0.3 * action[3:], "normal": -action[3:]})
    assert not agent._searching()
    agent.act()
    assert len(agent.last_decision.candidates) == 40


@pytest.mark.slow  # builds the bunny's distance grid (~2 s)
@pytest.mark.parametrize("score", ["information", "risk"])
def test_plan_check_chooses_among_the_best_candidates_by_the_updates_likelihood(score):
    """With ``plan_check=5``, after a contact only five candidates keep a score (I_L >= 0, the
    update's expected information, or the ADD risk it removes) and the choice is one of them;
    before it, I(Z; K) alone."""
    from agents.geometry import RayCaster

    agent = make_agent(
        "mi", MESH, np.random.default_rng(0), n_candidates=80, plan_check=5, plan_check_score=score
    )
    agent.reset(PRIOR, rng=np.random.default_rng(1))
    truth = agent.estimate  # the prior's pose: touches of the truth, noise-free
    caster = RayCaster(MESH)
    for _ in range(6):
        had_contact = bool(agent.belief.contact.any())
        ray = agent.act()
        scores = agent.last_decision.scores
        assert (np.isfinite(scores).sum() == 5) == had_contact
        points, _ = caster.cast_poses(ray[None], truth[None])
        hit = bool(np.isfinite(points[0, 0, 0]))
        point = truth[:3, :3] @ points[0, 0] + truth[:3, 3] if hit else np.zeros(3)
        agent.observe({"contact": int(hit), "point": point, "normal": -ray[3:] * hit})
    assert had_contact
    if score == "information":  # its own noise-free touch is each pose's likeliest: I_L >= 0
        assert np.all(scores[np.isfinite(scores)] >= -1e-9)
    assert np.isfinite(scores[agent.last_decision.chosen])
    with pytest.raises(ValueError, match="plan_check"):
        make_agent("mi", MESH, np.random.default_rng(0), plan_check=-1)


@pytest.mark.slow
def test_polish_estimate_moves_a_converged_estimate_to_a_more_likely_pose():
    from scipy.spatial.transform import Rotation

    from agents.belief_moves import poses_to_offsets

    rng = np.random.default_rng(8)
    agent = make_agent("mi", MESH, rng, n_candidates=20, n_hypotheses=100, polish_estimate=60)
    agent.reset(PRIOR)
    truth = np.eye(4)
    truth[:3, 3] = PRIOR["prior_pose"][:3]
    b = agent.belief
    i = rng.choice(len(b.surface.points), 12, replace=False)
    points = b.surface.points[i] + truth[:3, 3] + rng.normal(scale=0.005, size=(12, 3))
    for p, m in zip(points, b.surface.normals[i], strict=True):
        b.update(np.concatenate([p + 0.15 * m, -m]), True, p, m, rng)
    agent._points = points
    off = np.eye(4)
    off[:3, :3] = Rotation.from_rotvec([0.0, 0.12, 0.0]).as_matrix()
    off[:3, 3] = [0.006, -0.004, 0.0]
    wrong = truth @ off  # 7° and 7 mm off: every hypothesis there
    b.theta = poses_to_offsets(b.prior, np.repeat(wrong[None], b.K, 0), b.half)[0]
    b.poses = np.repeat(wrong[None], b.K, 0)
    b.ll = b._score(b.poses, np.arange(len(b.rays)))
    pose, confidence = agent._polish(wrong, 1.0)
    lp = b.log_posterior(np.stack([wrong, pose]))
    assert lp[1] > lp[0] + 1.0  # the polish gained at least a nat, and the estimate moved
    assert np.linalg.norm(pose[:3, 3] - truth[:3, 3]) < np.linalg.norm(off[:3, 3])
    assert confidence == pytest.approx(agent._confidence_of(pose))
    same, kept = agent._polish(pose, 0.5)  # from its own result nothing gains a nat
    np.testing.assert_array_equal(same, pose)
    assert kept == 0.5


def test_the_collapse_gate_reads_the_belief_not_the_polished_estimate(monkeypatch):
    """The mode search's twins-only mode and the polish follow the belief's own estimate's mass;
    the reported confidence (and ``converged``) that of the polished estimate."""
    from agents.observation import Touch

    agent = make_agent("mi", MESH, np.random.default_rng(0), n_candidates=20, n_hypotheses=50)
    agent.reset(PRIOR)
    seen, polished = [], []
    monkeypatch.setattr(agent.belief, "update", lambda *args: None)
    monkeypatch.setattr(agent.searcher, "find", lambda b, rng, twins_only: seen.append(twins_only))
    monkeypatch.setattr(agent, "_refine", lambda: (np.eye(4), 0.95))
    monkeypatch.setattr(agent, "_polish", lambda e, c: polished.append(c) or (e, 0.2))
    touch = Touch(True, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    for _ in range(3):
        agent._update(np.array([0.0, 0.0, 0.3, 0.0, 0.0, -1.0]), touch)
    assert seen == [False, True, True]  # converged from touch 1 on, by the belief's own estimate
    assert polished == [0.95, 0.95]  # polished once the belief had collapsed the touch before
    assert agent.confidence == 0.2 and not agent.converged


@pytest.mark.slow
def test_polish_estimate_starts_from_the_last_polished_estimate():
    """With one pose per scale the series cannot climb far: from the kept polished pose (more
    likely than every hypothesis) it ends at least as likely as that pose."""
    rng = np.random.default_rng(3)
    agent = make_agent("mi", MESH, rng, n_candidates=20, n_hypotheses=60, polish_estimate=1)
    agent.reset(PRIOR)
    b = agent.belief
    truth = np.eye(4)
    truth[:3, 3] = PRIOR["prior_pose"][:3]
    i = rng.choice(len(b.surface.points), 10, replace=False)
    points = b.surface.points[i] + truth[:3, 3]
    for p, m in zip(points, b.surface.normals[i], strict=True):
        b.update(np.concatenate([p + 0.15 * m, -m]), True, p, m, rng)
    agent._points = points
    best = b.best()
    assert b.log_posterior(truth[None])[0] > b.log_posterior(best[None])[0] + 1.0
    agent._polished = truth
    pose, _ = agent._polish(best, 0.5)
    lp = b.log_posterior(np.stack([truth, pose]))
    assert lp[1] >= lp[0] - 1e-9  # started from the kept pose, never below it
    np.testing.assert_array_equal(agent._polished, pose)  # kept for the next touch
