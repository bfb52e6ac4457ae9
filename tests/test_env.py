"""TactilePose-v0: registration, Gymnasium API, determinism, contacts, misses, bad actions."""

import functools
import pickle
import warnings

import gymnasium
import numpy as np
import pytest
import trimesh
from gymnasium.utils import env_checker
from scipy.spatial.transform import Rotation

import envs  # noqa: F401  (registers TactilePose-v0)
from envs.objects import resolve_object
from envs.tactile_pose_env import TactilePoseEnv

OBS_KEYS = {"contact", "point", "normal", "force", "prior_pose"}
INFO_KEYS = {"object_pose", "object_moved", "true_point", "travel", "sim_time", "touches"}  # hit


@pytest.fixture(scope="module")
def paper_env():
    """The seed's protocol: the truth upright at the origin (tests that place rays about it)."""
    e = gymnasium.make("TactilePose-v0", task="paper")
    yield e
    e.close()


def pose_matrix(pose):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.roll(pose[3:], -1)).as_matrix()
    T[:3, 3] = pose[:3]
    return T


def aimed_rays(mesh, T, n, rng, backoff=0.12):
    """(n, 6) rays from outside the object, aimed at random surface points of it at pose T."""
    targets = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(1 << 31)))[0]
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    centre_out = targets / np.linalg.norm(targets, axis=1, keepdims=True)
    directions = -np.sign(np.sum(directions * centre_out, 1))[:, None] * directions  # inward
    origins = targets - (np.linalg.norm(mesh.vertices, axis=1).max() + backoff) * directions
    world = np.hstack([origins @ T[:3, :3].T + T[:3, 3], directions @ T[:3, :3].T])
    return world


def test_registration_and_contract(env):
    assert env.spec.id == "TactilePose-v0" and env.spec.max_episode_steps == 30
    other = gymnasium.make("envs:TactilePose-v0")
    assert other.spec.max_episode_steps == 30
    other.close()
    u = env.unwrapped
    np.testing.assert_array_equal(
        u.object_mesh.vertices, resolve_object("bunny").reference_mesh.vertices
    )
    assert u.object_mesh.is_watertight
    np.testing.assert_array_equal(u.action_space.low, [-0.5] * 3 + [-1] * 3)
    np.testing.assert_array_equal(u.action_space.high, [0.5] * 3 + [1] * 3)
    obs, info = env.reset(seed=0)
    assert set(obs) == OBS_KEYS  # no contact yet: no true_point; the reset adds the task
    assert set(info) == INFO_KEYS - {"true_point"} | {"task"}
    assert info["task"] == {
        "name": "standard",
        "noise_std": 0.005,
        "tip_radius": 0.004,
        "prior_translation_range": 0.05,
        "prior_rotation_range_deg": 30.0,
        "truth_position_range": 0.1,
        "truth_orientation": "uniform",
    }
    assert obs in env.observation_space


