"""Offscreen rendering of the scene with the paper's Fig. 1 overlays.

:class:`SceneRenderer` creates its :class:`envs.offscreen.OffscreenRenderer` (an OpenGL context of
the backend ``MUJOCO_GL`` names then, EGL when unset: ``envs._gl``) lazily on the first
:meth:`SceneRenderer.render`, so envs that never render never touch OpenGL.
Overlays: the estimate (green) and initial (blue) ghosts are the mocap bodies ``ghost_estimate`` /
``ghost_initial`` of the scene, in geom groups that the scene's render hides
(``envs.scene.GHOST_GROUPS``); each shown ghost is rendered alone to a depth buffer, and its
outline (the ring around its silhouette and its depth creases, ``envs.frame_marks``) is painted
opaque over the frame, so the two ghosts and the true object never blend. Rays (orange segments)
and contact points (black spheres) are extra geoms appended to the ``mjvScene`` after
``update_scene``; touch marks (a cyan ring at a hit's contact, a magenta X where a miss ended,
each labelled with its touch number) are painted last, at the points' projections.
"""

from __future__ import annotations

import numpy as np

from envs import frame_marks
from envs._mujoco import mujoco
from envs.offscreen import OffscreenRenderer
from envs.ray_geometry import ball_interval
from envs.scene import CAMERAS, ESTIMATE_RGBA, GHOST_GROUPS, GHOSTS, INITIAL_RGBA

RAY_RGBA = np.array([1.0, 0.55, 0.0, 1.0], dtype=np.float32)
POINT_RGBA = np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32)
# Overlay sizes are fractions of the frame height at the object's distance (cameras zoom to fit
# the object, so fixed sizes in metres would swamp a small one): ~1.5 and ~5 px at 480 rows.
RAY_WIDTH = 0.0033  # radius of the capsule drawn for a ray
POINT_RADIUS = 0.011  # radius of a contact point's sphere
RAY_LENGTH = 0.3  # m, drawn length of a ray that misses the probe's search region
#: Opaque outline colour (RGB 0-255) of each ghost.
GHOST_RGB = {
    "estimate": tuple(round(255 * c) for c in ESTIMATE_RGBA[:3]),
    "initial": tuple(round(255 * c) for c in INITIAL_RGBA[:3]),
}
HIT_RGB = (0, 230, 255)  # cyan ring at a hit's contact point
MISS_RGB = (255, 0, 255)  # magenta X where a miss's approach ended
# 2-D sizes, in pixels per 480 frame rows: the outline width, a mark's radius, the label font.
OUTLINE_PX, MARK_PX, LABEL_PX = 3, 9, 15


