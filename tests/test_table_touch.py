"""The touch model knows the table (agents.touch_model.table_stop, ``SensorModel.floor``): a ray
whose tip meets the table top before the object is a miss for the belief, as it is for the env's
probe (its tip collides with the table, and the step reports no contact)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import trimesh

import envs  # noqa: F401  (registers TactilePose-v0)
from agents import make_agent
from agents.geometry import RayCaster
from agents.touch_model import SensorModel, Surface, table_stop, tip_travel, touch_log_likelihood
from agents.update_information import predicted_touches
from tiqf.quaternion import pose_to_matrix

R = 0.004  # m, the tip radius
FLOOR = 0.1  # m, the table top's z
MESH = trimesh.creation.box(extents=(0.10, 0.06, 0.04))
ON_TABLE = np.eye(4)
ON_TABLE[2, 3] = FLOOR + 0.02  # the box's bottom face on the table


def _ray(origin, target) -> np.ndarray:
    d = np.asarray(target, float) - origin
    return np.concatenate([origin, d / np.linalg.norm(d)])


# Descending onto the box's side face x = -0.05 just above the table (at z = FLOOR + 1 mm): the
# tip, r = 4 mm, would have to go below FLOOR + r, so the table stops it first.
LOW = _ray(np.array([-0.25, 0.0, FLOOR + 0.03]), [-0.05, 0.0, FLOOR + 0.001])
TOP = _ray(np.array([0.0, 0.0, FLOOR + 0.3]), [0.0, 0.0, FLOOR])  # onto the top face


def test_the_table_stop_is_where_the_tip_meets_the_table_top():
    down = np.array([[0.0, 0.0, 0.3, 0.0, 0.0, -1.0]])
    np.testing.assert_allclose(table_stop(down, FLOOR, R), [0.3 - FLOOR - R])
    slant = np.array([[0.0, 0.0, 0.3, 0.6, 0.0, -0.8]])  # unit: travel = height / 0.8
    np.testing.assert_allclose(table_stop(slant, FLOOR, R), [(0.3 - FLOOR - R) / 0.8])
    level_and_up = np.array([[0.0, 0.0, 0.3, 1.0, 0.0, 0.0], [0.0, 0.0, 0.3, 0.0, 0.6, 0.8]])
    assert np.all(np.isinf(table_stop(level_and_up, FLOOR, R)))


def test_a_touch_beyond_the_table_stop_is_a_predicted_miss():
    caster, rays, poses = RayCaster(MESH), np.stack([LOW, TOP]), ON_TABLE[None]
    free, _ = tip_travel(caster, rays, poses, R)
    table, cos = tip_travel(caster, rays, poses, R, FLOOR)
    assert np.all(np.isfinite(free))  # without the table both rays touch the box
    assert free[0, 0] > table_stop(rays, FLOOR, R)[0]  # ... the low one past the table stop
    assert np.isnan(table[0, 0]) and np.isnan(cos[0, 0])  # with it, a miss
    assert table[0, 1] == pytest.approx(free[0, 1]) == pytest.approx(0.3 - 0.04 - R)


def test_the_planners_predicted_touch_is_stopped_by_the_table_too():
    caster, surface, rays = RayCaster(MESH), Surface(MESH), np.stack([LOW, TOP])
    free, points, normals = predicted_touches(caster, surface, rays, ON_TABLE[None], R)
    table, t_points, t_normals = predicted_touches(caster, surface, rays, ON_TABLE[None], R, FLOOR)
    assert free.tolist() == [[True, True]] and table.tolist() == [[False, True]]
    assert np.all(t_points[0, 0] == 0.0) and np.all(t_normals[0, 0] == 0.0)  # a miss's zeros
    np.testing.assert_array_equal(t_points[0, 1], points[0, 1])  # the top face's touch kept


def test_a_miss_the_table_explains_costs_the_pose_nothing():
    caster, surface = RayCaster(MESH), None  # misses only: the surface is not looked at
    rays = LOW[None]
    contact, zeros = np.zeros(1, bool), np.zeros((1, 3))
    args = (caster, surface, rays, contact, zeros, zeros, ON_TABLE[None])
    plain = touch_log_likelihood(*args, SensorModel(tip_radius=R))
    tabled = touch_log_likelihood(*args, SensorModel(tip_radius=R, floor=FLOOR))
    np.testing.assert_allclose(plain, np.log(SensorModel().miss_eps))  # the ray crosses the box
    np.testing.assert_allclose(tabled, 0.0)  # the table stopped the tip first: as predicted
    with pytest.raises(ValueError, match="floor"):
        SensorModel(floor=float("nan"))


@pytest.fixture(scope="module")
def table_env():
    env = gymnasium.make("TactilePose-v0", object="block", task="table", max_episode_steps=50)
    yield env
    env.close()


def _low_ray(mesh, T: np.ndarray, height: float, rng) -> np.ndarray:
    """A ray descending at 10° onto a side face of ``mesh`` at the pose T, aimed 1 mm above the
    table top at ``height`` (a point of the face found by sampling its surface)."""
    points, faces = trimesh.sample.sample_surface(mesh, 20000, seed=rng)
    world = points @ T[:3, :3].T + T[:3, 3]
    normals = mesh.face_normals[faces] @ T[:3, :3].T
    side = (np.abs(world[:, 2] - height - 0.001) < 5e-4) & (np.abs(normals[:, 2]) < 0.1)
    k = int(np.flatnonzero(side)[0])
    out = normals[k] * np.array([1.0, 1.0, 0.0])
    out /= np.linalg.norm(out)
    back = 0.15 * (out * np.cos(np.deg2rad(10.0)) + np.array([0, 0, np.sin(np.deg2rad(10.0))]))
    return _ray(world[k] + back, world[k])


@pytest.mark.slow
def test_the_agent_predicts_the_probes_table_stop(table_env):
    obs, info = table_env.reset(seed=2)
    mesh = table_env.unwrapped.object_mesh
    height = info["task"]["table"]["height"]
    T = pose_to_matrix(info["object_pose"])
    ray = _low_ray(mesh, T, height, np.random.default_rng(0))
    agent = make_agent("mi", mesh, np.random.default_rng(0), task=info["task"])
    plain = make_agent("mi", mesh, np.random.default_rng(0), task=None)
    assert agent.sensor.floor == height and plain.sensor.floor is None  # from the task only
    tip = agent.sensor.tip_radius
    free, _ = tip_travel(agent.caster, ray[None], T[None], tip)
    modelled, _ = tip_travel(agent.caster, ray[None], T[None], tip, agent.sensor.floor)
    assert np.isfinite(free[0, 0]) and np.isnan(modelled[0, 0])
    obs, *_, step = table_env.step(ray)  # the env's probe: stopped by the table, no contact
    assert obs["contact"] == 0
    assert step["travel"] == pytest.approx(table_stop(ray[None], height, tip)[0], abs=1.5e-3)
