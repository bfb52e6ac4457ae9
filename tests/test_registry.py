"""Agents the benchmark has never seen (agents.registry): registered, module:Factory, in batches."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401  (registers TactilePose-v0)
from agents import make_agent, register, registry
from agents.harness.batch import BatchConfig, run_batch
from agents.harness.rollout import RolloutSettings

ROOT = Path(__file__).resolve().parents[1]
TINY = RolloutSettings(touches=3, candidates=40, n_metric_points=200)
SPEC = "_my_agent:CentreAgent"  # tests/ is on sys.path (and so in spawned workers)


@pytest.fixture
def mesh():
    return gymnasium.make("TactilePose-v0").unwrapped.object_mesh


def test_register_and_module_factory_names_build_agents(mesh):
    from _my_agent import CentreAgent

    register("centre", CentreAgent)
    try:
        agent = make_agent("centre", mesh, np.random.default_rng(0), reach=0.25)
        assert isinstance(agent, CentreAgent) and agent.reach == 0.25
        assert agent.task.name == "standard"  # told the task like every agent
        with pytest.raises(ValueError, match="taken"):
            register("centre", CentreAgent)
        with pytest.raises(ValueError, match="registered in this process only"):
            BatchConfig(criteria=("centre",), runs=1, videos=0, settings=TINY)
    finally:
        registry.unregister("centre")
    with pytest.raises(ValueError, match="taken"):
        register("mi", CentreAgent)
    assert isinstance(make_agent(SPEC, mesh, np.random.default_rng(0)), CentreAgent)


def test_bad_names_and_incomplete_agents_are_refused(mesh):
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="agent name must be one of"):
        make_agent("centre", mesh, rng)
    with pytest.raises(ValueError, match="cannot import"):
        make_agent("no_such_module:Agent", mesh, rng)
    with pytest.raises(ValueError, match=r"lacks \['reset', 'observe'\]"):
        make_agent("_my_agent:Incomplete", mesh, rng)
    with pytest.raises(ValueError, match="expected letters"):
        register("bad name", object)


@pytest.mark.slow
def test_a_batch_runs_an_agent_it_has_never_seen(tmp_path):
    """Spawned workers import the module:Factory agent; the table has its row beside prior."""
    config = BatchConfig(criteria=("prior", SPEC), runs=2, videos=0, workers=1, settings=TINY)
    result = run_batch(config, tmp_path)
    assert result.episodes == 4
    with open(tmp_path / "results.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["criterion"] == SPEC]
    assert len(rows) == 2 * TINY.touches
    assert all(r["rot_nees"] == "nan" and r["decide_ms"] == "nan" for r in rows)  # optional
    assert any(r["contact"] == "1" for r in rows)  # it touches (toward the prior's centre)
    assert SPEC in (tmp_path / "summary.md").read_text()


EXAMPLE = ROOT / "docs" / "examples" / "centre_agent.py"


def test_the_readme_shows_the_example_as_it_is():
    assert EXAMPLE.read_text().rstrip("\n") in (ROOT / "README.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["process", "ray"])
def test_the_readme_example_runs_through_the_cli(tmp_path, backend):
    """The README's own agent, named module:Factory, on both backends: its row in summary.md
    beside prior, its rows in results.csv."""
    if backend == "ray":
        pytest.importorskip("ray")
    cmd = [sys.executable, str(ROOT / "scripts" / "rollouts.py")]
    cmd += ["--criteria", "prior,centre_agent:CentreAgent", "--runs", "2", "--touches", "5"]
    cmd += ["--candidates", "40", "--workers", "2", "--videos", "0", "--backend", backend]
    cmd += ["--out", str(tmp_path / "out")]
    env = os.environ | {"PYTHONPATH": str(EXAMPLE.parent)}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| centre_agent:CentreAgent | 2 |" in summary and "| prior (no touch) | 2 |" in summary
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["criterion"] == "centre_agent:CentreAgent"]
    assert len(rows) == 2 * 5 and any(r["contact"] == "1" for r in rows)
