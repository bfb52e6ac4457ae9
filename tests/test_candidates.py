"""Candidate rays: on the box faces, inward, inside the workspace, reproducible, area weighted."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from agents.candidates import BoxRaySampler, reachable_choice

BOUNDS = np.array([[-0.08, -0.05, 0.0], [0.06, 0.05, 0.03]])  # unequal faces, off-centre box
HALF = 0.5 * (BOUNDS[1] - BOUNDS[0])
CENTER = BOUNDS.mean(axis=0)


def _pose(rotvec, t):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def _in_object_frame(rays, T):
    """Origins and directions of world rays (C, 6) in the object frame of the pose T."""
    R, t = T[:3, :3], T[:3, 3]
    return (rays[:, :3] - t) @ R, rays[:, 3:] @ R


def _face_crossing(origin, direction):
    """Where each object-frame ray meets the plane of the face it points into, and that face's axis.

    Returns the crossing points (C, 3) relative to the box centre, the axis (C,) and the distance
    from the origin to the crossing (C,).
    """
    axis = np.abs(direction).argmax(axis=1)
    rows = np.arange(len(origin))
    d_axis = direction[rows, axis]
    plane = CENTER[axis] - np.sign(d_axis) * HALF[axis]  # the face on the side the ray comes from
    dist = (plane - origin[rows, axis]) / d_axis
    return origin + dist[:, None] * direction - CENTER, axis, dist


def _corner_radius():
    corners = np.stack(np.meshgrid(*BOUNDS.T, indexing="ij"), axis=-1).reshape(-1, 3)
    return np.linalg.norm(corners, axis=1).max()


def test_rays_start_on_the_safety_sphere_and_cross_a_box_face_inward():
    margin = 0.1
    T = _pose([0.3, -0.5, 1.2], [0.02, -0.04, 0.05])
    rays = BoxRaySampler(BOUNDS, margin=margin).sample(T, 2000, np.random.default_rng(0))
    assert rays.shape == (2000, 6) and rays.dtype == np.float64
    origin, direction = _in_object_frame(rays, T)
    np.testing.assert_allclose(np.linalg.norm(direction, axis=1), 1.0, atol=1e-12)
    # the start lies margin beyond the farthest box corner, seen from the object origin
    np.testing.assert_allclose(
        np.linalg.norm(origin, axis=1), _corner_radius() + margin, atol=1e-12
    )
    crossing, axis, dist = _face_crossing(origin, direction)
    rows = np.arange(len(rays))
    # axis-aligned inward direction, crossing inside its face, in front of the origin
    np.testing.assert_allclose(np.abs(direction[rows, axis]), 1.0, atol=1e-12)
    assert (np.abs(crossing) <= HALF + 1e-12).all()
    assert (dist > 0).all()
    # all six faces are used
    faces = set(zip(axis.tolist(), np.sign(direction[rows, axis]).tolist(), strict=True))
    assert len(faces) == 6


def test_faces_are_chosen_in_proportion_to_their_area():
    rays = BoxRaySampler(BOUNDS, margin=0.05).sample(np.eye(4), 60000, np.random.default_rng(1))
    _, direction = _in_object_frame(rays, np.eye(4))
    counts = np.bincount(np.abs(direction).argmax(axis=1), minlength=3) / len(rays)
    area = np.array([HALF[1] * HALF[2], HALF[0] * HALF[2], HALF[0] * HALF[1]])
    np.testing.assert_allclose(counts, area / area.sum(), atol=0.01)  # binomial sd ~0.002


def test_same_generator_seed_gives_identical_candidates():
    sampler = BoxRaySampler(BOUNDS, margin=0.12, jitter=np.deg2rad(5.0))
    T = _pose([0.1, 0.2, 0.3], [0.0, 0.01, 0.0])
    a = sampler.sample(T, 300, np.random.default_rng(42))
    b = sampler.sample(T, 300, np.random.default_rng(42))
    c = sampler.sample(T, 300, np.random.default_rng(43))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_jitter_tilts_rays_within_the_cone_and_they_still_cross_a_face():
    jitter = np.deg2rad(10.0)
    rays = BoxRaySampler(BOUNDS, margin=0.1, jitter=jitter).sample(
        np.eye(4), 3000, np.random.default_rng(2)
    )
    origin, direction = _in_object_frame(rays, np.eye(4))
    tilt = np.arccos(np.clip(np.abs(direction).max(axis=1), -1.0, 1.0))
    assert tilt.max() <= jitter + 1e-9
    assert tilt.mean() > 0.5 * jitter  # uniform on the cap: mean tilt ≈ 2/3 of the half-angle
    np.testing.assert_allclose(np.linalg.norm(origin, axis=1), _corner_radius() + 0.1, atol=1e-12)
    assert (np.abs(origin) > HALF + np.abs(CENTER)).any(axis=1).all()  # outside the box


def test_origins_near_the_workspace_wall_move_forward_along_their_ray():
    # Estimate 0.3 m off-centre: the starts of +x rays would leave the ±0.5 m cube.
    T = _pose([0.0, 0.0, 0.4], [0.3, 0.0, 0.0])
    margin = 0.2
    rays = BoxRaySampler(BOUNDS, margin=margin).sample(T, 3000, np.random.default_rng(3))
    assert (np.abs(rays[:, :3]) < 0.5).all()
    origin, direction = _in_object_frame(rays, T)
    radius = np.linalg.norm(origin, axis=1)
    moved = radius < _corner_radius() + margin - 1e-9
    assert moved.any() and (~moved).any()
    crossing, _, dist = _face_crossing(origin, direction)
    assert (np.abs(crossing) <= HALF + 1e-9).all()  # still the same lines through the faces
    assert (dist >= -1e-12).all()  # never moved past the face


def test_estimate_outside_the_workspace_raises_with_the_translation():
    sampler = BoxRaySampler(BOUNDS, margin=0.12)
    with pytest.raises(ValueError, match=r"0\.9"):
        sampler.sample(_pose([0, 0, 0], [0.9, 0.0, 0.0]), 10, np.random.default_rng(0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"bounds": np.zeros((3, 3))}, "bounds"),
        ({"bounds": np.array([[0, 0, 0], [1, 0, 1.0]])}, "max > min"),
        ({"margin": -0.1}, "margin"),
        ({"jitter": 2.0}, "jitter"),
        ({"workspace_half": 0.0}, "workspace_half"),
    ],
)
def test_bad_sampler_arguments_raise(kwargs, match):
    args = {"bounds": BOUNDS, **kwargs}
    with pytest.raises(ValueError, match=match):
        BoxRaySampler(**args)


def test_bad_sample_arguments_raise():
    sampler = BoxRaySampler(BOUNDS)
    with pytest.raises(ValueError, match="n must be"):
        sampler.sample(np.eye(4), 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="4x4"):
        sampler.sample(np.eye(3), 5, np.random.default_rng(0))


def test_workspace_matches_the_env_action_space():
    """agents may not import envs, so the cube's half side is written twice: pin the two."""
    import gymnasium

    import envs  # noqa: F401  (registers TactilePose-v0)
    from agents.candidates import WORKSPACE_HALF

    env = gymnasium.make("TactilePose-v0")
    np.testing.assert_array_equal(env.action_space.high[:3], WORKSPACE_HALF)
    np.testing.assert_array_equal(env.action_space.low[:3], -WORKSPACE_HALF)
    env.close()


