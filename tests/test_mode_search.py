"""The global mode search and the belief's transplant, on the bundled bunny (no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from agents.belief import PoseBelief, SensorModel
from agents.belief_moves import poses_to_offsets
from agents.geometry import RayCaster
from agents.mode_search import ModeSearch, point_pair_poses, polish_pose, refine_poses
from agents.pair_features import pair_table
from agents.touch_model import Surface
from envs.objects import resolve_object

MESH = resolve_object("bunny").reference_mesh


@pytest.fixture(scope="module")
def caster():
    return RayCaster(MESH)


@pytest.fixture(scope="module")
def surface():
    return Surface(MESH)


def _pose(rotvec, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def _touches(surface, T, n, rng):
    """Noise-free contacts (n, 3), outward normals (n, 3) and rays (n, 6) along −normal."""
    i = rng.choice(len(surface.points), n, replace=False)
    p = surface.points[i] @ T[:3, :3].T + T[:3, 3]
    m = surface.normals[i] @ T[:3, :3].T
    return p, m, np.hstack([p + 0.15 * m, -m])


def _add(T1, T2, points) -> float:
    a = points @ T1[:3, :3].T + T1[:3, 3]
    b = points @ T2[:3, :3].T + T2[:3, 3]
    return float(np.linalg.norm(a - b, axis=1).mean())


def test_point_pair_poses_put_a_surface_sample_on_a_contact(surface):
    rng = np.random.default_rng(0)
    p, m, _ = _touches(surface, _pose([0.3, -1.0, 2.0], [0.01, 0.02, -0.03]), 5, rng)
    T = point_pair_poses(p, m, surface, 40, rng)
    assert T.shape == (40, 4, 4)
    np.testing.assert_allclose(np.linalg.det(T[:, :3, :3]), 1.0, atol=1e-9)
    # each proposal maps some surface sample onto some contact with the normals aligned
    world = np.einsum("kij,mj->kmi", T[:, :3, :3], surface.points) + T[:, None, :3, 3]
    gap = np.linalg.norm(world[:, :, None] - p[None, None], axis=3).min(axis=(1, 2))
    assert gap.max() < 1e-9


def test_refine_poses_recovers_a_nearby_pose(surface):
    rng = np.random.default_rng(1)
    truth = _pose([0.5, 0.2, -0.4], [0.02, -0.01, 0.03])
    p, _, _ = _touches(surface, truth, 30, rng)
    start = truth.copy()
    start[:3, :3] = Rotation.from_rotvec([0.05, -0.04, 0.03]).as_matrix() @ truth[:3, :3]
    start[:3, 3] += [0.004, -0.003, 0.002]
    refined = refine_poses(start[None], p, surface, 20)[0]
    assert _add(start, truth, surface.points) > 0.005
    assert _add(refined, truth, surface.points) < 0.002


@pytest.mark.slow
def test_the_search_finds_the_truth_a_collapsed_belief_misses(caster, surface):
    rng = np.random.default_rng(2)
    truth = _pose([2.0, -0.5, 1.0], [0.03, 0.0, -0.02])
    belief = PoseBelief(caster, SensorModel(noise_std=0.002), 300, 0.1, np.pi)
    belief.reset(np.eye(4), rng)
    points, normals, rays = _touches(surface, truth, 8, rng)
    for p, m, ray in zip(points, normals, rays, strict=True):
        belief.update(ray, True, p, m, rng)
    wrong = _pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])  # collapse every hypothesis onto it
    theta, _ = poses_to_offsets(belief.prior, np.repeat(wrong[None], belief.K, 0), belief.half)
    belief.theta, belief.poses = theta, np.repeat(wrong[None], belief.K, 0)
    belief.ll = belief._score(belief.poses, np.arange(len(belief.rays)))
    assert belief.confidence(truth) == 0.0
    mode = ModeSearch(n_proposals=2000, n_refine=8, iterations=15).find(belief, rng)
    assert mode is not None and _add(mode, truth, surface.points) < 0.01
    kept = belief.transplant(mode, rng)
    assert kept > 0.9 * belief.K  # the truth explains the touches far better: it takes the mass
    assert belief.confidence(truth) > 0.9
    np.testing.assert_allclose(belief.ll.sum(axis=1), belief.log_lik)
    np.testing.assert_allclose(  # the cache follows the hypotheses
        belief.ll, belief._score(belief.poses, np.arange(len(belief.rays))), atol=1e-9
    )


def test_the_search_adds_nothing_when_the_belief_holds_the_best_mode(caster, surface):
    rng = np.random.default_rng(4)
    truth = _pose([0.1, 0.2, 0.3], [0.0, 0.01, 0.0])
    belief = PoseBelief(caster, SensorModel(noise_std=0.002), 100, 0.05, 0.5)
    belief.reset(truth, rng)
    points, normals, rays = _touches(surface, truth, 6, rng)
    for p, m, ray in zip(points, normals, rays, strict=True):
        belief.update(ray, True, p, m, rng)
    theta, _ = poses_to_offsets(belief.prior, np.repeat(truth[None], belief.K, 0), belief.half)
    belief.theta, belief.poses = theta, np.repeat(truth[None], belief.K, 0)
    belief.ll = belief._score(belief.poses, np.arange(len(belief.rays)))
    assert ModeSearch().find(belief, rng) is None


def _collapsed_near(caster, surface, truth, offset, rng):
    """A belief after 12 contacts on ``truth`` (5 mm noise) whose every hypothesis sits at
    ``truth`` moved by ``offset`` (4, 4), body frame."""
    belief = PoseBelief(caster, SensorModel(), 100, 0.05, 0.5)
    belief.reset(truth, rng)
    points, normals, rays = _touches(surface, truth, 12, rng)
    points = points + rng.normal(scale=0.005, size=points.shape)
    for p, m, ray in zip(points, normals, rays, strict=True):
        belief.update(ray, True, p, m, rng)
    wrong = truth @ offset
    theta, _ = poses_to_offsets(belief.prior, np.repeat(wrong[None], belief.K, 0), belief.half)
    belief.theta, belief.poses = theta, np.repeat(wrong[None], belief.K, 0)
    belief.ll = belief._score(belief.poses, np.arange(len(belief.rays)))
    return belief


def test_the_polish_climbs_from_a_pose_a_centimetre_off(caster, surface):
    rng = np.random.default_rng(6)
    truth = _pose([0.2, -0.3, 0.1], [0.01, 0.0, -0.01])
    off = _pose([0.0, 0.12, 0.0], [0.006, -0.004, 0.0])  # 7° and 7 mm
    belief = _collapsed_near(caster, surface, truth, off, rng)
    start = belief.best()
    pose, lp = polish_pose(belief, start, np.random.default_rng(0), 150)
    assert lp == pytest.approx(belief.log_posterior(pose[None])[0])
    assert lp > belief.log_posterior(start[None])[0] + 1.0  # it climbs
    assert _add(pose, truth, surface.points) < 0.5 * _add(start, truth, surface.points)
    again, lp_again = polish_pose(belief, start, np.random.default_rng(0), 150)
    np.testing.assert_array_equal(again, pose)  # the generator alone decides
    assert lp_again == lp
    assert belief.confidence(pose) > ModeSearch().represented  # "held" by the 1 cm rule, yet:
    mode = ModeSearch(polish=150).find(belief, np.random.default_rng(0), twins_only=True)
    assert mode is not None
    assert _add(mode, truth, surface.points) < _add(start, truth, surface.points)
    assert ModeSearch().find(belief, np.random.default_rng(0), twins_only=True) is None


def test_from_the_truth_the_polish_finds_the_noisy_maximum_nearby(caster, surface):
    """With noisy touches the log posterior peaks a little off the truth: the polish climbs
    from the truth (what failure_kinds.py relies on) and stays within 1 cm of it."""
    rng = np.random.default_rng(7)
    truth = _pose([0.0, 0.4, -0.2], [0.0, 0.01, 0.0])
    belief = _collapsed_near(caster, surface, truth, np.eye(4), rng)
    start = belief.best()
    lp0 = belief.log_posterior(start[None])[0]
    pose, lp = polish_pose(belief, start, np.random.default_rng(1), 60)
    assert lp >= lp0
    assert lp > lp0 + 0.1  # the truth is not the maximum
    assert _add(pose, truth, surface.points) < 0.01  # 12 contacts of 5 mm noise: ~5 mm off


def test_the_search_checks_its_settings():
    with pytest.raises(ValueError, match="polish_gain"):
        ModeSearch(polish_gain=-1.0)
    with pytest.raises(ValueError, match="polish"):
        ModeSearch(polish=-1)
    with pytest.raises(ValueError, match="n_proposals"):
        ModeSearch(n_proposals=0)
    with pytest.raises(ValueError, match="min_contacts"):
        ModeSearch(min_contacts=2)
    with pytest.raises(ValueError, match="margin"):
        ModeSearch(margin=float("nan"))
    with pytest.raises(ValueError, match="pair_share"):
        ModeSearch(pair_share=1.5)


def test_pair_proposals_share_the_budget_and_land_on_the_truth(surface):
    truth = _pose([0.3, -1.0, 2.0], [0.01, 0.02, -0.03])
    table = pair_table(surface)
    index = np.array([3, 150, 301, 420, 555])  # contacts on the table's own samples
    p = table.points[index] @ truth[:3, :3].T + truth[:3, 3]
    m = table.normals[index] @ truth[:3, :3].T
    single = ModeSearch(n_proposals=300)._proposals(p, m, surface, np.random.default_rng(0))
    mixed = ModeSearch(n_proposals=300, pair_share=0.5)._proposals(
        p, m, surface, np.random.default_rng(0)
    )
    assert single.shape == mixed.shape == (300, 4, 4)
    points = surface.points[::50]
    best = min(_add(T, truth, points) for T in mixed[:150])  # the pairs' half
    assert best < 1e-9  # a matched pair of noise-free contacts gives the pose itself
    assert min(_add(T, truth, points) for T in single) > 1e-3  # one contact leaves a turn free


def test_the_icp_helpers_are_the_einsums():
    """On this project's machine they add in einsum's order (bit for bit, so mi's rows did not
    change); another CPU's numpy may add in another, so the check is to rounding."""
    from agents.mode_search import _dot, _rotate, _rotate_back

    def close(a, b):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-16)

    rng = np.random.default_rng(5)
    for m, c in ((1, 1), (9, 7), (13, 50), (4, 450)):
        R = Rotation.from_rotvec(rng.normal(size=(m, 3))).as_matrix()
        x = rng.normal(scale=0.1, size=(m, c, 3))
        y = rng.normal(scale=0.1, size=(m, c, 3))
        close(_rotate_back(R, x), np.einsum("mji,mcj->mci", R, x))
        close(_rotate(R, x), np.einsum("mij,mcj->mci", R, x))
        close(_dot(x, y), np.einsum("mci,mci->mc", x, y))
