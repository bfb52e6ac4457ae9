"""Offscreen rendering, the Fig. 1 overlays and the frame callback."""

import gymnasium
import mujoco
import numpy as np
import pytest
from _gl import require_gl

import envs  # noqa: F401  (registers TactilePose-v0)
from envs.frame_marks import project
from envs.render import GHOST_RGB, HIT_RGB, MISS_RGB
from envs.scene import OBJECT_BODY


@pytest.fixture(autouse=True)
def _gl():
    require_gl()


RAY = np.array([0.25, 0.02, 0.03, -1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def env(make_env):
    """The paper task: the truth upright at the origin, where RAY and the overlays are placed."""
    e = make_env(task="paper", render_mode="rgb_array", width=320, height=240)
    e.reset(seed=0)
    return e.unwrapped


@pytest.mark.slow
def test_frame_is_a_nonconstant_rgb_image(env):
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0
    # The red-ish true object is in view, near the centre of the default camera.
    centre = frame[80:160, 110:210].reshape(-1, 3).astype(int)
    assert np.sum((centre[:, 0] > 150) & (centre[:, 0] > centre[:, 1] + 60)) > 500


@pytest.mark.slow  # ~1 s with its fixture: test-fast keeps under 25 s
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


@pytest.mark.slow
@pytest.mark.parametrize("task", ["paper", "standard"])
@pytest.mark.parametrize("name", ["bunny", "bracket"])
def test_cameras_frame_the_object(name, task):
    """The object spans ~40-80 % of the frame width (it used to be ~25 %) and stays in frame,
    upright at the origin (paper); anywhere in any orientation the cameras follow it and it
    spans 30-85 % (framed over all rotations, so some orientations are narrower)."""
    e = gymnasium.make(
        "TactilePose-v0", object=name, task=task, render_mode="rgb_array", width=320, height=240
    )
    env = e.unwrapped
    body = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    low, high = (0.4, 0.8) if task == "paper" else (0.3, 0.85)
    for seed in range(3):  # three yaws, or three poses
        _, info = env.reset(seed=seed)
        with_object = env.render().astype(int)
        env.model.body_pos[body] = (0.0, 0.0, 50.0)  # out of sight: the empty scene
        empty = env.render().astype(int)
        env.model.body_pos[body] = info["object_pose"][:3]
        mask = np.abs(with_object - empty).sum(axis=-1) > 30
        cols, rows = np.flatnonzero(mask.any(axis=0)), np.flatnonzero(mask.any(axis=1))
        width = (cols.max() - cols.min() + 1) / mask.shape[1]
        assert low <= width <= high, (seed, width)
        assert cols.min() > 0 and cols.max() < 319 and rows.min() > 0 and rows.max() < 239
    e.close()


def test_ghost_at_the_truth_is_an_opaque_outline_around_it(env):
    """A ghost 0.2 mm / 0.1 deg off the truth is drawn as an outline in its own colour, exactly
    (opaque, not blended), that rings the red object and leaves it red inside."""
    env.reset(seed=0)
    env.set_overlay()
    plain = env.render().astype(int)
    red = (plain[..., 0] > 150) & (plain[..., 0] > plain[..., 1] + 60)
    c, s = np.cos(np.radians(0.1)), np.sin(np.radians(0.1))
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (0.0002, -0.0001, 0.0001)
    T_true = np.eye(4)
    T_true[:3, :3] = env.data.xmat[env._object_body].reshape(3, 3)
    T_true[:3, 3] = env.data.xpos[env._object_body]
    env.set_overlay(estimate=T_true @ T)
    ghost = env.render().astype(int)
    env.set_overlay()
    green = np.all(ghost == GHOST_RGB["estimate"], axis=-1)
    still_red = (ghost[..., 0] > 150) & (ghost[..., 0] > ghost[..., 1] + 60)
    assert red.sum() > 1000 and still_red[red].mean() > 0.8  # the truth shows through
    rows, cols = np.flatnonzero(red.any(axis=1)), np.flatnonzero(red.any(axis=0))
    ring = green[rows.min() - 6 : rows.max() + 7, cols.min() - 6 : cols.max() + 7]
    assert green.sum() > 200 and ring.sum() == green.sum()  # all of it around the object
    # its outermost pixels: on every side of the red silhouette
    g_rows, g_cols = np.flatnonzero(green.any(axis=1)), np.flatnonzero(green.any(axis=0))
    assert g_rows.min() < rows.min() and g_rows.max() > rows.max()
    assert g_cols.min() < cols.min() and g_cols.max() > cols.max()


def test_touch_marks_are_drawn_at_their_points(env):
    """A hit is a cyan ring and a miss a magenta X, each at its point's projection."""
    env.reset(seed=0)
    env.set_overlay()
    plain = env.render()
    hit, miss = np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.06, 0.0])
    env.set_overlay(marks=[(hit, True), (miss, False)])
    frame = env.render()
    env.set_overlay()
    cam = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_CAMERA, "overview")
    xy, ahead = project(
        np.stack([hit, miss]),
        env.data.cam_xpos[cam],
        env.data.cam_xmat[cam].reshape(3, 3),
        float(env.model.cam_fovy[cam]),
        (320, 240),
    )
    assert ahead.all()
    for (x, y), rgb in zip(xy.round().astype(int), (HIT_RGB, MISS_RGB), strict=True):
        assert 10 < x < 310 and 10 < y < 230
        near = np.all(frame[y - 8 : y + 9, x - 8 : x + 9] == rgb, axis=-1)
        assert near.sum() >= 8, (x, y, rgb)
        assert np.all(frame == rgb, axis=-1).sum() == near.sum()  # nowhere else
    assert not np.all(plain == HIT_RGB, axis=-1).any()
    # the projection agrees with MuJoCo's: a contact sphere drawn at ``hit`` is centred there
    env.set_overlay(points=hit[None])
    sphere = np.abs(env.render().astype(int) - plain).sum(axis=-1) > 60
    env.set_overlay()
    rows, cols = np.nonzero(sphere)
    assert sphere.sum() > 10
    np.testing.assert_allclose([cols.mean() + 0.5, rows.mean() + 0.5], xy[0], atol=1.5)


def test_bad_marks_raise(env):
    with pytest.raises(ValueError, match="mark"):
        env.set_overlay(marks=[(np.zeros(2), True)])
    with pytest.raises(ValueError, match="mark"):
        env.set_overlay(marks=[(np.zeros(3), "yes")])
