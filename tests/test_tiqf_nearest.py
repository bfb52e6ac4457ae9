"""tiqf.nearest: the memo gives exactly (==) the KD-tree's nearest points and distances."""

import numpy as np
from _bunny_points import bunny_points
from scipy.spatial import cKDTree

from tiqf.nearest import Nearest

MODEL = bunny_points(5_000, seed=1)


def walk(nearest, tree, rng, steps=60, n=25, scale=0.01):
    """Rows that drift by shrinking steps (as ICP does), with jumps and new rows; all compared.

    The nearest points are compared by their coordinates: between exact duplicates (or points at
    exactly the same distance) the index may differ, the point the filter uses does not.
    """
    points = MODEL[rng.integers(len(MODEL), size=n)] + rng.normal(scale=scale, size=(n, 3))
    for step in range(steps):
        if step % 20 == 19:  # a jump (a restart winner) and a new row (the next touch)
            points = np.vstack([points + rng.normal(scale=0.02, size=3), MODEL[:1] + 0.003])
        points = points + rng.normal(scale=1e-3 / (1 + step % 20), size=points.shape)
        dist, idx = nearest.query_rows(points)
        ref_dist, ref_idx = tree.query(points)
        np.testing.assert_array_equal(dist, ref_dist, strict=True)
        np.testing.assert_array_equal(nearest.model[idx], nearest.model[ref_idx], strict=True)


def test_memo_answers_equal_the_tree_bit_for_bit():
    tree = cKDTree(MODEL)
    nearest = Nearest(MODEL, tree)
    assert nearest.memo  # the distance formula reproduces the tree's on this platform
    for seed in range(4):
        walk(nearest, tree, np.random.default_rng(seed))
    assert nearest.reused > nearest.queried / 2  # most rows were answered from the memo
    dist, idx = nearest.query(MODEL[:7] + 1e-3)
    np.testing.assert_array_equal(dist, tree.query(MODEL[:7] + 1e-3)[0])


def test_duplicate_model_points_and_a_disabled_memo():
    model = np.vstack([MODEL, MODEL[:500]])  # exact duplicates: d2 = d1, never reused
    tree = cKDTree(model)
    nearest = Nearest(model, tree)
    walk(nearest, tree, np.random.default_rng(5), steps=30)
    off = Nearest(MODEL, cKDTree(MODEL))
    off.memo = False  # what a platform whose tree sums differently gets: plain queries
    walk(off, off.tree, np.random.default_rng(6), steps=10)
    assert off.reused == 0
