"""Whether MuJoCo can render offscreen here: rendering tests skip only without a GL backend.

Where rendering must be tested (CI: ``.ci/run`` sets ``TACTILEPOSE_REQUIRE_GL=1``), a missing
backend fails those tests instead of skipping them, so a broken EGL setup cannot pass unseen.
"""

import functools
import os
import subprocess
import sys

import pytest


@functools.cache
def gl_backend_error(timeout_s: float = 60.0) -> str | None:
    """None if MuJoCo can create an offscreen context (tried in a subprocess), else why not."""
    code = (
        "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); "
        "r = mujoco.Renderer(m, 16, 16); r.render(); r.close()"
    )
    try:
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout_s
        )
    except subprocess.TimeoutExpired:
        return f"creating a MuJoCo renderer took more than {timeout_s} s"
    if out.returncode:
        last = (out.stderr.strip().splitlines() or ["no message"])[-1]
        return f"no OpenGL backend for MuJoCo (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {last}"
    return None


REQUIRE_GL_VAR = "TACTILEPOSE_REQUIRE_GL"
"""Set to 1 to make the rendering tests fail, not skip, without a GL backend."""


def require_gl() -> None:
    """Skip the calling test, saying why, if MuJoCo cannot render offscreen here; fail instead
    when ``TACTILEPOSE_REQUIRE_GL=1``."""
    reason = gl_backend_error()
    if reason is None:
        return
    if os.environ.get(REQUIRE_GL_VAR) == "1":
        pytest.fail(f"{REQUIRE_GL_VAR}=1 but {reason}")
    pytest.skip(f"rendering not tested: {reason}")
