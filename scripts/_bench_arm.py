"""Benchmark of ``TactilePoseArm-v0``: steps per second with the arm (kinematic approach).

``run()`` returns JSON-able numbers; ``scripts/bench.py`` calls it (section ``arm``). The rays are
the planner's candidates at the true pose (``_bench_env.face_rays``), first filtered by
``env.unwrapped.reachable`` as the agents do, so each step is a touch by an arm that can make it:
IK (a fresh solve per ray: every ray is new), the checked joint path, the guarded move. The
split says what bounds the rate: the share of the step's wall time spent in IK, in the path check
and in the touch itself (the floating probe's guarded move), on one core.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from _bench_env import face_rays  # noqa: E402

import envs  # noqa: E402,F401  (registers the envs)
from tiqf.quaternion import pose_to_matrix  # noqa: E402


def _timed(obj, name: str, totals: dict) -> None:
    """Wrap ``obj.name`` so that its wall time adds up in ``totals[name]``."""
    inner = getattr(obj, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - t0

    setattr(obj, name, wrapper)


def bench_arm(n_touches: int = 1000, seed: int = 0, object: str = "bunny") -> dict:
    """Steps per second of reachable candidate rays on the arm + ``table`` task."""
    env = gymnasium.make("TactilePoseArm-v0", object=object, max_episode_steps=10**6).unwrapped
    rng = np.random.default_rng(seed)
    _, info = env.reset(seed=seed)
    T = pose_to_matrix(info["object_pose"])
    pool = face_rays(env.object_mesh, T, 6 * n_touches, rng)
    t0 = time.perf_counter()
    ok = env.reachable(pool)  # from the rest pose: what a planner's filter sees
    filter_s = time.perf_counter() - t0
    rays = pool[ok]
    if len(rays) < n_touches + 20:
        raise RuntimeError(f"only {len(rays)} of {len(pool)} candidate rays are reachable")
    rays, warm = rays[:n_touches], rays[n_touches : n_touches + 20]
    for a in warm:
        env.step(a)
    env.arm._cache.clear()  # every timed ray is solved afresh, as in an episode
    totals = dict.fromkeys(("solve", "path_contacts", "touch"), 0.0)
    _timed(env.arm, "solve", totals)
    _timed(env.arm, "path_contacts", totals)
    _timed(env.probe, "touch", totals)
    reachable = contacts = arm_contacts = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in rays:
        obs, _, _, _, info = env.step(a)
        reachable += info["reachable"]
        arm_contacts += info["arm_contact"]
        contacts += int(obs["contact"])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    return {
        "object": object,
        "touches": n_touches,
        "touches_per_s": n_touches / wall,
        "touches_per_cpu_s": n_touches / cpu,
        "wall_ms_per_touch": 1e3 * wall / n_touches,
        "share_of_wall": {
            "ik": totals["solve"] / wall,
            "path_check": totals["path_contacts"] / wall,
            "guarded_move": totals["touch"] / wall,
        },
        "reachable_fraction_of_candidates": float(ok.mean()),
        "reachable_queries_per_s": len(pool) / filter_s,
        "reachable_fraction_when_stepped": reachable / n_touches,
        "arm_contact_fraction": arm_contacts / n_touches,
        "contact_fraction": contacts / n_touches,
    }


def run() -> dict:
    """The arm benchmark; JSON-able."""
    return {"touch": bench_arm(), "load_average_1min": os.getloadavg()[0]}


if __name__ == "__main__":
    import json

    from agents.harness.cli import Parser

    Parser(prog="_bench_arm.py", description=__doc__).parse_args()  # --help, and no arguments
    print(json.dumps(run(), indent=2))
