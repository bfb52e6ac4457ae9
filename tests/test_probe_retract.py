"""The probe's retract: a finger held by the hull behind its tip is let go (envs/probe.py)."""

import functools
import math

import gymnasium
import mujoco
import numpy as np
import pytest
from _probe_scene import cube_asset, make_probe

import envs.probe  # also registers TactilePose-v0 (envs)

HALF = 0.05  # m, half side of the test cube


@pytest.fixture(scope="module")
def box_asset(tmp_path_factory):
    return cube_asset(tmp_path_factory.mktemp("cube"), HALF)


def _retract_from(probe, travel, origin, direction):
    """Run ``probe``'s retract with the finger at ``travel`` (m) along the ray and its setpoint at
    0, as at the end of an approach that went there; returns the finger's travel after it."""
    _, windows = probe._place(np.asarray(origin, float), np.asarray(direction, float), 0.0)
    probe.physics.qpos[0], probe.physics.act[0] = travel, 0.0
    mujoco.mj_forward(probe.model, probe.data)
    state = {"steps": 0, "budget": 5000, "on_frame": None, "next_frame": math.inf}
    try:
        probe._retract(functools.partial(probe._advance, state), windows)
    finally:
        probe._set_collisions(True)
    return float(probe.physics.qpos[0])


def test_a_finger_held_by_the_hull_behind_its_tip_is_let_go(box_asset, monkeypatch):
    """The base at the cube's centre, the ray out through its top face, the tip just outside
    that face: retracting drives the tip into the cube, whose contact holds it. The held finger
    finishes the retract with collisions off; without that, the touch runs out of steps."""
    probe, model, _, _ = make_probe(box_asset)
    outside = HALF + probe.tip_radius + 1e-4  # m of travel: the tip clear above the top face
    assert _retract_from(probe, outside, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)) <= 1e-3
    assert model.opt.disableflags == 0  # collisions back on
    monkeypatch.setattr(envs.probe, "_HELD_STEPS", 10**9)
    with pytest.raises(RuntimeError, match="did not finish in 5000 steps"):
        _retract_from(probe, outside, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))


@pytest.mark.slow
def test_the_held_touch_found_on_the_global_bracket_finishes():
    """The case found: ``mi_random``'s 10th touch on the ``global`` bracket at seed 1044 raised
    RuntimeError (its tip passed a hull's edge with its momentum, the hull then behind it)."""
    ray = (-0.0320364325647594, 0.0190490010210355, -0.0766810833090494)
    ray += (0.6714793530751942, 0.7125283476098798, -0.2035161719521409)
    env = gymnasium.make("TactilePose-v0", object="bracket", task="global")
    try:
        env.reset(seed=1044)
        obs, *_ = env.step(np.array(ray))
        assert obs["contact"] == 1 and env.unwrapped.probe.model.opt.disableflags == 0
    finally:
        env.close()