def test_sample_at_places_one_ray_per_pose_through_its_box():
    import trimesh

    from agents.geometry import RayCaster

    mesh = trimesh.creation.box((0.1, 0.06, 0.04))
    sampler = BoxRaySampler(mesh.bounds)
    poses = np.repeat(np.eye(4)[None], 40, axis=0)
    poses[:, :3, 3] = np.random.default_rng(0).uniform(-0.3, 0.3, (40, 3))  # near the walls too
    rays, o_obj, d_obj = sampler.sample_at(poses, np.random.default_rng(1))
    assert np.all(np.abs(rays[:, :3]) < 0.5)
    for i in range(40):  # the world ray is the object-frame ray moved by its own pose
        np.testing.assert_allclose(poses[i, :3, :3] @ o_obj[i] + poses[i, :3, 3], rays[i, :3])
        np.testing.assert_allclose(poses[i, :3, :3] @ d_obj[i], rays[i, 3:])
    hits = RayCaster(mesh).robust_hits_object_frame(o_obj, d_obj, 0.0, 0.0)
    assert hits.all()  # every ray passes through a face of its box: the box itself
    edge = RayCaster(mesh).robust_hits_object_frame(o_obj, d_obj, 0.02, 0.0)
    assert 0 < edge.sum() < 40  # 2 cm sideways leaves the 4-6 cm faces for some rays


def _filter_from(mask):
    """A ray filter that passes the rays whose first coordinate is the index of a True."""
    calls = []

    def ray_filter(rays):
        calls.append(len(rays))
        return mask[rays[:, 0].astype(int)]

    return ray_filter, calls


def _indexed_rays(n):
    rays = np.zeros((n, 6))
    rays[:, 0], rays[:, 5] = np.arange(n), 1.0
    return rays


def test_reachable_choice_keeps_a_reachable_choice_and_draws_nothing():
    rays, rng = _indexed_rays(50), np.random.default_rng(0)
    ray_filter, calls = _filter_from(np.ones(50, bool))
    state = rng.bit_generator.state
    assert reachable_choice(rays, np.arange(50.0), 7, None, ray_filter, rng) == 7
    assert calls == [1] and rng.bit_generator.state == state


def test_reachable_choice_takes_the_best_scored_reachable_ray():
    mask = np.zeros(50, bool)
    mask[[3, 20, 41]] = True
    scores = np.arange(50.0)  # 49 is best; the best reachable is 41
    ray_filter, _ = _filter_from(mask)
    choice = reachable_choice(
        _indexed_rays(50), scores, 49, None, ray_filter, np.random.default_rng(0)
    )
    assert choice == 41


def test_reachable_choice_of_a_random_choice_prefers_predicted_hits():
    mask = np.zeros(40, bool)
    mask[[5, 30]] = True
    hits = np.full((40, 3), np.nan)
    hits[30] = 0.0  # only ray 30 is predicted to hit
    ray_filter, _ = _filter_from(mask)
    scores = np.full(40, -np.inf)
    for seed in range(5):
        rng = np.random.default_rng(seed)
        assert reachable_choice(_indexed_rays(40), scores, 0, hits, ray_filter, rng) == 30


def test_reachable_choice_keeps_the_choice_when_nothing_is_reachable():
    ray_filter, _ = _filter_from(np.zeros(20, bool))
    scores = np.arange(20.0)
    assert (
        reachable_choice(_indexed_rays(20), scores, 4, None, ray_filter, np.random.default_rng(0))
        == 4
    )
