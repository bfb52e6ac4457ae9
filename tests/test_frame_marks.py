"""2-D frame drawing (envs.frame_marks): outlines from depth, projection, touch marks, labels."""

import numpy as np

from envs import frame_marks


def test_linear_depth_inverts_the_perspective_buffer():
    near, far = 0.01, 10.0
    z = np.array([[0.02, 0.5, 3.0]])
    buffer = (1.0 - near / z) / (1.0 - near / far)  # d = (1 - n/z) / (1 - n/f)
    buffer = np.concatenate([buffer, [[1.0, 1.0, 1.0]]])
    out = frame_marks.linear_depth(buffer, near, far)
    np.testing.assert_allclose(out[0], z[0], rtol=1e-9)
    assert np.all(np.isinf(out[1]))


def test_outline_rings_the_silhouette_and_marks_creases():
    depth = np.full((40, 40), np.inf)
    depth[10:30, 10:30] = 1.0  # a square at 1 m
    depth[15:20, 15:20] = 0.9  # a step of 10 %: a crease
    edge = frame_marks.outline(depth, 2)
    ring = edge & np.isinf(depth)
    assert ring[8:32, 8:32].sum() == ring.sum()  # within 2 px of the square
    assert ring[8:10, 12:28].all() and ring[30:32, 12:28].all()  # 2 px wide on each side
    assert ring[12:28, 8:10].all() and ring[12:28, 30:32].all()
    assert edge[15:20, 15:20].any() and not edge[22:28, 22:28].any()  # the crease, no more


def test_project_puts_the_camera_axis_at_the_frame_centre():
    cam_mat = np.eye(3)  # looks along world -z, y up
    points = np.array([[0.0, 0.0, -1.0], [0.1, 0.0, -1.0], [0.0, 0.0, 1.0]])
    xy, ahead = frame_marks.project(points, np.zeros(3), cam_mat, 90.0, (200, 100))
    np.testing.assert_allclose(xy[0], [100.0, 50.0])
    np.testing.assert_allclose(xy[1], [105.0, 50.0])  # f = 50 px at 90 deg over 100 rows
    assert ahead.tolist() == [True, True, False]


def test_marks_and_labels_paint_their_window_only():
    frame = np.full((60, 80, 3), 128, np.uint8)
    xy = np.array([30.0, 30.0])
    rows, cols = frame_marks.window(frame.shape[:2], xy, 10)
    ring = frame_marks.ring_mark(rows, cols, xy, 8.0)
    cross = frame_marks.cross_mark(rows, cols, xy, 8.0)
    assert ring.shape == cross.shape == (rows.stop - rows.start, cols.stop - cols.start)
    assert ring.sum() > 50 and not ring[10, 10]  # hollow centre
    assert cross[10, 10] and cross.sum() > 30
    frame_marks.paint(frame[rows, cols], ring, (0, 230, 255), edge=1)
    assert np.all(frame[:, 45:] == 128) and (frame == (0, 230, 255)).all(axis=-1).sum() > 50
    frame_marks.label(frame, np.array([50.0, 5.0]), "7", 12)
    assert frame[5:20, 50:62].max() > 200  # white text (anti-aliased)
    empty = frame_marks.window(frame.shape[:2], np.array([500.0, 500.0]), 5)
    assert frame[empty].size == 0
    frame_marks.label(frame, np.array([500.0, 500.0]), "8", 12)  # off the frame: nothing
