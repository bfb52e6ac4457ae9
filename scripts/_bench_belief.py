"""Benchmark of the belief agents: how `mi`'s cost grows, and how calibrated each agent's belief is.

``mi_scaling(...)`` plays a real 15-touch episode with ``mi`` on the bunny, then times ``act()``
for several candidate counts C and planning-hypothesis counts n_plan, and the belief update for
several hypothesis counts K (one ``observe`` of a fresh contact, resampling and MH moves included).
``calibration(...)`` runs a paired batch (30 runs x 20 touches by default) and reports, per agent,
the median and mean rotation NEES (``rot_nees`` of results.csv) at touches 10, 15 and 20: 3 is
consistent, more is overconfident.
"""

from __future__ import annotations

import copy
import csv
import os
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402,F401  (registers TactilePose-v0)
from agents import make_agent  # noqa: E402
from agents.batch import BatchConfig, run_batch  # noqa: E402
from agents.rollout import RolloutSettings  # noqa: E402


def _played_agent(env, touches: int, seed: int, **kwargs):
    agent = make_agent("mi", env.unwrapped.object_mesh, np.random.default_rng(seed), **kwargs)
    obs, _ = env.reset(seed=seed)
    agent.reset(obs)
    for _ in range(touches):
        obs, *_ = env.step(agent.act())
        agent.observe(obs)
    return agent, obs


def mi_scaling(touches: int = 15, repeats: int = 15, seed: int = 0) -> dict:
    """Median ``act()`` ms over C x n_plan and ``observe()`` ms over K (module docstring)."""
    env = gymnasium.make("TactilePose-v0")
    agent, _ = _played_agent(env, touches, seed)
    decide = {}
    for n_plan in (16, 32, 64, 128):
        for c in (125, 250, 500, 1000):
            agent.n_plan, agent.n_candidates = n_plan, c
            times = []
            for _ in range(repeats):  # act() leaves the belief as it is
                agent.act()
                times.append(agent.last_decide_ms)
            decide[f"n_plan={n_plan},C={c}"] = float(np.median(times))
    update = {}
    for k in (200, 500, 1000):
        played, obs = _played_agent(env, touches, seed, n_hypotheses=k)
        times = []
        for _ in range(max(3, repeats // 3)):
            trial = copy.deepcopy(played)
            trial.act()
            trial.observe(obs)  # the last touch's observation again: a fresh contact to weigh
            times.append(trial.last_update_ms)
        update[f"K={k}"] = float(np.median(times))
    env.close()
    return {"after_touches": touches, "decide_median_ms": decide, "update_median_ms": update}


def calibration(runs: int = 30, touches: int = 20, workers: int = 2, seed: int = 0) -> dict:
    """Rotation NEES at touches 10/15/20 per agent over ``runs`` paired episodes (bunny)."""
    criteria = ("mi", "mi_random", "kl", "random")
    config = BatchConfig(
        criteria=criteria, runs=runs, seed=seed, workers=workers, backend="process", videos=0,
        settings=RolloutSettings(touches=touches, candidates=500),
    )  # fmt: skip
    with tempfile.TemporaryDirectory() as out:
        result = run_batch(config, out, report=False)
        with open(result.csv_path, newline="") as f:
            rows = list(csv.DictReader(f))
    table = {}
    for c in criteria:
        table[c] = {}
        for t in (10, 15, 20):
            nees = np.array([float(r["rot_nees"]) for r in rows if r["criterion"] == c
                             and int(r["touch"]) == t])  # fmt: skip
            table[c][f"touch_{t}"] = {
                "median": float(np.nanmedian(nees)),
                "mean": float(np.nanmean(nees)),
                "share_below_7.8": float(np.mean(nees < 7.815)),  # chi²(3) 95 % quantile
            }
    return {"runs": runs, "touches": touches, "consistent_mean": 3.0, "agents": table}


def run() -> dict:
    start = time.perf_counter()
    out = {"mi_scaling": mi_scaling(), "calibration": calibration()}
    out["wall_s"] = time.perf_counter() - start
    return out
