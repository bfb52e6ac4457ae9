"""Benchmark of the closed loop: decision time of every agent and wall time of the paper's table.

``decision(...)`` plays a real 30-touch episode on ``TactilePose-v0`` with each agent, then times
``act()`` with 1000 candidates (sampling, embree ray casting, TIQF lookahead, scoring) on that
30-contact belief. ``paper_table(...)`` runs ``agents.harness.batch.run_batch`` with the paper's
settings (5 criteria x 6 runs x 30 touches, 500 candidates, no video) on 2 worker processes.
"""

from __future__ import annotations

import os
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402,F401  (registers TactilePose-v0)
from agents import AGENT_NAMES, make_agent  # noqa: E402
from agents.harness.batch import BatchConfig, run_batch  # noqa: E402
from agents.harness.claims import PAPER_CRITERIA  # noqa: E402
from agents.harness.rollout import RolloutSettings  # noqa: E402

BENCH_TASK = "paper"  # the task of the committed figures (bench_results.json): comparable runs


def decision(candidates: int = 1000, touches: int = 30, repeats: int = 30, seed: int = 0) -> dict:
    """Median/p90 ``act()`` wall time (ms) with ``candidates`` rays after ``touches`` touches."""
    env = gymnasium.make("TactilePose-v0", task=BENCH_TASK)
    out = {}
    for name in AGENT_NAMES:
        if name == "prior":  # decides nothing
            continue
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        agent = make_agent(name, env.unwrapped.object_mesh, rng, task=info["task"])
        agent.reset(obs, info)
        for _ in range(touches):
            obs, *_ = env.step(agent.act())
            agent.observe(obs)
        agent.n_candidates = candidates
        times = []
        for _ in range(repeats):
            agent.act()
            times.append(agent.last_decide_ms)
        out[name] = {
            "median_ms": float(np.median(times)),
            "p90_ms": float(np.percentile(times, 90)),
            "contacts": len(agent.points),
        }
    env.close()
    return {"candidates": candidates, "after_touches": touches, "agents": out}


def paper_table(workers: int = 2, seed: int = 0) -> dict:
    """Wall time (s) of 5 criteria x 6 runs x 30 touches with ``workers`` processes, no video."""
    config = BatchConfig(
        criteria=PAPER_CRITERIA,
        runs=6,
        seed=seed,
        workers=workers,
        backend="process",
        videos=0,
        settings=RolloutSettings(task=BENCH_TASK, touches=30, candidates=500),
    )
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = run_batch(config, out)
        wall = time.perf_counter() - start
    return {
        "criteria": list(PAPER_CRITERIA),
        "runs": 6,
        "touches": 30,
        "candidates": 500,
        "workers": workers,
        "episodes": result.episodes,
        "wall_s": wall,
    }