@pytest.mark.slow
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_check_env_is_clean(render_mode):
    """Gymnasium's own checker, unpatched, every warning an error. Its seeded random ray misses
    the bunny: a miss's info has no NaN to compare (``true_point`` is left out). The action-space
    seed makes check_env's unseeded first sample deterministic too."""
    e = gymnasium.make("TactilePose-v0", render_mode=render_mode, width=160, height=128)
    e.action_space.seed(0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env_checker.check_env(e.unwrapped)
    e.close()


def rollout(e, seed, actions):
    obs, info = e.reset(seed=seed)
    out = [(obs, info, 0.0)]
    for a in actions:
        obs, reward, terminated, truncated, info = e.step(a)
        assert terminated is False
        out.append((obs, info, reward))
    return out


def assert_same(a, b):
    for (obs_a, info_a, r_a), (obs_b, info_b, r_b) in zip(a, b, strict=True):
        assert r_a == r_b
        assert set(obs_a) == set(obs_b) == OBS_KEYS and set(info_a) == set(info_b)
        for k in OBS_KEYS:
            np.testing.assert_array_equal(obs_a[k], obs_b[k], strict=True)
        for k in info_a:
            np.testing.assert_array_equal(info_a[k], info_b[k], strict=True)


def test_seeded_determinism(env):
    _, info = env.reset(seed=11)
    actions = aimed_rays(
        env.unwrapped.object_mesh, pose_matrix(info["object_pose"]), 6, np.random.default_rng(2)
    )
    first = rollout(env, 11, actions)
    assert_same(first, rollout(env, 11, actions))  # same env, same seed
    fresh = gymnasium.make("TactilePose-v0")
    assert_same(first, rollout(fresh, 11, actions))  # another instance
    fresh.close()
    other = rollout(env, 12, actions)
    assert not np.array_equal(first[0][1]["object_pose"], other[0][1]["object_pose"])
    assert not np.array_equal(first[0][0]["prior_pose"], other[0][0]["prior_pose"])


def test_contacts_lie_on_the_true_surface(env):
    u = env.unwrapped
    obs, info = env.reset(seed=5)
    T = pose_matrix(info["object_pose"])
    rng = np.random.default_rng(0)
    rays = aimed_rays(u.object_mesh, T, 60, rng)
    true_pts, noisy, normals, forces, offsets = [], [], [], [], []
    for i, a in enumerate(rays):
        obs, reward, _, _, info = env.step(a)
        assert info["touches"] == i + 1 and reward == -info["sim_time"] < 0.0
        if not obs["contact"]:
            continue
        true_pts.append(info["true_point"])
        noisy.append(obs["point"])
        normals.append(obs["normal"])
        forces.append(obs["force"][0])
        # The spherical tip touches one tip radius from its centre.
        tip_centre = a[:3] + info["travel"] * a[3:] / np.linalg.norm(a[3:])
        offsets.append(np.linalg.norm(info["true_point"] - tip_centre))
    assert len(true_pts) >= 50
    local = (np.asarray(true_pts) - T[:3, 3]) @ T[:3, :3]  # object frame
    _, dist, tri = trimesh.proximity.closest_point(u.object_mesh, local)
    # The hulls approximate the reference surface (asset meta: max 3.7 mm along rays).
    assert np.median(dist) < 0.5e-3 and np.percentile(dist, 90) < 2e-3 and dist.max() < 5e-3
    cos = np.sum((np.asarray(normals) @ T[:3, :3]) * u.object_mesh.face_normals[tri], axis=1)
    assert np.median(cos) > 0.98 and np.all(np.linalg.norm(normals, axis=1) == pytest.approx(1.0))
    np.testing.assert_allclose(offsets, u.probe.tip_radius, atol=1.5e-3)
    assert min(forces) >= 1.0  # the force threshold
    err = np.asarray(noisy) - np.asarray(true_pts)
    assert 0.0035 < err.std() < 0.0065  # noise_std = 5 mm per axis
    assert np.all(np.abs(err.mean(axis=0)) < 0.003)


@pytest.mark.slow
def test_misses_are_normal_steps(paper_env):
    env = paper_env
    _, info = env.reset(seed=3)
    R = pose_matrix(info["object_pose"])[:3, :3]
    rng = np.random.default_rng(4)
    mesh = env.unwrapped.object_mesh
    # Away from the search region (ends at once, travel 0), and through the object's bounding
    # sphere but clear of the surface (crosses the search region).
    actions = [np.array([0.3, 0.0, 0.0, 1.0, 0.0, 0.0])]
    while len(actions) < 3:
        a = np.r_[rng.uniform(-0.3, 0.3, 3), rng.normal(size=3)]
        d = a[3:] / np.linalg.norm(a[3:])
        s = np.linspace(0.0, 0.6, 150)
        line = a[:3] + s[:, None] * d
        if np.min(np.linalg.norm(line, axis=1)) > 0.1 or np.any(np.abs(line[0]) > 0.5):
            continue
        local = line @ R
        if trimesh.proximity.closest_point(mesh, local)[1].min() > 0.012:
            actions.append(a)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        assert obs["contact"] == 0 and obs in env.observation_space
        np.testing.assert_array_equal(obs["point"], 0.0)
        np.testing.assert_array_equal(obs["normal"], 0.0)
        assert set(info) == INFO_KEYS - {"true_point"}  # left out: no contact, no point
        assert not terminated and not truncated and reward == -info["sim_time"] <= 0.0
    assert info["travel"] > 0.0 and info["sim_time"] > 0.0  # the last ones crossed the region


def test_touch_cost_depends_on_the_prior_not_on_the_truth(paper_env):
    """Two episodes, priors p1 != p2 (truth at the origin in both): a miss ray placed the same
    relative to the prior costs the same sim_time and travel, though it lies differently relative
    to the truth; and it costs the slow crossing of the search region, not zero."""
    env = paper_env
    u = env.unwrapped
    results = []
    for seed in (6, 7):
        obs, _ = env.reset(seed=seed)
        prior = obs["prior_pose"][:3]
        # 0.19 m above the prior: clear of the bunny (radius 0.126 m) wherever the truth lies.
        action = np.r_[prior + [0.45, 0.0, 0.19], -1.0, 0.0, 0.0]
        obs, reward, _, _, info = env.step(action)
        assert obs["contact"] == 0 and reward == -info["sim_time"]
        results.append((prior, info))
    (p1, info1), (p2, info2) = results
    assert np.max(np.abs(p1 - p2)) > 0.02  # the truth sits differently relative to the rays
    assert info1["travel"] == pytest.approx(info2["travel"], abs=1e-9)
    assert info1["sim_time"] == pytest.approx(info2["sim_time"], abs=1.01 * u.model.opt.timestep)
    radius = (
        max(np.linalg.norm(u.object_mesh.vertices, axis=1).max(), u.probe.hull_radius)
        + np.sqrt(3.0) * u.prior_translation_range
        + u.probe.tip_radius
        + u.probe.settings.standoff
    )
    chord = 2.0 * np.sqrt(radius**2 - 0.19**2)  # of the search region, crossed at probe_speed
    assert info1["travel"] == pytest.approx(0.45 + chord / 2.0, abs=2e-3)
    assert info1["sim_time"] > chord / u.probe.settings.probe_speed


@pytest.mark.parametrize(
    "action, fragment",
    [
        (np.zeros(5), "(5,)"),
        (np.zeros((2, 6)), "(2, 6)"),
        ("not a ray", "not a ray"),
        ([0.3, 0.0, 0.0, np.nan, 0.0, 0.0], "nan"),
        ([0.3, np.inf, 0.0, -1.0, 0.0, 0.0], "inf"),
        ([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], "[0.0, 0.0, 0.0]"),
        ([0.6, 0.0, 0.0, -1.0, 0.0, 0.0], "0.6"),
        ([0.0, -0.51, 0.0, 0.0, 1.0, 0.0], "-0.51"),
    ],
)
def test_bad_actions_raise_naming_the_value(env, action, fragment):
    env.reset(seed=1)
    with pytest.raises(ValueError) as err:
        env.step(action)
    assert fragment in str(err.value)
    _, _, _, _, info = env.step(np.array([0.3, 0.0, 0.0, -1.0, 0.0, 0.0]))
    assert info["touches"] == 1  # the rejected action did not count


def test_no_physics_warnings_during_touches(env):
    _, info = env.reset(seed=8)
    u = env.unwrapped
    for a in aimed_rays(
        u.object_mesh, pose_matrix(info["object_pose"]), 20, np.random.default_rng(8)
    ):
        env.step(a)
        assert not np.any(u.data.warning.number)


@pytest.mark.slow
def test_kwargs_are_validated():
    for kwargs in (
        {"noise_std": -0.1},
        {"render_mode": "human"},
        {"width": 0},
        {"tip_radius": 0.0},
        {"probe_speed": -1.0},
        {"camera": "nope"},
        {"object": "no_such_object"},
        {"tip_radius": 0.2},  # used to fail inside MuJoCo (the shaft)
        {"tip_radius": 0.03, "object": "bracket"},  # over half the bracket's radius
        {"prior_translation_range": 0.13, "task": "paper"},  # the search region would leave
        {"prior_translation_range": 0.1},  # the workspace (with the truth's region of 0.1 m)
        {"truth_position_range": 0.22},
        {"task": "nope"},
        {"truth_orientation": "sideways"},
        {"prior_rotation_range_deg": 181.0},
        {"noise_std": 1e6},
        {"travel_limit": 1.8},  # beyond the workspace diagonal
        {"approach_speed": np.inf},
        {"force_threshold": True},
        {"standoff": np.nan},
    ):
        with pytest.raises(ValueError, match=str(next(iter(kwargs.values())))):
            TactilePoseEnv(**kwargs)
    with pytest.raises(ValueError, match="standoff=0.4.*does not fit in the workspace"):
        TactilePoseEnv(standoff=0.4)
    for kwargs in (
        {"prior_translation_range": 0.128, "task": "paper"},
        {"truth_position_range": 0.21},
        {"tip_radius": 0.02, "object": "bracket"},
    ):
        TactilePoseEnv(**kwargs).close()  # the largest values allowed


@pytest.mark.slow
def test_pickle_rebuilds_the_env(env):
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    _, info = env.reset(seed=4)
    actions = aimed_rays(
        env.unwrapped.object_mesh, pose_matrix(info["object_pose"]), 2, np.random.default_rng(1)
    )
    assert_same(rollout(env.unwrapped, 4, actions), rollout(clone, 4, actions))
    clone.close()


@pytest.mark.slow
def test_async_vector_env_with_spawn(env):
    make = functools.partial(gymnasium.make, "envs:TactilePose-v0")
    vec = gymnasium.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, info = vec.reset(seed=[21, 22])
        _, single_info = env.reset(seed=21)
        actions = aimed_rays(
            env.unwrapped.object_mesh,
            pose_matrix(single_info["object_pose"]),
            2,
            np.random.default_rng(3),
        )
        obs, reward, terminated, truncated, info = vec.step(actions)
        single, r, *_ = env.step(actions[0])
        for k in OBS_KEYS:
            np.testing.assert_array_equal(obs[k][0], single[k])  # same numbers in a child process
        assert reward[0] == r and obs["point"].shape == (2, 3) and not terminated.any()
    finally:
        vec.close()


def test_action_dtypes(env):
    """The space is float32 with the same bounds; float32, float64 and integer actions all step
    (computed in float64); non-real dtypes and ragged input raise ValueError."""
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, [-0.5] * 3 + [-1.0] * 3)
    np.testing.assert_array_equal(env.action_space.high, [0.5] * 3 + [1.0] * 3)
    a64 = np.array([0.3, 0.01, 0.02, -1.0, 0.0, 0.0])
    env.action_space.seed(3)
    sampled = env.action_space.sample()
    assert sampled.dtype == np.float32
    for action in (a64, a64.astype(np.float32), [0, 0, 0, 1, 0, 0], sampled):
        env.reset(seed=1)
        obs, *_ = env.step(action)
        assert obs in env.observation_space
    bad_actions = (
        a64.astype(np.complex128),
        np.array(["0.3"] * 6),
        np.ones(6, bool),
        [0.3] * 5 + [[1]],
    )
    for bad in bad_actions:
        with pytest.raises(ValueError, match="expected 6"):
            env.step(bad)


@pytest.mark.parametrize("scale", [5e-324, 1e-310, 1e-200, 1e-150, 1.0, 1e150, 1e155, 1e300, 1e308])
def test_directions_of_any_magnitude_normalize_to_the_right_unit_vector(scale):
    """No overflow of the norm to inf (direction 0) and no denormal called zero."""
    from envs.actions import validate_action

    for unit in ([1.0, 0.0, 0.0], [0.6, -0.8, 0.0], [1.0, 1.0, -1.0]):
        unit = np.array(unit) / np.linalg.norm(unit)
        direction = unit / np.abs(unit).max() * scale  # largest component = scale
        if not np.all((direction == 0) == (unit == 0)):
            continue  # a component underflowed: that is another direction
        _, got = validate_action([0.1, 0.2, 0.3, *direction])
        atol = max(1e-15, 4 * 5e-324 / scale)  # denormal inputs are themselves quantized
        np.testing.assert_allclose(got, unit, rtol=0, atol=atol)
        assert np.linalg.norm(got) == pytest.approx(1.0, abs=1e-15)
    for unit in ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]):  # exact even for the smallest denormal
        _, got = validate_action([0.0, 0.0, 0.0, *(np.array(unit) * scale)])
        np.testing.assert_array_equal(got, unit)
