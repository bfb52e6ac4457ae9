"""Input checks of :class:`tiqf.TIQF`: shapes, dtypes, finiteness, plausible distances.

*Plausible points.* A measurement of the object lies within its bounding radius r (about the
object-frame origin, the largest ‖o_i‖ of the model points) of the object's origin, and the
estimate's origin is off by at most the prior error and a registration error. A point farther
than ``POINT_RANGE_RADII`` r + ``POINT_RANGE_MARGIN`` from the estimate's origin (2.3 m for the
bunny, r = 0.126 m) is not a touch of this object under any plausible estimate: it is refused
with a ValueError instead of being registered (one such point, ~1e8 m, used to break the linear
algebra and stay stored). Hypothetical points of :meth:`tiqf.TIQF.lookahead` obey the same bound.
"""

from __future__ import annotations

import numpy as np

POINT_RANGE_RADII = 10.0  # model bounding radii ...
POINT_RANGE_MARGIN = 1.0  # ... plus this many metres: the plausible distance from the estimate


def point_range(model: np.ndarray) -> float:
    """Largest plausible distance (m) of a measurement from the estimate's origin (module doc)."""
    return POINT_RANGE_RADII * float(np.linalg.norm(model, axis=1).max()) + POINT_RANGE_MARGIN


def check_points(points, name: str, *, min_rows: int = 1, single: bool = True) -> np.ndarray:
    """``points`` as finite float64 (k >= ``min_rows``, 3); with ``single`` a (3,) point is (1, 3).

    The one point check of the package (measurements, model points, metric points). Real numbers
    only: complex (whose imaginary part a cast would drop), strings (which a cast would parse),
    bools and objects raise ValueError.
    """
    try:
        raw = np.asarray(points)
    except (TypeError, ValueError) as err:  # e.g. ragged
        raise ValueError(f"{name} {points!r}: expected real numbers of shape (k, 3)") from err
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{name} of dtype {raw.dtype}: expected real numbers of shape (k, 3)")
    arr = raw.astype(np.float64)
    if single and arr.shape == (3,):
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) < min_rows:
        want = f"(k >= {min_rows}, 3)" + (" or (3,)" if single else "")
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr


def check_plausible(points: np.ndarray, origin: np.ndarray, limit: float, name: str) -> None:
    """ValueError naming the first of ``points`` (k, 3) farther than ``limit`` from ``origin``."""
    with np.errstate(over="ignore"):  # an overflowed distance is inf: far, as it should be
        dist = np.linalg.norm(points - origin, axis=1)
    far = np.flatnonzero(~(dist <= limit))  # NaN (overflowed) distances count as far
    if len(far):
        i = int(far[0])
        raise ValueError(
            f"{name}[{i}] = {points[i].tolist()} m lies {dist[i]:.3g} m from the estimate's origin "
            f"{origin.tolist()}: expected within {limit:.3g} m (10 model radii + 1 m, "
            "tiqf.validation)"
        )


def check_finite_result(name: str, **arrays: np.ndarray) -> None:
    """ValueError if any of ``arrays`` is not finite: no non-finite result is returned or stored."""
    bad = [key for key, value in arrays.items() if not np.all(np.isfinite(value))]
    if bad:
        raise ValueError(f"{name} gave non-finite {', '.join(bad)}: the filter is unchanged")
