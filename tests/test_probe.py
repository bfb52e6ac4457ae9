"""Probe physics: guarded-move touches against a box (exact geometry) and the bunny."""

import dataclasses

import mujoco
import numpy as np
import pytest
import trimesh
from _probe_scene import cube_asset, make_probe

from envs.objects import resolve_object
from envs.probe import _GUARD, Probe, ProbeSettings
from envs.scene import (
    GHOST_GROUPS,
    OBJECT_BODY,
    PROBE_TIP,
)

HALF = 0.05  # m, half side of the test cube
RANGE = 0.05  # m, prior translation range per axis for the search-region tests

#: The overlay ghosts' visual geoms: in their own hidden groups (envs.scene.GHOST_GROUPS).
GHOST_GEOM_GROUPS = {f"ghost_{n}_visual": g for n, g in GHOST_GROUPS.items()}


@pytest.fixture(scope="module")
def box_asset(tmp_path_factory):
    return cube_asset(tmp_path_factory.mktemp("cube"), HALF)


def set_true_position(model, position):
    """Move the (static) object body to ``position`` (3,) m, as the env does at reset."""
    model.body_pos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)] = position


@pytest.fixture(scope="module")
def box_probe(box_asset):
    return make_probe(box_asset)


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@pytest.mark.parametrize(
    "origin, direction",
    [
        ((0.25, 0.01, -0.02), (-1.0, 0.0, 0.0)),  # head-on, from outside the standoff sphere
        ((0.08, -0.02, 0.03), (-1.0, 0.0, 0.0)),  # from inside it
        ((0.2, 0.0, -0.03), (-1.0, 0.0, 0.3)),  # oblique onto the +x face
        ((0.01, 0.02, -0.3), (0.1, -0.05, 1.0)),  # from below onto the -z face
    ],
)
def test_box_contact_is_on_the_face_with_its_normal(box_probe, origin, direction):
    probe, model, _, cfg = box_probe
    origin, direction = np.array(origin), unit(direction)
    res = probe.touch(origin, direction)
    assert res.contact and res.force >= probe.settings.force_threshold
    axis = int(np.argmax(np.abs(direction)))
    n_expected = np.zeros(3)
    n_expected[axis] = -np.sign(direction[axis])
    np.testing.assert_allclose(res.normal, n_expected, atol=1e-6)
    # The reported point lies on the face (the mid-penetration placement undone) ...
    assert abs(res.point @ n_expected - HALF) < 2e-5
    # ... where the spherical tip touches it: straight below the tip centre, which has pressed
    # in by the contact's compliance (and at most one more step) when the approach ends.
    tip_centre = origin + res.travel * direction
    offset = tip_centre - res.point
    penetration = cfg.tip_radius - offset @ n_expected
    assert 0.0 < penetration < 2e-3
    assert np.linalg.norm(offset - (offset @ n_expected) * n_expected) < 5e-4
    # The touch took physical time: approach + retract, one timestep at a time.
    assert res.sim_time == pytest.approx(res.steps * model.opt.timestep)
    assert res.sim_time > 2 * res.travel / probe.settings.approach_speed


@pytest.mark.parametrize(
    "center, slack",
    [((0.0, 0.0, 0.0), 0.0), ((0.04, -0.03, 0.05), np.sqrt(3.0) * RANGE)],  # exact / a prior's
)
def test_chunked_stepping_equals_single_stepping(box_asset, center, slack):
    """A frame callback every timestep forces single steps: the touch must not change at all,
    hits and misses, with the chunks inside the search region but outside the contact ball."""
    probe, model, data, _ = make_probe(box_asset, center=center, slack=slack)
    rng = np.random.default_rng(0)
    calls, lead = [], []

    def on_frame():
        calls.append(1)
        if data.ctrl[0] >= 0.0:  # approach: the finger trails its setpoint (batching relies on it)
            lead.append(data.qpos[0] - data.act[0])

    contacts = 0
    for _ in range(8):
        origin = rng.uniform(-0.3, 0.3, 3) + np.array([0.0, 0.0, 0.35])
        direction = unit(-origin + rng.uniform(-0.12, 0.12, 3))
        fast = probe.touch(origin, direction)
        slow = probe.touch(origin, direction, on_frame, model.opt.timestep)
        for field in dataclasses.fields(fast):
            a, b = getattr(fast, field.name), getattr(slow, field.name)
            assert np.array_equal(a, b, equal_nan=True), field.name
        assert len(calls) == slow.steps + 1  # one before each step, plus the final one
        calls.clear()
        contacts += fast.contact
    assert 0 < contacts < 8  # both hits and misses
    assert max(lead) < _GUARD