def _as_transform(name: str, value) -> np.ndarray | None:
    """Validate an optional 4x4 homogeneous transform."""
    if value is None:
        return None
    T = np.asarray(value, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{name} must be None or a finite 4x4 T_world_object, got {value!r}")
    return T


def _as_rays(rays) -> np.ndarray:
    """(R, 2, 3) array of (origin, unit direction) from (origin, direction) pairs or (6,) arrays."""
    out = []
    for ray in rays:
        r = np.asarray(np.concatenate([np.ravel(part) for part in ray]), dtype=float)
        norm = np.linalg.norm(r[3:]) if r.shape == (6,) else 0.0
        if r.shape != (6,) or not np.all(np.isfinite(r)) or norm == 0.0:
            raise ValueError(
                f"each ray must be a finite (origin (3,), nonzero direction (3,)), got {ray!r}"
            )
        out.append([r[:3], r[3:] / norm])
    return np.asarray(out, dtype=float).reshape(-1, 2, 3)


def _as_points(points) -> np.ndarray:
    """(N, 3) array of finite world points."""
    p = np.asarray(points, dtype=float)
    if p.size == 0:
        return np.zeros((0, 3))
    if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
        raise ValueError(f"points must be a finite (N, 3) array, got shape {p.shape}")
    return p


def _as_marks(marks) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) finite world points and (M,) bool hits from (point (3,), hit) pairs."""
    points, hits = [], []
    for mark in marks:
        point, hit = mark
        p = np.asarray(point, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or not isinstance(hit, bool | np.bool_):
            raise ValueError(f"each mark must be (finite point (3,), hit bool), got {mark!r}")
        points.append(p)
        hits.append(bool(hit))
    return np.asarray(points, dtype=float).reshape(-1, 3), np.asarray(hits, dtype=bool)


class SceneRenderer:
    """Renders ``model`` / ``data`` offscreen to uint8 (height, width, 3) frames.

    Args:
        model: the compiled scene (``envs.scene``); its ghost geoms' alpha is set here.
        width, height: frame size (pixels); must fit the model's offscreen buffer.
        camera: name of the default camera (one of ``envs.scene.CAMERAS``).
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera: str = "overview"):
        if camera not in CAMERAS:
            raise ValueError(f"camera={camera!r}: expected one of {CAMERAS}")
        self.model, self.width, self.height, self.camera = model, int(width), int(height), camera
        self.size = (self.width, self.height)
        self._renderer: OffscreenRenderer | None = None
        ids = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"ghost_{n}") for n in GHOSTS}
        self._ghost_mocap = {n: int(model.body_mocapid[i]) for n, i in ids.items()}
        self._ghost_geom = {
            n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"ghost_{n}_visual")
            for n in GHOSTS
        }
        #: (centre (3,), radius) of the probe's search region (m, around the prior, never the
        #: truth): rays are drawn up to its far side; the env sets it at reset.
        self.search_region = (np.zeros(3), 0.0)
        #: (3,) world point (m) whose depth sizes the overlays: the object's position (the
        #: cameras look at it); the env sets it at reset.
        self.focus = np.zeros(3)
        self.set_overlay()

    def set_overlay(self, estimate=None, initial=None, rays=(), points=(), marks=()) -> None:
        """What later renders draw; see ``TactilePoseEnv.set_overlay``."""
        ghosts = {
            "estimate": _as_transform("estimate", estimate),
            "initial": _as_transform("initial", initial),
        }
        self._rays, self._points = _as_rays(rays), _as_points(points)
        self._marks = _as_marks(marks)
        self._ghosts = ghosts
        self._outlines: dict = {}  # ghost name -> (pose and camera key, (rows, cols, mask))

    @property
    def overlay(self) -> dict:
        """The current overlay as ``set_overlay`` keyword arguments (copies)."""
        return {
            **{k: None if T is None else T.copy() for k, T in self._ghosts.items()},
            "rays": self._rays.copy(),
            "points": self._points.copy(),
            "marks": [(p.copy(), bool(h)) for p, h in zip(*self._marks, strict=True)],
        }

    def render(self, data: mujoco.MjData, camera: str | None = None) -> np.ndarray:
        """Frame (height, width, 3) uint8 of the current state from ``camera`` (default camera)."""
        camera = self.camera if camera is None else camera
        if camera not in CAMERAS:
            raise ValueError(f"camera={camera!r}: expected one of {CAMERAS}")
        if self._renderer is None:
            max_geom = self.model.ngeom + 2000
            self._renderer = OffscreenRenderer(self.model, self.width, self.height, max_geom)
        for name, T in self._ghosts.items():
            if T is not None:
                mocap = self._ghost_mocap[name]
                data.mocap_pos[mocap] = T[:3, 3]
                mujoco.mju_mat2Quat(data.mocap_quat[mocap], np.ascontiguousarray(T[:3, :3]).ravel())
        # Positions of the current qpos / mocap poses; the next mj_step recomputes all of it.
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)
        self._renderer.update_scene(data, camera)
        self._add_overlay_geoms(self._renderer.scene, self._frame_height_at_focus(data, camera))
        frame = self._renderer.render()
        scale = self.height / 480.0
        for name in ("initial", "estimate"):  # the estimate's outline on top
            if self._ghosts[name] is not None:
                rows, cols, edge = self._outline(data, camera, name, scale)
                frame[rows, cols][edge] = GHOST_RGB[name]
        if len(self._marks[0]):
            self._paint_marks(frame, data, camera, scale)
        return frame

    def _outline(
        self, data: mujoco.MjData, camera: str, name: str, scale: float
    ) -> tuple[slice, slice, np.ndarray]:
        """Rows, columns and mask of the outline of ghost ``name``; kept while the ghost's pose
        and the camera's stay (the frames during a touch: only the probe moves)."""
        cam = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        key = (camera, self._ghosts[name].tobytes(), data.cam_xpos[cam].tobytes())
        key += (data.cam_xmat[cam].tobytes(),)
        cached = self._outlines.get(name)
        if cached is not None and cached[0] == key:
            return cached[1]
        width = max(1, round(OUTLINE_PX * scale))
        rows, cols = self._ghost_window(data, camera, name, width + 2)
        depth = self._ghost_depth(data, camera, name, rows, cols)
        self._outlines[name] = (key, (rows, cols, frame_marks.outline(depth, width)))
        return self._outlines[name][1]

    def _ghost_window(
        self, data: mujoco.MjData, camera: str, name: str, pad: int
    ) -> tuple[slice, slice]:
        """Rows and columns of the frame that hold ghost ``name``: the box about its bounding
        sphere's projection, ``pad`` pixels wider (the whole frame if the sphere reaches the
        camera)."""
        cam = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        geom = self._ghost_geom[name]
        centre, r = data.geom_xpos[geom], float(self.model.geom_rbound[geom])
        cam_mat = data.cam_xmat[cam].reshape(3, 3)
        fovy = float(self.model.cam_fovy[cam])
        xy, _ = frame_marks.project(centre, data.cam_xpos[cam], cam_mat, fovy, self.size)
        ahead = float((data.cam_xpos[cam] - centre) @ cam_mat[:, 2])  # depth of the centre
        if ahead - r < 1e-3:
            return slice(0, self.height), slice(0, self.width)
        f = 0.5 * self.height / np.tan(np.radians(fovy) / 2.0)  # focal length (pixels)
        half = f * r / (ahead - r) + pad  # >= the sphere's projected radius
        return frame_marks.window((self.height, self.width), xy[0], half)

    def _ghost_depth(
        self, data: mujoco.MjData, camera: str, name: str, rows: slice, cols: slice
    ) -> np.ndarray:
        """Eye-space depth (m) of ghost ``name`` alone in the window ``rows`` x ``cols`` of the
        frame (inf: not covered)."""
        self._renderer.update_scene(data, camera, groups=(GHOST_GROUPS[name],))
        buffer = self._renderer.render_depth(rows, cols)
        extent = float(self.model.stat.extent)  # MuJoCo's clip planes are fractions of it
        near, far = self.model.vis.map.znear * extent, self.model.vis.map.zfar * extent
        return frame_marks.linear_depth(buffer, near, far)

    def _paint_marks(self, frame: np.ndarray, data: mujoco.MjData, camera: str, scale: float):
        """Each touch mark at its point's projection, labelled with its touch number (1, 2, ...)."""
        cam = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        points, hits = self._marks
        xy, ahead = frame_marks.project(
            points,
            data.cam_xpos[cam],
            data.cam_xmat[cam].reshape(3, 3),
            float(self.model.cam_fovy[cam]),
            self.size,
        )
        radius, edge = max(3.0, MARK_PX * scale), max(1, round(scale))
        for touch, (p, hit, front) in enumerate(zip(xy, hits, ahead, strict=True), start=1):
            if not front:
                continue
            rows, cols = frame_marks.window(frame.shape[:2], p, radius + edge)
            draw = frame_marks.ring_mark if hit else frame_marks.cross_mark
            mask = draw(rows, cols, p, radius)
            frame_marks.paint(frame[rows, cols], mask, HIT_RGB if hit else MISS_RGB, edge)
            size = max(9, round(LABEL_PX * scale))
            frame_marks.label(frame, p + (radius, -radius - 0.6 * size), str(touch), size)

    def _frame_height_at_focus(self, data: mujoco.MjData, camera: str) -> float:
        """Height (m) that the frame of ``camera`` spans at the depth of :attr:`focus`."""
        cam = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        forward = -data.cam_xmat[cam].reshape(3, 3)[:, 2]  # a camera looks along its local -z
        depth = max(float((self.focus - data.cam_xpos[cam]) @ forward), 1e-3)
        return 2.0 * depth * np.tan(np.radians(self.model.cam_fovy[cam]) / 2.0)

    def _add_overlay_geoms(self, scene: mujoco.MjvScene, frame_height: float) -> None:
        eye, size = np.eye(3).ravel(), np.zeros(3)
        needed = len(self._rays) + len(self._points)
        if scene.ngeom + needed > scene.maxgeom:
            raise ValueError(
                f"overlay of {len(self._rays)} rays + {len(self._points)} points exceeds the "
                f"scene's {scene.maxgeom - scene.ngeom} free geoms"
            )
        center, radius = self.search_region
        for origin, direction in self._rays:
            # Up to where the ray leaves the search region; RAY_LENGTH if it misses the region.
            inside = ball_interval(origin, direction, center, radius)
            length = inside[1] if inside is not None else RAY_LENGTH
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, size, origin, eye, RAY_RGBA)
            mujoco.mjv_connector(
                geom,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                RAY_WIDTH * frame_height,
                origin,
                origin + length * direction,
            )
            scene.ngeom += 1
        point_size = np.array([POINT_RADIUS * frame_height, 0.0, 0.0])
        for p in self._points:
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, point_size, p, eye, POINT_RGBA)
            scene.ngeom += 1

    def close(self) -> None:
        """Free the OpenGL context (rendering again recreates it)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
