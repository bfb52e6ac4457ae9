"""agents.candidates.SurfaceAim: candidates aimed at surface samples of their pose."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from agents.candidates import SURFACE_CAP, BoxRaySampler, SurfaceAim
from agents.samples import even_samples
from agents.table_prior import TableRaySampler

MESH = trimesh.creation.box(extents=[0.06, 0.04, 0.02])


def _aim():
    points, faces = even_samples(MESH, 2000, 0)
    return SurfaceAim(points, np.asarray(MESH.face_normals)[faces])


def _poses(n, rng, z=0.0):
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=1).as_matrix()
    T[:, :3, 3] = rng.uniform(-0.05, 0.05, (n, 3)) + [0.0, 0.0, z]
    return T


def _replaced(sampler, share, rng, z=0.0):
    poses = _poses(300, rng, z)
    rays, o, d = sampler.sample_at(poses, rng)
    out = _aim().apply(sampler, poses, rays.copy(), o.copy(), d.copy(), share, rng)  # in place
    return poses, (rays, o, d), out


def test_aimed_rays_pass_through_a_surface_sample_from_outside_its_normal_cap():
    rng = np.random.default_rng(0)
    sampler = BoxRaySampler(MESH.bounds)
    poses, (rays0, _, _), (rays, o, d) = _replaced(sampler, 1.0, rng)
    new = np.any(rays != rays0, axis=1)
    assert new.mean() > 0.9  # nearly all replaced (the rest stay inside the workspace rule)
    aim = _aim()
    for i in np.flatnonzero(new)[:50]:
        # the object-frame line passes within 1e-9 m of a sample whose normal it enters against
        gap = np.linalg.norm(np.cross(aim.points - o[i], d[i]), axis=1)
        j = int(np.argmin(gap))
        assert gap[j] < 1e-9 and -d[i] @ aim.normals[j] >= np.cos(SURFACE_CAP) - 1e-9
        world = poses[i, :3, :3] @ o[i] + poses[i, :3, 3]  # the same line in the world
        np.testing.assert_allclose(world, rays[i, :3], atol=1e-12)
        assert np.linalg.norm(rays[i, :3] - poses[i, :3, 3]) == pytest.approx(sampler.radius)


def test_share_zero_changes_nothing():
    rng = np.random.default_rng(0)
    sampler = BoxRaySampler(MESH.bounds)
    _, before, after = _replaced(sampler, 0.0, rng)
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)


def test_on_a_table_no_aimed_ray_starts_below_it_or_points_up():
    rng = np.random.default_rng(2)
    sampler = TableRaySampler(MESH.bounds, height=0.0, clearance=0.008)
    _, (rays0, _, _), (rays, _, _) = _replaced(sampler, 1.0, rng, z=0.05)
    new = np.any(rays != rays0, axis=1)
    assert new.any()
    assert np.all(rays[new, 2] >= sampler.floor) and np.all(rays[new, 5] <= 0.0)


def test_bad_cap_is_refused():
    with pytest.raises(ValueError, match="cap"):
        SurfaceAim(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), cap=np.pi / 2)


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan")])
def test_the_agents_surface_share_is_a_probability(bad):
    from agents.config import BeliefAgentConfig

    assert BeliefAgentConfig().surface_share == 0.5  # half of mi's candidates, by default
    assert BeliefAgentConfig().surface_from == "contact"  # once the object is found
    with pytest.raises(ValueError, match="surface_share"):
        BeliefAgentConfig(surface_share=bad)


def _candidates_before_and_after_a_contact(**fields):
    """An agent's candidate rays at its first decision, and at the one after a contact."""
    from agents import make_agent

    rng = np.random.default_rng(0)
    agent = make_agent("mi", MESH, rng, n_candidates=40, n_hypotheses=60, **fields)
    agent.reset({"prior_pose": np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])})
    first = agent.act()
    before = agent.last_decision.candidates.copy()
    point = first[:3] + first[3:] * (np.linalg.norm(first[:3]) - 0.01)  # near the object
    agent.observe({"contact": 1, "point": point, "normal": -first[3:]})
    agent.act()
    return before, agent.last_decision.candidates.copy()


def test_by_default_no_candidate_aims_at_the_surface_until_the_first_contact():
    off_before, off_after = _candidates_before_and_after_a_contact(surface_share=0.0)
    gated = _candidates_before_and_after_a_contact()  # surface_from="contact"
    always = _candidates_before_and_after_a_contact(surface_from="start")
    np.testing.assert_array_equal(gated[0], off_before)  # before a contact: box faces only
    assert not np.array_equal(always[0], off_before)
    assert not np.array_equal(gated[1], off_after)  # after it: some rays aimed at the surface


def test_surface_from_is_checked():
    from agents.config import BeliefAgentConfig

    with pytest.raises(ValueError, match="surface_from"):
        BeliefAgentConfig(surface_from="later")
