"""Nearest model points for the registration: a KD-tree, and a memo that skips repeated queries.

ICP re-matches the same measured points at slowly moving positions, and every ``update`` starts
where the previous one stopped, so most queries repeat an earlier answer. :class:`Nearest` keeps,
per row (measured point), the last position it sent to the tree (the anchor p) with its k nearest
model points (distances d_1 <= ... <= d_k). A later position q of that row with
``|q - p| < (d_k - d_1) / 2`` has its nearest model point among those k (every other one is at
least d_k - |q - p| away, the first at most d_1 + |q - p|), so it is picked from them with the
tree's own distance formula, without a tree query. The answers are the tree's, bit for bit (only
between model points at exactly the same distance, e.g. duplicates, can the index differ: the
point is the same). :meth:`Nearest.__init__` checks that the formula reproduces the tree's
distances on this platform and disables the memo otherwise. The memo holds facts about the model
geometry only, so it stays valid across updates, failed updates and episodes.

Measured on the bench's episodes (20 000 bunny samples, 30 touches one at a time): with k = 8
about 70 % of the single-hypothesis rows are answered from the memo (k = 2: ~40 %).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

MARGIN = 1e-9  # m: a reused answer needs a gap this much above the test, against rounding
CANDIDATES = 8  # nearest model points kept per row


def _squared(q: np.ndarray, m: np.ndarray) -> np.ndarray:
    """|q - m|² (...) of points (..., 3) (m²), summed in cKDTree's order: (dx² + dy²) + dz²."""
    d = q - m
    return (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) + d[..., 2] * d[..., 2]


class Nearest:
    """Nearest model points (exact) of query points, with a per-row memo (module docstring).

    Args:
        model: (M >= 2, 3) model points (m); tree: ``cKDTree(model)``.
        candidates: model points kept per row (>= 2, at most M).
    """

    def __init__(self, model: np.ndarray, tree: cKDTree, candidates: int = CANDIDATES) -> None:
        self.model, self.tree = model, tree
        self.k = int(min(candidates, len(model)))
        self._anchor = np.empty((0, 3))  # (n, 3) last queried position of each row (m)
        self._cand = np.empty((0, self.k), dtype=np.intp)  # (n, k) its k nearest model points
        self._reach_sq = np.empty(0)  # (n,) ((d_k - d_1) / 2 - MARGIN)² there, 0 if < 0 (m²)
        self._rows = np.empty(0, dtype=np.intp)  # arange(n)
        lo, hi = model.min(axis=0), model.max(axis=0)
        probe = lo + (hi - lo) * np.random.default_rng(0).uniform(-0.5, 1.5, (1000, 3))
        dist, idx = tree.query(probe)
        self.memo = bool(np.array_equal(np.sqrt(_squared(probe, model[idx])), dist))
        self.queried = 0  # rows sent to the tree (diagnostic)
        self.reused = 0  # rows answered from the memo (diagnostic)

    def query(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest model points of points (n, 3): distances (n,) (m) and indices (n,)."""
        self.queried += len(points)
        return self.tree.query(points)

    def query_rows(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`query` for points (N, 3) whose row i is always the same measured point."""
        if not self.memo:
            return self.query(points)
        N = len(points)
        if len(self._anchor) < N:  # new rows: nothing known yet (NaN fails every test)
            grow = N - len(self._anchor)
            self._anchor = np.concatenate([self._anchor, np.full((grow, 3), np.nan)])
            self._cand = np.concatenate([self._cand, np.zeros((grow, self.k), dtype=np.intp)])
            self._reach_sq = np.concatenate([self._reach_sq, np.full(grow, -1.0)])
            self._rows = np.arange(N)
        anchor, cand, reach_sq = self._anchor[:N], self._cand[:N], self._reach_sq[:N]  # views
        delta = points - anchor
        keep = np.add.reduce(delta * delta, axis=1) < reach_sq  # |q - p|² < reach²: NN is known
        if keep.all():  # the common case: no tree query at all
            self.reused += N
            return self._pick(points, cand, self._rows[:N])
        redo = np.flatnonzero(~keep)
        d, i = self.tree.query(points[redo], k=self.k)
        reach = 0.5 * (d[:, -1] - d[:, 0]) - MARGIN  # (d_k - d_1) / 2, less the margin
        anchor[redo], cand[redo], reach_sq[redo] = (
            points[redo],
            i,
            np.where(reach > 0, reach, 0) ** 2,
        )
        dist, idx = np.empty(N), np.empty(N, dtype=np.intp)
        dist[redo], idx[redo] = d[:, 0], i[:, 0]
        if len(redo) < N:
            kept = np.flatnonzero(keep)
            dist[kept], idx[kept] = self._pick(points[kept], cand[kept], self._rows[: len(kept)])
        self.queried += len(redo)
        self.reused += N - len(redo)
        return dist, idx

    def _pick(self, points, cand, rows) -> tuple[np.ndarray, np.ndarray]:
        """Nearest of the candidates cand (n, k) of points (n, 3), as the tree would choose it."""
        sq = _squared(points[:, None], self.model[cand])  # (n, k) m², summed as the tree sums
        best = sq.argmin(axis=1)
        return np.sqrt(sq[rows, best]), cand[rows, best]