def test_touch_cost_depends_on_the_truth_only_through_the_contact(box_asset):
    """Same search region, true cube at two positions: a miss costs the same; a hit's travel and
    duration change by the shift of the contact along the ray, covered at probe_speed."""
    probe, model, _, _ = make_probe(box_asset, slack=np.sqrt(3.0) * RANGE)
    s = probe.settings
    head_on = (np.array([0.4, 0.01, -0.02]), np.array([-1.0, 0.0, 0.0]))
    beside = (np.array([0.4, 0.12, 0.0]), np.array([-1.0, 0.0, 0.0]))  # clear of both cubes
    results = []
    for x in (-RANGE, 0.6 * RANGE):
        set_true_position(model, [x, 0.0, 0.0])
        results.append((probe.touch(*head_on), probe.touch(*beside)))
    set_true_position(model, [0.0, 0.0, 0.0])
    (hit_a, miss_a), (hit_b, miss_b) = results
    for field in dataclasses.fields(miss_a):
        a, b = getattr(miss_a, field.name), getattr(miss_b, field.name)
        assert np.array_equal(a, b, equal_nan=True), field.name
    # The miss crossed the whole search region, at probe_speed.
    radius = HALF * np.sqrt(3.0) + np.sqrt(3.0) * RANGE + probe.tip_radius + s.standoff
    half_chord = np.sqrt(radius**2 - 0.12**2)
    assert not miss_a.contact and miss_a.travel == pytest.approx(0.4 + half_chord, abs=2e-3)
    assert miss_a.sim_time > 2.0 * half_chord / s.probe_speed
    assert hit_a.contact and hit_b.contact
    shift = 1.6 * RANGE  # the first cube is this much farther along the ray (-x)
    assert hit_a.travel - hit_b.travel == pytest.approx(shift, abs=1e-4)
    expected = shift / s.probe_speed + shift / s.approach_speed  # approach slow, retract fast
    assert hit_a.sim_time - hit_b.sim_time == pytest.approx(expected, abs=2 * model.opt.timestep)


