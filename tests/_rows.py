"""``results.csv`` rows written by other processes: text and integers exactly, floats within a
tolerance (the house rule for floats compared across processes or machines).

Runs of one configuration give the same rows bit for bit in one process; across processes the
BLAS may run other kernels or thread counts, and across CPUs it does (``test_tiqf_reference``
measured up to 1.6e-10 in an estimate's pose between two CPUs). The tolerance is far below any
real change of an error column (m or deg).
"""

from __future__ import annotations

import math

RTOL, ATOL = 1e-9, 1e-8  # |a - b| <= max(RTOL max(|a|, |b|), ATOL), ATOL in m or deg


def _number(text: str) -> int | float | None:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return None


def values_close(a: str, b: str) -> bool:
    """Whether two CSV fields agree: equal text, or floats within :data:`RTOL` / :data:`ATOL`
    (NaN agrees with NaN); integers only exactly."""
    if a == b:
        return True
    x, y = _number(a), _number(b)
    if not (isinstance(x, float) or isinstance(y, float)) or x is None or y is None:
        return False
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return math.isclose(x, y, rel_tol=RTOL, abs_tol=ATOL)


def assert_rows_close(actual: list[dict], expected: list[dict]) -> None:
    """Same rows in the same order, each field :func:`values_close`."""
    assert len(actual) == len(expected), (len(actual), len(expected))
    for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
        assert a.keys() == e.keys(), (i, sorted(a), sorted(e))
        bad = {k: (a[k], e[k]) for k in a if not values_close(a[k], e[k])}
        assert not bad, f"row {i}: {bad}"
