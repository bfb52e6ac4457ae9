"""Offscreen rendering, the Fig. 1 overlays and the frame callback."""

import gymnasium
import numpy as np
import pytest
from _gl import require_gl

import envs  # noqa: F401  (registers TactilePose-v0)


@pytest.fixture(autouse=True)
def _gl():
    require_gl()


RAY = np.array([0.25, 0.02, 0.03, -1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def env():
    e = gymnasium.make("TactilePose-v0", render_mode="rgb_array", width=320, height=240)
    e.reset(seed=0)
    yield e.unwrapped
    e.close()


def test_frame_is_a_nonconstant_rgb_image(env):
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0
    # The red-ish true object is in view, near the centre of the default camera.
    centre = frame[80:160, 110:210].reshape(-1, 3).astype(int)
    assert np.sum((centre[:, 0] > 150) & (centre[:, 0] > centre[:, 1] + 60)) > 500


def test_overlays_change_the_frame_and_hide_again(env):
    env.set_overlay()
    plain = env.render()
    offset = np.eye(4)
    offset[:3, 3] = (0.03, -0.02, 0.0)
    for overlay in (
        {"estimate": offset},
        {"initial": offset},
        {"rays": [(RAY[:3], RAY[3:])]},
        {"rays": [RAY]},
        {"points": np.array([[0.1, 0.0, 0.1], [0.0, -0.1, 0.12]])},
    ):
        env.set_overlay(**overlay)
        assert np.abs(env.render().astype(int) - plain).sum() > 1000, overlay
    env.set_overlay(estimate=offset)
    green = env.render().astype(int)
    env.set_overlay(initial=offset)
    blue = env.render().astype(int)
    assert (green[..., 1] - green[..., 2]).sum() > (blue[..., 1] - blue[..., 2]).sum()
    env.set_overlay()
    np.testing.assert_array_equal(env.render(), plain)  # hidden again, bit for bit


def test_bad_overlays_raise(env):
    with pytest.raises(ValueError, match="estimate"):
        env.set_overlay(estimate=np.eye(3))
    with pytest.raises(ValueError, match="ray"):
        env.set_overlay(rays=[np.zeros(6)])
    with pytest.raises(ValueError, match=r"\(2, 2\)"):
        env.set_overlay(points=np.zeros((2, 2)))


def test_frame_callback_streams_the_moving_probe(env):
    env.reset(seed=0)
    frames = []
    env.set_frame_callback(frames.append, fps=20.0)
    try:
        obs, _, _, _, info = env.step(RAY)
    finally:
        env.set_frame_callback(None)
    assert obs["contact"] == 1
    assert len(frames) >= info["sim_time"] * 20.0
    assert all(f.shape == (240, 320, 3) and f.dtype == np.uint8 for f in frames)
    distinct = {f.tobytes() for f in frames}
    assert len(distinct) >= len(frames) // 2  # the probe moves between frames
    count = len(frames)
    env.step(RAY)  # no callback: no frames
    assert len(frames) == count


def test_rendering_does_not_change_the_physics(env):
    env.reset(seed=2)
    headless = env.step(RAY)
    env.reset(seed=2)
    env.set_frame_callback(lambda frame: None, fps=60.0)
    try:
        rendered = env.step(RAY)
    finally:
        env.set_frame_callback(None)
    for k in headless[0]:
        np.testing.assert_array_equal(headless[0][k], rendered[0][k])
    assert headless[1] == rendered[1] and headless[4]["travel"] == rendered[4]["travel"]


def test_close_frees_and_render_recreates(env):
    env.close()
    assert env.render().shape == (240, 320, 3)


def test_headless_env_does_not_render():
    e = gymnasium.make("TactilePose-v0").unwrapped
    assert e.render() is None
    with pytest.raises(ValueError, match="rgb_array"):
        e.set_frame_callback(lambda frame: None)
    e.close()
