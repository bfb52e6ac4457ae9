"""scripts/rollouts.py end to end with tiny settings: every output file, the CSV, the pairing."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _gl import gl_backend_error

from agents.batch import BatchConfig, run_batch
from agents.rollout import CSV_COLUMNS, RolloutSettings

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
            assert by[("kl", run, t)]["adi_m"] == by[("random", run, t)]["adi_m"]
    assert by[("kl", 0, 1)]["seed"] != by[("kl", 1, 1)]["seed"]

    # the spawned worker computed exactly what this process computes for the same batch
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
    assert strip == [{k: v for k, v in r.items() if k not in timing} for r in again]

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
    assert "## block (2 paired runs x 4 touches)" in summary and "## bracket" in summary
    for name in ("block", "bracket"):
        cfg = json.loads((out / name / "config.json").read_text())
        assert cfg["settings"]["object"] == name and cfg["settings"]["preset"] == "paper"
        assert "Preset of the paper agents: `paper`" in (out / name / "summary.md").read_text()
        assert cfg["agent_kwargs"]["hit_offset"] == 0.0
        assert cfg["belief_agent_kwargs"]["rotation_range_deg"] == 30.0


def test_rollouts_help_lists_defaults_and_names():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "rollouts.py"), "--help"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0
    assert "mi_random" in proc.stdout and "(default: 500)" in proc.stdout
