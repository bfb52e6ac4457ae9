"""The scripts' ``--help``: defaults shown, nothing run or written; errors one line, exit 2."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow

HELP = {
    "rollouts.py": "(default: 500)",
    "render_episode.py": "(default: 640)",
    "bench.py": "(default: env,arm,tiqf,agents,table,belief,soak)",
    "_bench_arm.py": "usage: _bench_arm.py",
    "fuzz.py": "(default: 10000)",
    "_bench_env.py": "usage: _bench_env.py",
    "_bench_soak.py": "usage: _bench_soak.py",
}


def _run(tmp_path, *args):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / args[0]), *args[1:]],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )


@pytest.mark.parametrize("script", sorted(HELP))
def test_help_shows_defaults_and_runs_nothing(script, tmp_path):
    watched = [ROOT / "bench_results.json", ROOT / "runs"]
    before = [p.stat().st_mtime_ns if p.exists() else None for p in watched]
    proc = _run(tmp_path, script, "--help")
    assert proc.returncode == 0, proc.stderr
    assert HELP[script] in proc.stdout and proc.stdout.startswith("usage:")
    assert list(tmp_path.iterdir()) == []
    assert [p.stat().st_mtime_ns if p.exists() else None for p in watched] == before


def test_render_episode_bad_width_is_one_line_exit_2(tmp_path):
    proc = _run(tmp_path, "render_episode.py", "--width", "500", "--out", str(tmp_path / "a.mp4"))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "width must be a positive multiple of 16, got 500" in proc.stderr
    assert not (tmp_path / "a.mp4").exists()
