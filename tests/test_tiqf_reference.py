"""The TIQF gives exactly (==) the estimates recorded from the filter before its refactor.

``tests/data/tiqf_reference.npz`` holds pose, mean, cov, residual and iterations after every update
of a few seeded episodes (one touch at a time with restarts, chunks with a penalty, a cold update,
no restarts) and lookahead covariances, recorded from main's ``tiqf/filter.py`` at commit 1f8a238.
The arrays are exact for one numpy / scipy / BLAS build (this repository's environment); another
build may differ in the last bits, and then this test says so. Regenerate (only when a change of
the estimates is meant, or for a new environment) with
``PYTHONPATH=. python tests/test_tiqf_reference.py --record``.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np
from _bunny_points import bunny_points, touch_trial

from tiqf import TIQF

DATA = pathlib.Path(__file__).parent / "data" / "tiqf_reference.npz"
MODEL = bunny_points(20_000, seed=1)


def _far_from(T_gt: np.ndarray):
    """Penalty 1 m² for poses more than 10° from T_gt's rotation (K, 4, 4) -> (K,)."""

    def penalty(poses: np.ndarray) -> np.ndarray:
        cos = 0.5 * (np.trace(T_gt[:3, :3].T @ poses[:, :3, :3], axis1=1, axis2=2) - 1.0)
        return np.where(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))) > 10.0, 1.0, 0.0)

    return penalty


def run_sequences() -> dict[str, np.ndarray]:
    """Every recorded quantity of the seeded episodes, stacked per name (see the module doc)."""
    rng = np.random.default_rng(2024)
    rec: dict[str, list] = {"pose": [], "mean": [], "cov": [], "residual": [], "iterations": []}
    look = []

    def record(f: TIQF) -> None:
        for key, value in (("pose", f.pose), ("mean", f.mean), ("cov", f.cov)):
            rec[key].append(value)
        rec["residual"].append(f.residual)
        rec["iterations"].append(f.iterations)

    f = TIQF(MODEL, np.eye(4), noise_std=0.005)
    for _ in range(3):  # one touch at a time (the agents' use); restarts trigger often
        T_gt, prior, pts = touch_trial(rng, 30, 0.005)
        f.reset(prior)
        for k, p in enumerate(pts, start=1):
            f.update(p)
            record(f)
            if k in (5, 15, 30):
                T = f.pose
                cand = MODEL[rng.integers(len(MODEL), size=8)] @ T[:3, :3].T + T[:3, 3]
                look.append(f.lookahead(cand)[1])
    T_gt, prior, pts = touch_trial(np.random.default_rng(14), 30, 0.001)
    g = TIQF(MODEL, prior, noise_std=0.001, penalty=_far_from(T_gt))
    for start in range(0, 30, 5):  # chunks of five, with a penalty
        g.update(pts[start : start + 5])
        record(g)
    T_gt, prior, pts = touch_trial(rng, 30, 0.001)
    h = TIQF(MODEL, prior, noise_std=0.001)
    h.update(pts)  # cold: 30 points at once
    record(h)
    T_gt, prior, pts = touch_trial(rng, 12, 0.005)
    e = TIQF(MODEL, prior, noise_std=0.005, restarts=0)  # as the belief agent uses it
    for p in pts:
        e.update(p)
        record(e)
    out = {key: np.asarray(value) for key, value in rec.items()}
    out["lookahead_covs"] = np.asarray(look)
    return out


def test_estimates_equal_the_recorded_reference_bit_for_bit():
    ref = np.load(DATA)
    now = run_sequences()
    assert sorted(ref.files) == sorted(now)
    for key in ref.files:
        np.testing.assert_array_equal(now[key], ref[key], err_msg=key, strict=True)


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **run_sequences())
