"""Even surface samples of a mesh (``trimesh.sample.sample_surface_even``), computed once.

Every agent samples its model points with a fixed seed, so the agents of one process that share an
object (the harness builds one per criterion) would draw the same 20 000 points again and again
(~80 ms each, most of an agent's construction). :func:`even_samples` keeps the last few results,
keyed by the mesh's vertices and faces, the count and the seed, and hands out copies: the values
are exactly those of the direct call.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np
import trimesh

_CACHE: OrderedDict[tuple, tuple[np.ndarray, np.ndarray]] = OrderedDict()
_CACHE_SIZE = 8  # (mesh, count, seed) results kept; 20 000 samples are ~0.6 MB


def _digest(mesh: trimesh.Trimesh) -> bytes:
    """Content hash of the mesh's vertices and faces (shape, dtype and bytes)."""
    h = hashlib.blake2b(digest_size=16)
    for a in (np.ascontiguousarray(mesh.vertices), np.ascontiguousarray(mesh.faces)):
        h.update(f"{a.shape}{a.dtype}".encode())
        h.update(a.tobytes())
    return h.digest()


def even_samples(mesh: trimesh.Trimesh, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``sample_surface_even(mesh, count, seed=np.random.default_rng(seed))`` as arrays.

    Returns:
        points (m, 3) on the surface (mesh units; m <= count, as trimesh returns them) and the
        index (m,) of the face each lies on; fresh copies, the cached arrays stay untouched.
    """
    key = (_digest(mesh), int(count), int(seed))
    if key not in _CACHE:
        points, faces = trimesh.sample.sample_surface_even(
            mesh, int(count), seed=np.random.default_rng(int(seed))
        )
        _CACHE[key] = (np.asarray(points, dtype=np.float64), np.asarray(faces))
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    points, faces = _CACHE[key]
    return points.copy(), faces.copy()