def test_frame_callback_cadence(box_probe):
    probe, _, data, _ = box_probe
    times = []
    res = probe.touch(
        np.array([0.3, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), lambda: times.append(data.time), 0.05
    )
    assert len(times) >= 5
    np.testing.assert_allclose(np.diff(times[:-1]), 0.05, atol=1.01 * probe.model.opt.timestep)
    assert times[-1] == pytest.approx(res.sim_time)


def test_misses(box_probe):
    probe, _, _, _ = box_probe
    # Through the search region, beside the cube: the finger leaves the region, then retracts.
    side = probe.touch(np.array([0.3, 0.075, 0.075]), np.array([-1.0, 0.0, 0.0]))
    assert not side.contact and side.force == 0.0
    assert np.all(np.isnan(side.point)) and np.all(np.isnan(side.normal))
    assert 0.3 < side.travel < 0.3 + 0.2 and side.sim_time > 0.0
    # Away from the search region: nothing can be touched, the touch ends at once.
    away = probe.touch(np.array([0.3, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    assert not away.contact and away.travel == 0.0 and away.steps == 0 and away.sim_time == 0.0


def test_without_a_search_region_the_finger_searches_to_the_travel_limit(box_asset):
    probe, model, data, _ = make_probe(box_asset, travel_limit=0.3)
    probe = Probe(model, data, probe.settings)  # no set_search_region: all of space
    res = probe.touch(np.array([0.3, 0.2, 0.0]), np.array([-1.0, 0.0, 0.0]))  # beside the cube
    assert not res.contact and res.travel == pytest.approx(0.3, abs=1e-3)
    assert res.sim_time > 0.3 / probe.settings.probe_speed


@pytest.mark.parametrize(
    "center, radius, fragment",
    [((0.0, 0.0), 0.1, "(0.0, 0.0)"), ((0.0, np.nan, 0.0), 0.1, "nan"), ((0, 0, 0), -1.0, "-1.0")],
)
def test_search_region_is_validated(box_probe, center, radius, fragment):
    probe, _, _, _ = box_probe
    with pytest.raises(ValueError) as err:
        probe.set_search_region(center, radius)
    assert fragment in str(err.value)


def test_travel_limit_stops_the_finger(box_asset):
    probe, _, _, _ = make_probe(box_asset, travel_limit=0.1)
    res = probe.touch(np.array([0.4, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]))  # cube at 0.35 m
    assert not res.contact
    assert res.travel == pytest.approx(0.1, abs=1e-3)


def test_physics_warning_raises(box_asset):
    probe, model, _, _ = make_probe(box_asset)
    kp = 1e4  # N/m: with the 10 g finger, omega * dt = 4 and the explicit servo diverges
    model.actuator_gainprm[0, 0], model.actuator_biasprm[0, 1] = kp, -kp
    with pytest.raises(RuntimeError, match="MuJoCo warning"):
        probe.touch(np.array([0.3, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"probe_speed": 0.0}, "probe_speed"),
        ({"approach_speed": float("nan")}, "approach_speed"),
        ({"force_threshold": -1.0}, "force_threshold"),
        ({"standoff": -0.01}, "standoff"),
    ],
)
def test_settings_are_validated(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ProbeSettings(**kwargs)


@pytest.mark.slow
def test_speed_above_the_drive_limit_is_rejected(box_asset):
    with pytest.raises(ValueError, match="approach_speed"):
        make_probe(box_asset, settings=ProbeSettings(approach_speed=2.0), max_speed=1.0)


@pytest.mark.slow
def test_bunny_contacts_touch_the_collision_hulls():
    """On the bunny, every contact point lies on the surface of the union of the hulls."""
    asset = resolve_object("bunny")
    probe, model, data, _ = make_probe(asset)
    hulls = [trimesh.load(p, force="mesh") for p in asset.collision_mesh_paths]
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(40):
        direction = unit(rng.normal(size=3))
        origin = -0.3 * direction + np.cross(direction, rng.uniform(-0.03, 0.03, 3))
        res = probe.touch(origin, direction)
        assert not np.any(data.warning.number)
        if not res.contact:
            continue
        hits += 1
        signed = np.array([trimesh.proximity.signed_distance(h, res.point[None])[0] for h in hulls])
        assert np.max(signed) < 1e-4  # inside no hull by more than 0.1 mm ...
        assert np.min(np.abs(signed)) < 1e-4  # ... and on the surface of one
    assert hits >= 30


def test_scene_parts_are_named_and_classed(box_probe):
    """Every part has a name; visual geoms never collide (group 2), collision geoms are group 3."""
    _, model, _, _ = box_probe
    obj = mujoco.mjtObj
    for kind, count in (
        (obj.mjOBJ_BODY, model.nbody),
        (obj.mjOBJ_GEOM, model.ngeom),
        (obj.mjOBJ_SITE, model.nsite),
        (obj.mjOBJ_JOINT, model.njnt),
        (obj.mjOBJ_ACTUATOR, model.nu),
        (obj.mjOBJ_SENSOR, model.nsensor),
        (obj.mjOBJ_CAMERA, model.ncam),
        (obj.mjOBJ_LIGHT, model.nlight),
    ):
        names = [mujoco.mj_id2name(model, kind, i) for i in range(count)]
        assert all(names) and len(set(names)) == count, (kind, names)
    assert model.ncam >= 1 and model.nsensor == 0 and model.nsite == 0  # nothing unused
    for i in range(model.ngeom):
        name = mujoco.mj_id2name(model, obj.mjOBJ_GEOM, i)
        collides = model.geom_contype[i] or model.geom_conaffinity[i]
        assert model.geom_group[i] == (3 if collides else GHOST_GEOM_GROUPS.get(name, 2)), name
    colliding = {
        mujoco.mj_id2name(model, obj.mjOBJ_GEOM, i)
        for i in range(model.ngeom)
        if model.geom_contype[i]
    }
    assert colliding == {PROBE_TIP, "object/collision_000"}
    assert np.all(model.opt.gravity == 0.0)


@pytest.mark.parametrize(
    "origin, direction, face",
    [
        ((0.03, 0.01, 0.0), (1.0, 0.0, 0.0), -1.0),  # inside the cube: meets the -x face
        # 2 mm off the -x face, aimed away from it: the finger comes from behind, through where
        # the cube is, so it meets the +x face.
        ((-0.052, 0.0, 0.01), (-1.0, 0.0, 0.0), 1.0),
    ],
)
def test_blocked_start_meets_the_face_behind_the_origin(box_probe, origin, direction, face):
    """The tip cannot be at the origin: the finger comes along the ray from the nearest clear
    point behind it and touches the face there (exact geometry: the cube)."""
    probe, model, data, cfg = box_probe
    origin, direction = np.array(origin), unit(direction)
    back = probe.start_offset(origin, direction)
    assert back > 0.0
    res = probe.touch(origin, direction)
    assert res.contact and not np.any(data.warning.number)
    np.testing.assert_allclose(res.normal, [face, 0.0, 0.0], atol=1e-6)
    assert abs(res.point[0] - face * HALF) < 2e-5
    # travel is from the ray origin: negative; the tip centre ends about one tip radius outside
    # the face (pressed in by the contact's compliance).
    tip_centre = origin + res.travel * direction
    outside = face * (tip_centre[0] - face * HALF)
    assert res.travel < 0.0 and 0.002 < outside <= cfg.tip_radius
    assert res.sim_time == pytest.approx(res.steps * model.opt.timestep) and res.sim_time > 0.0
    # The finger started at rest at the first clear point, within one search step of the face.
    start = origin - back * direction
    clear = face * (start[0] - face * HALF) - cfg.tip_radius
    assert 0.0 < clear <= 1e-3 + 1e-9
    # Chunked stepping equals single stepping here too.
    slow = probe.touch(origin, direction, lambda: None, model.opt.timestep)
    for field in dataclasses.fields(res):
        assert np.array_equal(getattr(res, field.name), getattr(slow, field.name)), field.name


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bunny", "bracket"])
def test_switching_collisions_off_where_no_contact_can_exist_changes_nothing(name):
    """Where the reach windows (k-DOPs of the hulls pushed out by the tip radius) rule a contact
    out, collision detection is off and the chunks run in the probe-only model; with collisions
    always on in the scene, every touch (into the object, past it, blocked starts) is the same,
    bit for bit."""
    asset = resolve_object(name)
    fast, model, _, _ = make_probe(asset, center=(0.01, -0.02, 0.01), slack=0.1)
    exact = Probe(model, mujoco.MjData(model), fast.settings)
    exact.set_search_region(*fast.search_region)
    exact.skip_free_collisions = False
    rng = np.random.default_rng(3)
    contacts = 0
    for i in range(60):
        direction = unit(rng.normal(size=3))
        scale = 0.02 if i % 6 == 0 else 0.3  # some origins inside the object: blocked starts
        origin = -scale * direction + np.cross(direction, rng.uniform(-0.06, 0.06, 3))
        a, b = fast.touch(origin, direction), exact.touch(origin, direction)
        for field in dataclasses.fields(a):
            assert np.array_equal(getattr(a, field.name), getattr(b, field.name), equal_nan=True)
        contacts += a.contact
        assert model.opt.disableflags == 0  # switched back on after every touch
    assert 20 < contacts < 60
    assert fast._free is not None and exact._free is None
