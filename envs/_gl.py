"""OpenGL on demand: importing MuJoCo and dm_control through ``envs`` loads no GL library.

With ``MUJOCO_GL=egl``, ``import mujoco`` loads libEGL (its GL-context module imports PyOpenGL's
EGL bindings at import time) and ``import dm_control.mjcf`` creates an EGL display, which loads
Mesa's driver and its libLLVM, although nothing may ever be rendered. Mesa's libLLVM clashes
with the one triton (torch) loads: a process that later imports triton can crash.

:func:`import_without_gl` therefore imports both with ``MUJOCO_GL=disable`` for the duration of
the import (only those not imported yet) and then restores the variable. MuJoCo's renderer
still works: the context class MuJoCo's ``Renderer`` uses becomes :class:`DeferredGLContext`,
which imports the backend ``MUJOCO_GL`` names (``egl``, ``osmesa``, ``glfw``, as MuJoCo would)
when the first context is created, i.e. at the first ``render()``. dm_control's own renderer
(``dm_control.mujoco.Physics.render``) stays disabled in such a process; this package only uses
``dm_control.mjcf`` to compose models.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys

_OFF = ("disable", "disabled", "off", "false", "0")


def backend_class() -> type:
    """The GL context class of the backend ``MUJOCO_GL`` names now (imports it)."""
    gl = os.environ.get("MUJOCO_GL", "").lower().strip()
    if gl in _OFF:
        raise RuntimeError(f"MUJOCO_GL={gl!r}: rendering is disabled in this process")
    if gl in ("egl", "osmesa"):
        module = f"mujoco.{gl}"
    elif sys.platform == "darwin" and gl != "glfw":
        module = "mujoco.cgl"
    else:
        module = "mujoco.glfw"
    return importlib.import_module(module).GLContext


class DeferredGLContext:
    """MuJoCo's ``GLContext`` interface; the backend is imported when one is created."""

    def __init__(self, max_width: int, max_height: int):
        self._context = backend_class()(max_width, max_height)

    def make_current(self) -> None:
        self._context.make_current()

    def as_current(self):
        return self._context.as_current()

    def free(self) -> None:
        if self._context is not None:
            self._context.free()
            self._context = None


@contextlib.contextmanager
def _gl_disabled():
    saved = os.environ.get("MUJOCO_GL")
    os.environ["MUJOCO_GL"] = "disable"
    try:
        yield
    finally:
        if saved is None:
            del os.environ["MUJOCO_GL"]
        else:
            os.environ["MUJOCO_GL"] = saved


def import_without_gl() -> None:
    """Import ``mujoco`` and ``dm_control.mjcf`` without loading GL (see the module docstring)."""
    if "mujoco" not in sys.modules:
        with _gl_disabled():
            import mujoco
        # MuJoCo's Renderer reads GLContext from its GL-context module (moved in MuJoCo 3.4).
        for name in ("mujoco.rendering.classic.gl_context", "mujoco.gl_context"):
            module = sys.modules.get(name)
            if module is not None and getattr(module, "GLContext", None) is None:
                module.GLContext = DeferredGLContext
        if getattr(mujoco, "GLContext", None) is None:
            mujoco.GLContext = DeferredGLContext
    if "dm_control.mjcf" not in sys.modules:
        with _gl_disabled():
            import dm_control.mjcf  # noqa: F401
