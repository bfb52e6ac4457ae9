"""No GL library is loaded unless rendering is asked for (Mesa's libLLVM clashes with triton's)."""

import os
import subprocess
import sys
import textwrap

import pytest
from _gl import require_gl

pytestmark = pytest.mark.slow

GL_LIBS = ("libEGL", "libGL", "libLLVM", "libOSMesa")

CODE = textwrap.dedent(
    """
    import os, sys, gymnasium, envs

    def gl_libs():
        names = {os.path.basename(line.split()[-1]) for line in open("/proc/self/maps")}
        return sorted(n for n in names if n.startswith(GL_LIBS))

    env = gymnasium.make("TactilePose-v0")
    env.reset(seed=0)
    env.step([0.3, 0.01, 0.02, -1.0, 0.0, 0.0])
    env.step(env.action_space.sample())
    print("headless", gl_libs())
    if sys.argv[1] == "render":
        env = gymnasium.make("TactilePose-v0", render_mode="rgb_array", width=64, height=48)
        env.reset(seed=0)
        print("rendered", env.render().shape, gl_libs())
    """
).replace("GL_LIBS", repr(GL_LIBS))


def run(stage):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    out = subprocess.run(
        [sys.executable, "-c", CODE, stage], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.splitlines()


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs Linux /proc")
def test_make_reset_step_load_no_gl_library():
    """A fresh process: make + reset + step with render_mode=None map no GL library."""
    assert run("headless") == ["headless []"]


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs Linux /proc")
def test_first_render_loads_gl():
    require_gl()
    headless, rendered = run("render")
    assert headless == "headless []"
    assert (
        rendered.startswith("rendered (48, 64, 3)") and "libEGL" in rendered or "libGL" in rendered
    )
