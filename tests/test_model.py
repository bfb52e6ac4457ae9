"""The MJCF model files (Menagerie-style checks): each file compiles, the composed scene steps
without MuJoCo warnings, every part is named and classed, and nothing in it goes unused."""

import json

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from assets import ASSETS_DIR
from envs.object_mjcf import MJCF_FILE, object_mjcf
from envs.objects import bundled_objects, resolve_object
from envs.physics import ScenePhysics
from envs.probe import Probe, ProbeSettings
from envs.scene import GHOST_GROUPS, MODELS_DIR, PROBE_TIP, SceneConfig, build_scene, compile_scene

OBJ = mujoco.mjtObj

#: The overlay ghosts' visual geoms: in their own hidden groups (envs.scene.GHOST_GROUPS).
GHOST_GEOM_GROUPS = {f"ghost_{n}_visual": g for n, g in GHOST_GROUPS.items()}


def _compile_file(path) -> mujoco.MjModel:
    root = mjcf.from_path(str(path))
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())


def _step_without_warnings(model: mujoco.MjModel, steps: int = 200) -> mujoco.MjData:
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        if model.nu:
            lo, hi = model.actuator_ctrlrange.T
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert not np.any(data.warning.number), data.warning.number
    return data


@pytest.mark.parametrize("name", ["probe.xml", "scene.xml"])
def test_model_file_compiles_and_steps_alone(name):
    _step_without_warnings(_compile_file(MODELS_DIR / name))


@pytest.mark.parametrize("name", bundled_objects())
def test_bundled_object_xml_is_the_pipelines_and_compiles(name):
    directory = ASSETS_DIR / name
    meta = json.loads((directory / "meta.json").read_text())
    text = (directory / MJCF_FILE).read_text()
    assert text == object_mjcf(meta["visual_file"], meta["collision_files"])
    model = _compile_file(directory / MJCF_FILE)
    assert model.ngeom == 1 + meta["hull_count"] and model.nmesh == model.ngeom


@pytest.fixture(scope="module", params=["bunny", "bottle"])
def scene(request):
    return compile_scene(build_scene(resolve_object(request.param), SceneConfig()))


def test_scene_steps_without_warnings_and_has_the_named_parts(scene):
    data = _step_without_warnings(scene)
    physics = ScenePhysics(scene, data)  # raises ValueError naming a missing part
    assert scene.nmocap == 3 and scene.nu == 1 and scene.njnt == 1
    assert scene.body_mocapid[scene.geom_bodyid[physics.tip_geom]] == -1  # the finger moves
    for kind, count in (
        (OBJ.mjOBJ_BODY, scene.nbody),
        (OBJ.mjOBJ_GEOM, scene.ngeom),
        (OBJ.mjOBJ_CAMERA, scene.ncam),
        (OBJ.mjOBJ_LIGHT, scene.nlight),
        (OBJ.mjOBJ_MESH, scene.nmesh),
    ):
        names = [mujoco.mj_id2name(scene, kind, i) for i in range(count)]
        assert all(names) and len(set(names)) == count, (kind, names)
    assert scene.nsensor == 0 and scene.nsite == 0  # none is read: none is defined


def test_scene_classes_visual_group_2_collision_group_3(scene):
    for g in range(scene.ngeom):
        name = mujoco.mj_id2name(scene, OBJ.mjOBJ_GEOM, g)
        collides = bool(scene.geom_contype[g] or scene.geom_conaffinity[g])
        assert scene.geom_group[g] == (3 if collides else GHOST_GEOM_GROUPS.get(name, 2)), name
        if collides:  # one contact model for the tip and every hull
            np.testing.assert_array_equal(scene.geom_friction[g], [0.3, 0.005, 0.0001])
            np.testing.assert_array_equal(scene.geom_solref[g], [2 * scene.opt.timestep, 1.0])
            assert scene.geom_condim[g] == 3
    tip = mujoco.mj_name2id(scene, OBJ.mjOBJ_GEOM, PROBE_TIP)
    finger = scene.geom_bodyid == scene.geom_bodyid[tip]
    assert np.flatnonzero(finger & (scene.geom_contype > 0)).tolist() == [tip]


@pytest.mark.slow
def test_touch_force_counts_only_the_tips_contacts():
    """A second moving body pressed into the object (a free pebble) makes contacts of its own:
    the touch reads the tip's only, and the probe falls back to collisions at every step."""
    asset = resolve_object("bunny")
    plain = compile_scene(build_scene(asset, SceneConfig()))
    root = build_scene(asset, SceneConfig())
    pebble = root.worldbody.add("body", name="pebble", pos=(0.0, 0.0, -0.05))
    pebble.add("freejoint", name="pebble_free")
    pebble.add("geom", name="pebble_geom", type="sphere", size=(0.01,), mass=0.01, group=3)
    model = compile_scene(root)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    physics = ScenePhysics(model, data)
    assert data.ncon > 0 and physics.tip_contacts() == []  # the pebble touches the object
    assert physics.touch_force() == (0.0, -1)

    origin, direction = np.array([0.3, 0.0, 0.02]), np.array([-1.0, 0.0, 0.0])
    results = []
    for m in (plain, model):
        probe = Probe(m, mujoco.MjData(m), ProbeSettings())
        probe.set_search_region(np.zeros(3), 0.12)
        results.append(probe.touch(origin, direction))
        assert probe.skip_free_collisions == (m is plain)
    a, b = results
    assert a.contact and b.contact
    np.testing.assert_allclose(b.point, a.point, atol=1e-9)
    assert b.travel == pytest.approx(a.travel, abs=1e-9)
    assert b.force == pytest.approx(a.force, rel=1e-6)
