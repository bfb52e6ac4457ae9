"""An offscreen MuJoCo renderer whose GL context is created by ``envs._gl`` at construction.

The same calls as ``mujoco.Renderer`` (``mjv_updateScene``, ``mjr_render``, ``mjr_readPixels``,
flipped to image rows), but the GL backend is the one ``MUJOCO_GL`` names when the first frame is
asked for (``envs._gl.gl_context``), not the one MuJoCo picked when it was imported: the frames
do not depend on import order, and nothing is patched.
"""

from __future__ import annotations

import numpy as np

from envs._gl import gl_context
from envs._mujoco import mujoco

_NOT_IN_DEPTH = tuple(
    int(f) for f in (mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_SHADOW)
)
"""Render flags :meth:`OffscreenRenderer.render_depth` turns off: the skybox is drawn behind
everything and shadows only shade colours, so the depth buffer is the same without them."""


class OffscreenRenderer:
    """Renders a model's scene offscreen to uint8 (height, width, 3) frames.

    Args:
        model: the compiled model; its offscreen buffer must hold ``width`` x ``height``.
        width, height: frame size (pixels).
        max_geom: room of the scene for geoms (the model's and any added after
            :meth:`update_scene`).
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, max_geom: int) -> None:
        buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
        if width > buffer[0] or height > buffer[1]:
            raise ValueError(
                f"frame {width}x{height} exceeds the model's offscreen buffer "
                f"{buffer[0]}x{buffer[1]} pixels"
            )
        self.model, self.width, self.height = model, int(width), int(height)
        self.scene = mujoco.MjvScene(model=model, maxgeom=max_geom)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._context = gl_context(self.width, self.height)  # the GL backend is chosen here
        self._context.make_current()
        font = mujoco.mjtFontScale.mjFONTSCALE_150.value
        self._mjr: mujoco.MjrContext | None = mujoco.MjrContext(model, font)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)

    def update_scene(
        self, data: mujoco.MjData, camera: str, groups: tuple[int, ...] | None = None
    ) -> None:
        """Fill :attr:`scene` with ``data``'s geoms seen from the model's camera ``camera``;
        ``groups``: the geom groups shown (None: MuJoCo's default, groups 0, 1 and 2)."""
        camera_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera_id < 0:
            raise ValueError(f"camera {camera!r} does not exist in the model")
        self._camera.fixedcamid = camera_id
        option = self._option
        if groups is not None:
            option = mujoco.MjvOption()
            option.geomgroup[:] = [int(g in groups) for g in range(len(option.geomgroup))]
        catmask = mujoco.mjtCatBit.mjCAT_ALL.value
        mujoco.mjv_updateScene(self.model, data, option, None, self._camera, catmask, self.scene)

    def render(self) -> np.ndarray:
        """(height, width, 3) uint8 frame of :attr:`scene`, first row at the top."""
        pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._draw(pixels, None)
        return np.ascontiguousarray(pixels[::-1])  # OpenGL's rows start at the bottom

    def render_depth(self, rows: slice | None = None, cols: slice | None = None) -> np.ndarray:
        """Depth buffer of :attr:`scene` in [0, 1] (1: nothing drawn; non-linear, see
        ``envs.frame_marks.linear_depth``), float32, first row at the top: the whole frame
        (height, width), or the window ``rows`` x ``cols`` of it (slices of image rows and
        columns, steps of 1), which reads fewer pixels."""
        rows = slice(0, self.height) if rows is None else rows
        cols = slice(0, self.width) if cols is None else cols
        depth = np.empty((rows.stop - rows.start, cols.stop - cols.start), dtype=np.float32)
        if depth.size:
            gl_rows = self.height - rows.stop  # OpenGL's rows start at the bottom
            rect = mujoco.MjrRect(cols.start, gl_rows, depth.shape[1], depth.shape[0])
            saved = self.scene.flags.copy()
            for flag in _NOT_IN_DEPTH:  # nothing of these reaches the depth buffer
                self.scene.flags[flag] = 0
            try:
                self._draw(None, depth, rect)
            finally:
                self.scene.flags[:] = saved
        return np.ascontiguousarray(depth[::-1])

    def _draw(self, pixels: np.ndarray | None, depth: np.ndarray | None, rect=None) -> None:
        """Renders the whole frame and reads ``rect`` (default: all of it) into the buffers."""
        if self._mjr is None:
            raise RuntimeError("render() after close()")
        self._context.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._mjr)
        mujoco.mjr_readPixels(pixels, depth, self._rect if rect is None else rect, self._mjr)

    def close(self) -> None:
        """Free the MuJoCo render context and the GL context (idempotent)."""
        if self._mjr is not None:
            with self._context.as_current():
                self._mjr.free()
            self._mjr = None
            self._context.free()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110  (interpreter shutdown: the GL library may be gone)
            pass
