"""The wheel ships the code and the bundled assets: install it in a fresh venv, use it elsewhere.

The fresh venv reuses the project venv's third-party packages through a ``.pth`` line (so the test
needs no network and no 30 s dependency install), but the project itself comes only from the wheel:
the editable install's import hook lives in a ``.pth`` file of the project venv's site dir, which
Python does not process for directories added by a ``.pth`` line.
"""

import shutil
import subprocess
import sys
import sysconfig
import textwrap
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


#: What the wheel is built from: copied to tmp first, so the build's ``build/`` and
#: ``*.egg-info`` land there and the test writes nothing into the repository.
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "envs", "tiqf", "agents", "assets")


def _copy_sources(dest: Path) -> Path:
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    dest.mkdir(parents=True)
    for name in SOURCES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=skip)
        else:
            shutil.copy2(src, dest / name)
    return dest


def test_wheel_installs_and_env_runs_from_another_directory(tmp_path):
    source = _copy_sources(tmp_path / "source")
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheel_dir),
            str(source),
        ],
        check=True,
    )
    (wheel,) = wheel_dir.glob("tactilepose-*.whl")

    fresh = tmp_path / "fresh"
    venv.create(fresh, with_pip=False)
    fresh_py = fresh / "bin" / "python"
    fresh_site = Path(
        subprocess.run(
            [str(fresh_py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    (fresh_site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(fresh_site),
            str(wheel),
        ],
        check=True,
    )

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    script = textwrap.dedent(
        """
        import gymnasium, numpy as np
        import envs
        assert envs.__file__.startswith(%r), envs.__file__
        env = gymnasium.make("TactilePose-v0")
        obs, info = env.reset(seed=0)
        at = info["object_pose"][:3]  # aimed at the truth
        obs, reward, terminated, truncated, info = env.step(
            np.array([at[0] + 0.3, at[1], at[2], -1.0, 0.0, 0.0]))
        assert obs["contact"] == 1, obs
        print("ok", env.unwrapped.object_mesh.extents.max())
        """
    ) % str(fresh_site)
    out = subprocess.run(
        [str(fresh_py), "-c", script], cwd=elsewhere, check=True, capture_output=True, text=True
    )
    assert out.stdout.startswith("ok")
