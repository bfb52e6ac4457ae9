"""Pose proposals from pairs of contacts matched to pairs of surface samples by their point-pair
feature (Drost et al. 2010, "Model globally, match locally"), for the global mode search.

Two oriented points (p₁, m₁), (p₂, m₂), d = p₂ − p₁, have the rigid-motion invariant feature

    F = (‖d‖, ∠(m₁, d), ∠(m₂, d), ∠(m₁, m₂))

(a distance, m, and three angles, rad). :class:`PairTable` holds the feature of every ordered pair
of surface samples (q, u) more than ``min_distance`` apart (:func:`pair_table`: 600 of the
belief's surface samples), quantized to bins of ``distance_step`` and ``angle_step``, sorted by
bin. :func:`pair_feature_poses` bins every ordered pair of contacts the same way (at ‖d‖ ± half
a distance step: two contacts' noise moves their distance by ~√2 σ) and, for each surface pair in
the same bin, the pose that puts the surface pair on the contact pair: R = F_c F_sᵀ with the
frames F = [m, d⊥, m × d⊥] (d⊥: d's part perpendicular to m) of the contacts and of the samples,
t = p̄ − R q̄ (the pairs' midpoints).

A single contact matched to a single sample (``agents.mode_search.point_pair_poses``) leaves
the turn about its normal free, so few of its proposals land near the truth; a matched pair fixes
the whole pose, so many more proposals land near the truth (README, Current limits, for the
measured shares). Contacts closer together than ``min_distance`` give no pair: on a small object
the single-contact proposals are kept beside these (``ModeSearch.pair_share``).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np

TABLE_POINTS = 600
"""Surface samples of a :func:`pair_table`: 600 evenly spaced indices into the surface's S
samples (~360 000 ordered pairs)."""
DISTANCE_STEP = 0.008
"""Distance bin (m): two contacts' noise moves their distance by ~√2 σ = 7 mm at σ = 5 mm."""
ANGLE_STEP = np.deg2rad(15.0)
"""Angle bin (rad): about a measured normal's error."""
MIN_DISTANCE = 0.015
"""Pairs closer than this (m) are left out: their d⊥ is swamped by the noise."""
_CACHE: OrderedDict[bytes, PairTable] = OrderedDict()
_CACHE_SIZE = 4  # tables kept: ~360 000 pairs, ~9 MB each


def pair_features(p1: np.ndarray, n1: np.ndarray, p2: np.ndarray, n2: np.ndarray):
    """(distance (P,) m, ∠(n1, d), ∠(n2, d), ∠(n1, n2) (P,) rad) of oriented point pairs
    (P, 3) each, d = p2 − p1, normals unit."""
    d = p2 - p1
    dist = np.linalg.norm(d, axis=1)
    u = d / np.maximum(dist, 1e-12)[:, None]
    a1 = np.arccos(np.clip(np.sum(n1 * u, axis=1), -1.0, 1.0))
    a2 = np.arccos(np.clip(np.sum(n2 * u, axis=1), -1.0, 1.0))
    a3 = np.arccos(np.clip(np.sum(n1 * n2, axis=1), -1.0, 1.0))
    return dist, a1, a2, a3


