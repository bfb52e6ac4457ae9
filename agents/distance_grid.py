"""The surface distance of :class:`agents.touch_model.Surface` tabulated on a grid, for the planner.

:meth:`Surface.nearest` answers a KD-tree query per point; the planner's update-likelihood score
(:mod:`agents.update_information`) asks for J² C points per decision. This grid holds the same
distance, max(|(p − q)·n|, |p − q| − g) of the sample q nearest p (position only: no measured
normal), at the nodes of a regular grid of spacing h over the samples' bounding box grown by a
margin, and answers by trilinear interpolation. The distance is 1-Lipschitz, so between nodes the
error is at most √3 h / 2 and near smooth surfaces far less (h = 3 mm on the bunny, the mug and
the bleach bottle: median 0.1 mm, p99 1.2 mm, max 2.8 mm over 20 000 points within ~1 cm of the
surface). A point outside the grid is at least ``margin`` from the samples' box: it gets the
larger of the nearest node's value and its distance to that box.

Built once per process for each (surface samples, spacing, margin) and kept (like
:mod:`agents.samples`).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np
from scipy.ndimage import map_coordinates

_CACHE: OrderedDict[tuple, DistanceGrid] = OrderedDict()
_CACHE_SIZE = 4  # grids kept; a 0.3 m box at 3 mm is ~4 MB of float32


class DistanceGrid:
    """Surface distance (m) on a grid (module docstring).

    Args:
        surface: the :class:`agents.touch_model.Surface` whose distance is tabulated.
        spacing: h (m). margin: the samples' box's growth on every side (m).
    """

    def __init__(self, surface, spacing: float = 0.003, margin: float = 0.05) -> None:
        if not (np.isfinite(spacing) and spacing > 0.0 and np.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"spacing {spacing!r} > 0 and margin {margin!r} >= 0 (m) expected")
        self.low, self.high = surface.points.min(axis=0), surface.points.max(axis=0)
        self.origin = self.low - margin
        self.spacing = float(spacing)
        shape = np.ceil((self.high + margin - self.origin) / spacing).astype(int) + 1  # (3,)
        axes = [self.origin[i] + spacing * np.arange(shape[i]) for i in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        distance, _ = surface.nearest(nodes)  # (N,) position-only lookup
        self.values = distance.reshape(shape).astype(np.float32)  # (nx, ny, nz) m

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(P,) interpolated surface distance (m) of object-frame points (P, 3)."""
        coords = ((points - self.origin) / self.spacing).T  # (3, P) in nodes
        inside = map_coordinates(self.values, coords, order=1, mode="nearest")  # (P,)
        outside = np.linalg.norm(
            np.maximum(self.low - points, 0.0) + np.maximum(points - self.high, 0.0), axis=1
        )  # distance to the samples' box (0 inside it)
        return np.maximum(inside.astype(np.float64), outside)


def distance_grid(surface, spacing: float = 0.003, margin: float = 0.05) -> DistanceGrid:
    """The :class:`DistanceGrid` of ``surface``, built at the first call in the process for its
    samples (points, normals, spacing g) and this spacing and margin, and kept."""
    h = hashlib.blake2b(digest_size=16)
    for a in (surface.points, surface.normals, np.array([surface.gap, spacing, margin])):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    key = h.digest()
    if key not in _CACHE:
        _CACHE[key] = DistanceGrid(surface, spacing, margin)
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    return _CACHE[key]
