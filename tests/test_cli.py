"""scripts/rollouts.py end to end with tiny settings: every output file, the CSV, the pairing."""

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _gl import gl_backend_error
from _rows import assert_rows_close, values_close

from agents.harness.batch import BatchConfig, run_batch
from agents.harness.rollout import CSV_COLUMNS, RolloutSettings

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow

CRITERIA, RUNS, TOUCHES = ("kl", "random"), 2, 6


def test_rollouts_cli_end_to_end(tmp_path):
    no_gl = gl_backend_error()
    videos = 0 if no_gl else 1
    out = tmp_path / "demo"
    cmd = [sys.executable, str(ROOT / "scripts" / "rollouts.py"), "--criteria", ",".join(CRITERIA)]
    cmd += ["--runs", str(RUNS), "--touches", str(TOUCHES), "--candidates", "100"]
    cmd += ["--workers", "1", "--backend", "process", "--videos", str(videos), "--seed", "0"]
    cmd += ["--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "# Rollout summary" in proc.stdout

    for name in ("results.csv", "config.json", "summary.md"):
        assert (out / name).stat().st_size > 0, name
    for name in ("errors_vs_touches.png", "adi_boxplots.png"):
        assert (out / "plots" / name).read_bytes()[:4] == b"\x89PNG", name

    with open(out / "results.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CSV_COLUMNS
        rows = list(reader)
    assert len(rows) == len(CRITERIA) * RUNS * TOUCHES
    keys = [(r["criterion"], int(r["run"]), int(r["touch"])) for r in rows]
    assert keys == [(c, r, t) for c in CRITERIA for r in range(RUNS) for t in range(1, TOUCHES + 1)]

    adi = np.array([float(r["adi_m"]) for r in rows]).reshape(len(CRITERIA) * RUNS, TOUCHES)
    assert np.all(np.isfinite(adi)) and np.all(adi >= 0)
    assert adi[:, -1].mean() < adi[:, 0].mean(), adi  # ADI falls with touches on average

    # paired design: run r has one seed for every criterion, and the random touches coincide
    by = {(r["criterion"], int(r["run"]), int(r["touch"])): r for r in rows}
    for run in range(RUNS):
        assert by[("kl", run, 1)]["seed"] == by[("random", run, 1)]["seed"]
        for t in (1, 2, 3):
            assert values_close(by[("kl", run, t)]["adi_m"], by[("random", run, t)]["adi_m"])
    assert by[("kl", 0, 1)]["seed"] != by[("kl", 1, 1)]["seed"]

    # the spawned worker computed what this process computes for the same batch (floats within
    # _rows' tolerance: another process)
    serial = tmp_path / "serial"
    config = BatchConfig(
        criteria=CRITERIA,
        runs=RUNS,
        videos=0,
        backend="serial",
        settings=RolloutSettings(touches=TOUCHES, candidates=100),
    )
    run_batch(config, serial, report=False)
    with open(serial / "results.csv", newline="") as f:
        again = list(csv.DictReader(f))
    timing = ("decide_ms", "update_ms")
    strip = [{k: v for k, v in r.items() if k not in timing} for r in rows]
    assert_rows_close(strip, [{k: v for k, v in r.items() if k not in timing} for r in again])

    cfg = json.loads((out / "config.json").read_text())
    assert cfg["finished"] is True and cfg["episodes"] == len(CRITERIA) * (RUNS + videos)
    assert cfg["criteria"] == list(CRITERIA) and cfg["backend"] == "process"
    assert cfg["settings"]["touches"] == TOUCHES and cfg["settings"]["candidates"] == 100
    assert cfg["packages"]["mujoco"] and cfg["packages"]["numpy"]
    assert {"revision", "dirty"} <= set(cfg["git"]) and cfg["machine"]["cpu_count"] >= 1
    assert 0.05 < cfg["object_diameter_m"] < 0.5

    summary = (out / "summary.md").read_text()
    assert "| KL |" in summary and "| random |" in summary and "paper's claims" in summary

    if no_gl:
        pytest.skip(f"videos not checked, no GL backend for offscreen rendering: {no_gl}")
    for c in CRITERIA:
        assert (out / "videos" / f"{c}_run0.mp4").stat().st_size > 10_000


def test_rollouts_cli_several_objects_and_the_paper_preset(tmp_path):
    """--object a,b: one batch per object in OUT/<name>/, OUT/summary.md with both answers."""
    out = tmp_path / "objects"
    cmd = [sys.executable, str(ROOT / "scripts" / "rollouts.py"), "--criteria", "random,mi"]
    cmd += ["--runs", "2", "--touches", "4", "--candidates", "60", "--workers", "1"]
    cmd += ["--videos", "0", "--object", "block,bracket", "--preset", "paper", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = (out / "summary.md").read_text()
    assert "## block (2 paired runs x 4 touches; success metric ADD" in summary
    assert "## bracket" in summary
    for name in ("block", "bracket"):
        cfg = json.loads((out / name / "config.json").read_text())
        assert cfg["settings"]["object"] == name and cfg["settings"]["preset"] == "paper"
        assert "Preset of the paper agents: `paper`" in (out / name / "summary.md").read_text()
        assert cfg["agent_kwargs"]["hit_offset"] == 0.0
        assert cfg["task"]["prior_rotation_range_deg"] == 30.0  # the task the agents embed
        assert "task" not in cfg["belief_agent_kwargs"]


def test_rollouts_help_lists_defaults_and_names():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "rollouts.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0
    assert "mi_random" in proc.stdout and "(default: 500)" in proc.stdout
    for default in (
        "(default: process)",
        "(default: None)",
        "(default: False)",
        "(default: bunny)",
    ):
        assert default in proc.stdout, default


SCRIPT = str(ROOT / "scripts" / "rollouts.py")
TINY_ARGS = ["--criteria", "kl,random", "--runs", "2", "--touches", "4", "--candidates", "40"]
TINY_ARGS += ["--workers", "1", "--videos", "0"]


def run_cli(args, cwd, hide_ray=False, timeout=300):
    """scripts/rollouts.py ``args``; ``hide_ray``: as if Ray were not installed."""
    code = "import runpy, sys; sys.argv = sys.argv[1:]; "
    code += "sys.modules['ray'] = None; " * hide_ray
    code += "runpy.run_path(sys.argv[0], run_name='__main__')"
    cmd = [sys.executable, "-c", code, SCRIPT, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd)


def assert_usage_error(proc, *words):
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rollouts.py: error:"), proc.stderr[-2000:]
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--object", "nope"], ["object='nope'", "bundled"]),
        (["--criteria", "kl,entropy"], ["'entropy'"]),
        (["--runs", "many"], ["--runs", "'many'"]),
        (["--runs", "0"], ["runs must be an integer >= 1"]),
        (["--resume", "--overwrite"], ["--overwrite", "--resume"]),
        (["--address", "auto"], ["needs backend 'ray'"]),
    ],
)
def test_user_errors_are_one_line_and_write_nothing(tmp_path, extra, words):
    out = tmp_path / "out"
    assert_usage_error(run_cli([*TINY_ARGS, *extra, "--out", str(out)], tmp_path), *words)
    assert not out.exists()


def test_unwritable_out_and_missing_ray_are_one_line_errors(tmp_path):
    (tmp_path / "file").write_text("")
    proc = run_cli([*TINY_ARGS, "--out", str(tmp_path / "file" / "out")], tmp_path)
    assert_usage_error(proc, "is a file, not a folder")
    out = tmp_path / "out"
    proc = run_cli([*TINY_ARGS, "--backend", "ray", "--out", str(out)], tmp_path, hide_ray=True)
    assert_usage_error(proc, "tactilepose[ray]")
    assert not out.exists()


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(cmd) -> subprocess.Popen:
    """``cmd`` with SIGINT's default action (the docstring of the test below says why)."""
    return subprocess.Popen(
        cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, preexec_fn=_default_sigint
    )


def _wait_for_line(proc: subprocess.Popen, prefix: str) -> str:
    """The first line of ``proc``'s stdout that starts with ``prefix`` (AssertionError if its
    stdout ends first)."""
    for line in proc.stdout:
        if line.startswith(prefix):
            return line
    raise AssertionError(f"no line {prefix!r} on stdout; stderr: {proc.stderr.read()[-2000:]}")


@pytest.mark.parametrize("ready", ["rollouts.py: started", "rollouts.py: running"])
def test_ctrl_c_during_start_up_stops_cleanly(tmp_path, ready):
    """Ctrl-C while the CLI imports and checks (right after its first readiness line, printed
    once it handles Ctrl-C, before the imports) or as the batch starts (its second): exit 130
    with one line, not swallowed (trimesh catches BaseException around its imports: the batch
    then ran to its end, rc 1 in its report)."""
    out = tmp_path / "out"
    proc = _start([sys.executable, SCRIPT, *TINY_ARGS, "--runs", "100", "--out", str(out)])
    _wait_for_line(proc, ready)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("rollouts.py: interrupted "), last
    if "before the first episode" in last:
        assert not out.exists()  # nothing was written


def test_ctrl_c_then_refused_then_resume(tmp_path):
    """Ctrl-C: one line, finished rows and their summary kept; rerun refused; --resume finishes;
    --resume with another configuration refused, nothing changed. 100 runs (200 episodes of
    ~30 ms): the interrupt is sent after the first episode, seconds before the batch could end.
    The child gets SIGINT's default action: a suite started as a shell's background job (``make
    test &``) inherits SIGINT ignored (POSIX), and Python then rightly leaves Ctrl-C ignored too
    (that lost both presses of an earlier version of this test, in a background rehearsal)."""
    out, runs = tmp_path / "out", "100"
    proc = _start([sys.executable, SCRIPT, *TINY_ARGS, "--runs", runs, "--out", str(out)])
    _wait_for_line(proc, "rollouts.py: running 200 episodes")
    csv_path, deadline = out / "results.csv", time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:  # the first episode's rows
        if csv_path.is_file() and len(csv_path.read_text().splitlines()) >= 1 + 4:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the batch ended before the interrupt could be sent"
    proc.send_signal(signal.SIGINT)  # once: the CLI handles Ctrl-C since its first line
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1].startswith("rollouts.py: interrupted after ")
    assert "Traceback" not in err
    assert "Interrupted: " in (out / "summary.md").read_text()
    kept = (out / "results.csv").read_text()

    assert_usage_error(
        run_cli([*TINY_ARGS, "--runs", runs, "--out", str(out)], tmp_path), "not empty", "--resume"
    )
    proc = run_cli(
        [*TINY_ARGS, "--runs", runs, "--seed", "1", "--resume", "--out", str(out)], tmp_path
    )
    assert_usage_error(proc, "configuration differs in run_seeds, seed")
    assert (out / "results.csv").read_text() == kept

    proc = run_cli([*TINY_ARGS, "--runs", runs, "--resume", "--out", str(out)], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with open(out / "results.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 2 * 100 * 4
    assert json.loads((out / "config.json").read_text())["finished"] is True