def pair_frames(n: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(P, 3, 3) rotations with columns n, d⊥ / ‖d⊥‖, n × d⊥ / ‖d⊥‖ of unit normals n (P, 3)
    and offsets d (P, 3) (d⊥ = d − (d·n) n)."""
    perp = d - np.sum(d * n, axis=1, keepdims=True) * n
    perp /= np.maximum(np.linalg.norm(perp, axis=1, keepdims=True), 1e-12)
    return np.stack([n, perp, np.cross(n, perp)], axis=2)


class PairTable:
    """The binned point-pair features of oriented surface samples (module docstring).

    Args:
        points, normals: (S, 3) samples (object frame, m) and their unit outward normals.
        distance_step: bin width of the distance (m); angle_step: of the angles (rad).
        min_distance: pairs closer than this (m) are left out (their frame is ill-defined).
    """

    def __init__(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        distance_step: float = DISTANCE_STEP,
        angle_step: float = ANGLE_STEP,
        min_distance: float = MIN_DISTANCE,
    ) -> None:
        for name, v in (("distance_step", distance_step), ("angle_step", angle_step)):
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}={v!r}: expected a positive step")
        self.points = np.asarray(points, dtype=np.float64)
        self.normals = np.asarray(normals, dtype=np.float64)
        self.distance_step, self.angle_step = float(distance_step), float(angle_step)
        self.min_distance = float(min_distance)
        i, j = np.nonzero(~np.eye(len(self.points), dtype=bool))  # every ordered pair
        f = pair_features(self.points[i], self.normals[i], self.points[j], self.normals[j])
        keep = f[0] > self.min_distance
        keys = self.keys(*(x[keep] for x in f))
        order = np.argsort(keys, kind="stable")
        self._keys, self._i, self._j = keys[order], i[keep][order], j[keep][order]

    def keys(self, dist, a1, a2, a3) -> np.ndarray:
        """(P,) int64 bin of features (each (P,))."""
        n_angle = int(np.floor(np.pi / self.angle_step)) + 1
        key = np.floor(dist / self.distance_step).astype(np.int64)
        for a in (a1, a2, a3):
            key = key * n_angle + np.floor(a / self.angle_step).astype(np.int64)
        return key

    def matches(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For bins ``keys`` (Q,): (which query (M,), sample i (M,), sample j (M,)) of every
        surface pair in them."""
        lo = np.searchsorted(self._keys, keys, "left")
        hi = np.searchsorted(self._keys, keys, "right")
        count = hi - lo
        query = np.repeat(np.arange(len(keys)), count)
        start = np.repeat(lo - np.cumsum(count) + count, count)  # each run's first index
        index = start + np.arange(int(count.sum()))
        return query, self._i[index], self._j[index]


def pair_table(surface) -> PairTable:
    """The :class:`PairTable` of :data:`TABLE_POINTS` evenly indexed samples of ``surface``
    (:class:`agents.touch_model.Surface`), built at the first call in the process for those
    samples and kept."""
    index = np.linspace(0, len(surface.points) - 1, TABLE_POINTS).astype(np.int64)
    points, normals = surface.points[index], surface.normals[index]
    h = hashlib.blake2b(digest_size=16)
    for a in (points, normals):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    key = h.digest()
    if key not in _CACHE:
        _CACHE[key] = PairTable(points, normals)
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    return _CACHE[key]


def pair_feature_poses(
    points: np.ndarray, normals: np.ndarray, table: PairTable, n: int, rng: np.random.Generator
) -> np.ndarray:
    """(≤ n, 4, 4) poses putting surface pairs of ``table`` on pairs of contacts (module
    docstring): at most ``n``, drawn without replacement when there are more.

    Each contact pair looks in two distance bins, those of ‖d‖ ± half a step: its own bin and
    the neighbour nearer to it.

    Args:
        points, normals: (c, 3) contact points (world, m) and unit outward normals.
        table: the object's :class:`PairTable`. n: proposals at most. rng: the generator.
    """
    a, b = np.nonzero(~np.eye(len(points), dtype=bool))  # ordered contact pairs
    f = pair_features(points[a], normals[a], points[b], normals[b])
    keep = f[0] > table.min_distance
    a, b, f = a[keep], b[keep], tuple(x[keep] for x in f)
    half = 0.5 * table.distance_step
    keys = np.concatenate([table.keys(f[0] - half, *f[1:]), table.keys(f[0] + half, *f[1:])])
    query, i, j = table.matches(keys)
    if len(query) > n:
        pick = np.sort(rng.choice(len(query), n, replace=False))
        query, i, j = query[pick], i[pick], j[pick]
    pair = query % max(len(a), 1)  # the contact pair of each match (two keys per pair)
    ca, cb = a[pair], b[pair]
    q, u = table.points, table.normals
    F_c = pair_frames(normals[ca], points[cb] - points[ca])
    F_s = pair_frames(u[i], q[j] - q[i])
    R = F_c @ np.transpose(F_s, (0, 2, 1))  # R = F_c F_sᵀ: R u_i = m_a, R (q_j − q_i)⊥ ∥ d⊥
    T = np.tile(np.eye(4), (len(query), 1, 1))
    T[:, :3, :3] = R
    mid_s, mid_c = 0.5 * (q[i] + q[j]), 0.5 * (points[ca] + points[cb])
    T[:, :3, 3] = mid_c - np.einsum("nij,nj->ni", R, mid_s)  # t = p̄ − R q̄
    return T
