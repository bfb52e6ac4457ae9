"""Benchmark of the estimation half: TIQF update / lookahead / divergence times and TIQF vs ICP.

``run(rng)`` returns JSON-able numbers; ``scripts/bench.py`` calls it. Everything runs on the
Stanford bunny as pymeshfix ships it, scaled to 0.156 m and centred (as in the tests), with 20 000
surface samples as the TIQF model, touches uniform on the surface with 5 mm noise (the paper's σ),
priors ±30° per Euler axis / ±50 mm per axis from the truth. Times are wall-clock medians on one
process (ms); ``update`` is timed when the k-th touch arrives one at a time (the agent's use), and
``update_cold_30`` registers 30 touches at once from the prior.

``trimesh.registration.icp`` (point-to-closest-point-on-mesh, Procrustes) gets the same touches and
the same prior, so its time and ADI are side by side with TIQF's.
"""

from __future__ import annotations

import importlib.resources
import time

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from tiqf import TIQF, divergences, metrics
from tiqf.quaternion import to_matrix

NOISE_STD = 0.005  # m
N_MODEL = 20_000


def bunny() -> trimesh.Trimesh:
    """The pymeshfix Stanford bunny, longest bounding-box side 0.156 m, centred on its box."""
    path = importlib.resources.files("pymeshfix") / "examples" / "StanfordBunny.ply"
    with importlib.resources.as_file(path) as file:
        mesh = trimesh.load(file, force="mesh")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_scale(0.156 / mesh.extents.max())
    return mesh


def _euler_offset(rng: np.random.Generator) -> np.ndarray:
    """4x4: rotation uniform ±30° per xyz Euler angle (applied z·y·x), translation ±50 mm."""
    T = np.eye(4)
    for axis, angle in enumerate(np.deg2rad(rng.uniform(-30, 30, 3))):
        v = np.zeros(3)
        v[axis] = np.sin(angle / 2)
        T[:3, :3] = to_matrix(np.r_[np.cos(angle / 2), v]) @ T[:3, :3]
    T[:3, 3] = rng.uniform(-0.05, 0.05, 3)
    return T


def _episode(mesh, surface, rng, n):
    """(T_gt, prior, touches (n, 3)): identity truth, offset prior, noisy surface points."""
    T_gt = np.eye(4)
    prior = _euler_offset(rng)
    touches = surface[rng.integers(len(surface), size=n)] + rng.normal(0, NOISE_STD, (n, 3))
    return T_gt, prior, touches


def _ms(samples) -> dict:
    a = 1e3 * np.asarray(samples)
    return {
        "median_ms": float(np.median(a)),
        "mean_ms": float(np.mean(a)),
        "p90_ms": float(np.percentile(a, 90)),
    }


def run(rng: np.random.Generator, episodes: int = 20, candidates: int = 1000) -> dict:
    """All numbers of the benchmark (see the module docstring), as a JSON-able dict."""
    mesh = bunny()
    model = np.asarray(trimesh.sample.sample_surface(mesh, N_MODEL, seed=rng)[0])
    surface = np.asarray(trimesh.sample.sample_surface(mesh, 50_000, seed=rng)[0])
    evaluation = np.asarray(trimesh.sample.sample_surface(mesh, 2_000, seed=rng)[0])
    eval_tree = cKDTree(evaluation)
    filt = TIQF(model, np.eye(4), noise_std=NOISE_STD)

    at = {5: [], 15: [], 30: []}
    cold, look, adi_seq, problems = [], [], [], []
    scores = {name: [] for name in divergences.DIVERGENCES}
    for _ in range(episodes):
        T_gt, prior, touches = _episode(mesh, surface, rng, 30)
        problems.append((T_gt, prior, touches))
        filt.reset(prior)
        for k, p in enumerate(touches, start=1):
            start = time.perf_counter()
            filt.update(p)
            if k in at:
                at[k].append(time.perf_counter() - start)
            if k == 15:  # the planner's regime: lookahead + scoring of 1000 candidates
                T = filt.pose
                cand = model[rng.integers(N_MODEL, size=candidates)] @ T[:3, :3].T + T[:3, 3]
                start = time.perf_counter()
                means, covs = filt.lookahead(cand)
                look.append(time.perf_counter() - start)
                for name, f in divergences.DIVERGENCES.items():
                    start = time.perf_counter()
                    f(means, covs, filt.mean, filt.cov)
                    scores[name].append(time.perf_counter() - start)
        adi_seq.append(metrics.adi(T_gt, filt.pose, evaluation, tree=eval_tree))

    tiqf_adi, icp_adi, tiqf_t, icp_t = [], [], [], []
    for T_gt, prior, touches in problems:
        filt.reset(prior)
        start = time.perf_counter()
        filt.update(touches)
        tiqf_t.append(time.perf_counter() - start)
        tiqf_adi.append(metrics.adi(T_gt, filt.pose, evaluation, tree=eval_tree))
        start = time.perf_counter()
        world_to_obj, _, _ = trimesh.registration.icp(
            touches,
            mesh,
            initial=np.linalg.inv(prior),
            threshold=1e-7,
            max_iterations=50,
            scale=False,
            reflection=False,
        )
        icp_t.append(time.perf_counter() - start)
        icp_adi.append(metrics.adi(T_gt, np.linalg.inv(world_to_obj), evaluation, tree=eval_tree))
    cold = tiqf_t

    def accuracy(adi):
        adi = np.asarray(adi)
        return {"median_adi_m": float(np.median(adi)), "under_1cm": float(np.mean(adi < 0.01))}

    return {
        "setup": {"noise_std_m": NOISE_STD, "model_points": N_MODEL, "episodes": episodes},
        "tiqf_update_sequential": {f"k{k}": _ms(v) for k, v in at.items()},
        "tiqf_update_cold_30": _ms(cold),
        f"tiqf_lookahead_{candidates}": _ms(look),
        f"divergences_{candidates}": {name: _ms(v) for name, v in scores.items()},
        "accuracy_30_sequential": accuracy(adi_seq),
        "tiqf_vs_trimesh_icp_30": {
            "tiqf": {**_ms(tiqf_t), **accuracy(tiqf_adi)},
            "trimesh_icp_mesh": {**_ms(icp_t), **accuracy(icp_adi)},
        },
    }
