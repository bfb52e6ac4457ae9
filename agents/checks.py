"""Checks of the agents' and the harness's settings: ValueError naming the field and the value."""

from __future__ import annotations

import math
import numbers


def bad_value(name: str, value, want: str) -> ValueError:
    return ValueError(f"{name} must be {want}, got {value!r}")


def check_reals(cfg, names: tuple[str, ...], strict: bool, none_ok: bool = False) -> None:
    """ValueError unless each field ``names`` of ``cfg`` is a finite real > 0 (``strict``) or >= 0
    (None allowed if ``none_ok``)."""
    for name in names:
        value = getattr(cfg, name)
        if none_ok and value is None:
            continue
        ok = isinstance(value, numbers.Real) and math.isfinite(value)
        if not (ok and (value > 0.0 if strict else value >= 0.0)):
            want = f"a finite number {'>' if strict else '>='} 0" + (" or None" if none_ok else "")
            raise bad_value(name, value, want)


def check_integers(cfg, lows: dict[str, int]) -> None:
    """ValueError unless each field of ``cfg`` named in ``lows`` is an integer >= its bound."""
    for name, low in lows.items():
        value = getattr(cfg, name)
        if not (isinstance(value, numbers.Integral) and value >= low):
            raise bad_value(name, value, f"an integer >= {low}")
