"""Two batches into one folder (issue 20, item 1): the second is refused in one line naming the
first, plain or ``--resume``, and the first ends with all its rows; a ``kill -9`` leaves no stale
lock; start/kill/resume cycles with a second run trying its luck end with an uninterrupted run's
rows."""

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _rows import assert_rows_close

from agents.harness.batch import BatchConfig, run_batch
from agents.harness.rollout import RolloutSettings

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = str(ROOT / "scripts" / "rollouts.py")
TINY = ["--touches", "4", "--candidates", "40", "--workers", "1", "--videos", "0"]
TIMING = ("decide_ms", "update_ms")
pytestmark = pytest.mark.slow


def start(args, out):
    cmd = [sys.executable, SCRIPT, *TINY, *args, "--out", str(out)]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def rows(out):
    path = out / "results.csv"
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def wait_for_rows(proc, out, n, timeout=300):
    """Wait until ``out/results.csv`` holds ``n`` rows while ``proc`` still runs."""
    deadline = time.monotonic() + timeout
    while len(rows(out)) < n:
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        assert time.monotonic() < deadline
        time.sleep(0.05)


def assert_refused_naming(proc, first):
    _, err = proc.communicate(timeout=300)
    assert_refused_naming_in(err, proc.returncode, first)


def assert_refused_naming_in(err, returncode, first):
    assert returncode == 2, err[-2000:]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rollouts.py: error: output folder "), err
    assert f"in use by another batch (process {first.pid} on " in lines[0]
    assert "started 20" in lines[0] and "command: rollouts.py --touches 4" in lines[0]


def test_a_second_run_and_a_resume_into_a_folder_in_use_are_refused(tmp_path):
    """The issue's reproducer: kl,random --seed 1, then mi --seed 2 into the same folder (all the
    first run's rows were lost), then a --resume (it exited 0 with rows missing)."""
    out = tmp_path / "out"
    first = start(["--criteria", "kl,random", "--seed", "1", "--runs", "40"], out)
    wait_for_rows(first, out, 1)
    first.send_signal(signal.SIGSTOP)  # on a fast machine it would finish before the resume
    try:
        mi = start(["--criteria", "mi", "--seed", "2", "--runs", "40"], out)
        assert_refused_naming(mi, first)
        resume = start(["--criteria", "kl,random", "--seed", "1", "--runs", "40", "--resume"], out)
        assert_refused_naming(resume, first)
    finally:
        first.send_signal(signal.SIGCONT)
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err[-2000:]
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["criteria"] == ["kl", "random"] and cfg["finished"] is True
    assert len(rows(out)) == 2 * 40 * 4
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_start_kill_resume_cycles_end_with_the_uninterrupted_rows(tmp_path):
    """A smaller soak: each cycle starts --resume, once it has written an episode a second
    --resume (refused while the first runs), then kills the first with -9 (no stale lock, no
    summary) or SIGTERM; a last --resume finishes the batch."""
    out, args = tmp_path / "out", ["--criteria", "kl,random", "--runs", "150"]
    settings = RolloutSettings(touches=4, candidates=40)
    config = BatchConfig(criteria=("kl", "random"), runs=150, videos=0, settings=settings)
    run_batch(config, tmp_path / "reference", report=False)
    refused = 0
    for sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGKILL):
        before = len(rows(out))
        first = start([*args, "--resume"], out)
        wait_for_rows(first, out, before + 4)  # an episode of its own: it holds the lock
        second = start([*args, "--resume"], out)
        _, err2 = second.communicate(timeout=300)
        if first.poll() is None:  # still running when the second checked: refused, naming it
            assert_refused_naming_in(err2, second.returncode, first)
            refused += 1
        first.send_signal(sig)
        _, err = first.communicate(timeout=300)
        assert first.returncode in (-9, 143, 0) and "Traceback" not in err, err[-2000:]
    last = start([*args, "--resume"], out)
    _, err = last.communicate(timeout=600)
    assert last.returncode == 0 and "Traceback" not in err, err[-2000:]
    assert_rows_close(rows(out), rows(tmp_path / "reference"))
    assert not (out / ".tactilepose.lock").exists() and refused >= 1
