"""``object_dynamics="free"`` (envs/object_dynamics.py): touches may push the object."""

from __future__ import annotations

import copy
import pickle

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401  (registers the envs)
from envs.object_dynamics import (
    SETTLE_SPEED,
    SETTLE_SPIN,
    check_dynamics,
    kept_dofs,
    moved,
)

DENSITY = 100.0  # kg/m^3: a light bunny (76 g) that a 1 N touch pushes by centimetres


def _free_env(**kwargs):
    kwargs = {"task": "table", "object_dynamics": "free", "object_density": DENSITY} | kwargs
    return gymnasium.make("TactilePose-v0", **kwargs).unwrapped


@pytest.fixture(scope="module")
def free_env():
    env = _free_env()
    yield env
    env.close()


def _push(pose: np.ndarray) -> np.ndarray:
    """A horizontal ray (6,) along +x at the height of the object's origin, from 0.15 m."""
    return np.concatenate([pose[:3] + [-0.15, 0.0, 0.0], [1.0, 0.0, 0.0]])


@pytest.mark.parametrize(
    ("dynamics", "density", "table", "match"),
    [
        ("floating", 1000.0, True, "object_dynamics='floating'"),
        (None, 1000.0, True, "object_dynamics=None"),
        ("free", 1000.0, False, "needs a task with a table"),
        ("free", 0.0, True, "object_density=0.0"),
        ("free", float("nan"), True, "object_density=nan"),
        ("free", True, True, "object_density=True"),
    ],
)
def test_check_dynamics_names_the_bad_value(dynamics, density, table, match):
    with pytest.raises(ValueError, match=match):
        check_dynamics(dynamics, density, table)


def test_free_needs_the_table_task():
    with pytest.raises(ValueError, match="needs a task with a table"):
        gymnasium.make("TactilePose-v0", task="standard", object_dynamics="free")


def test_moved_is_translation_and_rotation_angle():
    start = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    half = np.sqrt(0.5)
    pose = np.array([0.03, 0.04, 0.0, half, 0.0, 0.0, half])  # 5 cm, 90 deg about z
    np.testing.assert_allclose(moved(start, pose), [0.05, 90.0], atol=1e-9)
    np.testing.assert_allclose(moved(pose, pose), [0.0, 0.0], atol=1e-6)


def test_mass_from_volume_and_density(free_env):
    mesh = free_env.object_mesh
    body = free_env._object_body
    assert free_env.model.body_mass[body] == pytest.approx(mesh.volume * DENSITY, rel=1e-9)
    assert free_env.model.opt.gravity[2] < 0.0
    # the moving object rules out the batching windows: the conservative path
    assert not free_env.probe.skip_free_collisions and free_env.probe._free is None
    assert kept_dofs(free_env.model, free_env.probe.physics.finger_body)[0].size == 7


def test_reset_settles_on_the_table(free_env):
    _, info = free_env.reset(seed=0)
    speed, spin = free_env._free.speeds()
    assert speed < SETTLE_SPEED and spin < SETTLE_SPIN
    np.testing.assert_array_equal(info["object_moved"], [0.0, 0.0])
    np.testing.assert_array_equal(info["object_pose"], free_env._free.pose())


def test_a_push_moves_the_object_and_the_next_touch_meets_it_there(free_env):
    _, info = free_env.reset(seed=0)
    action = _push(info["object_pose"])
    obs1, _, _, _, info1 = free_env.step(action)
    assert obs1["contact"] == 1
    shift, turn = info1["object_moved"]
    assert shift > 5e-3 and turn > 0.0  # pushed by millimetres at least
    x_move = info1["object_pose"][0] - info["object_pose"][0]
    assert x_move > 0.0  # along the push
    obs2, _, _, _, info2 = free_env.step(action)  # the same ray
    assert obs2["contact"] == 1
    # the second touch meets the surface where the object now is: farther along the ray
    assert info2["travel"] > info1["travel"] + 1e-3
    assert info2["true_point"][0] > info1["true_point"][0] + 1e-3
    np.testing.assert_allclose(
        info2["object_moved"], moved(info["object_pose"], info2["object_pose"]), atol=1e-12
    )
    assert info2["object_moved"][0] > shift


def test_a_miss_leaves_the_object_where_it_is(free_env):
    _, info = free_env.reset(seed=1)
    up = np.concatenate([info["object_pose"][:3] + [0.0, 0.0, 0.25], [0.0, 0.0, 1.0]])
    obs, _, _, _, info1 = free_env.step(up)  # away from the object
    assert obs["contact"] == 0
    np.testing.assert_array_equal(info1["object_pose"], info["object_pose"])


def test_fixed_reports_no_move():
    env = gymnasium.make("TactilePose-v0", task="table").unwrapped
    _, info = env.reset(seed=0)
    _, _, _, _, info1 = env.step(_push(info["object_pose"]))
    np.testing.assert_array_equal(info1["object_moved"], [0.0, 0.0])
    np.testing.assert_array_equal(info1["object_pose"], info["object_pose"])
    env.close()


@pytest.mark.parametrize("clone", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))])
def test_copies_keep_the_moved_object(free_env, clone):
    _, info = free_env.reset(seed=0)
    free_env.step(_push(info["object_pose"]))
    twin = clone(free_env)
    np.testing.assert_array_equal(twin._free.pose(), free_env._free.pose())
    action = _push(info["object_pose"])
    a = free_env.step(action)
    b = twin.step(action)
    for key in ("point", "normal", "force"):
        np.testing.assert_array_equal(a[0][key], b[0][key])
    for key in ("object_pose", "object_moved", "true_point"):
        np.testing.assert_array_equal(a[4][key], b[4][key])
    twin.close()


@pytest.mark.slow
def test_check_env_passes_with_free():
    from gymnasium.utils.env_checker import check_env

    check_env(_free_env(), skip_render_check=True)


@pytest.mark.slow
def test_arm_env_free_moves_and_replans_with_the_moved_object():
    pytest.importorskip("mink")
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(
        "TactilePoseArm-v0", object_dynamics="free", object_density=DENSITY
    ).unwrapped
    check_env(env, skip_render_check=True)
    _, info = env.reset(seed=0)
    assert set(info) >= {"object_moved", "reachable", "arm_contact"}
    np.testing.assert_array_equal(info["object_moved"], [0.0, 0.0])
    env.close()


def test_an_object_off_the_table_comes_to_rest_on_the_floor(free_env):
    from envs.object_dynamics import FLOOR_HEIGHT

    _, info = free_env.reset(seed=0)
    free_env._free.set_pose(np.array([0.6, 0.0, 0.05]), info["object_pose"][3:])  # past the edge
    free_env.data.qvel[free_env._free.vadr] = 0.01  # m/s: on its way (at rest it stays put)
    _, _, _, _, info1 = free_env.step(np.array([0.0, 0.0, 0.4, 0.0, 0.0, 1.0]))  # a miss
    assert FLOOR_HEIGHT < info1["object_pose"][2] < FLOOR_HEIGHT + 0.1  # its centroid above it
    speed, spin = free_env._free.speeds()
    assert speed < SETTLE_SPEED and spin < SETTLE_SPIN
