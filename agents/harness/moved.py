"""The ``summary.md`` section on a free object (``object_dynamics="free"``): how far the touches
pushed it and what that did to each agent (:func:`moved_lines`).

Only for results whose ``object_moved_m`` column has a non-zero value: a fixed object's report
has no such section. Per agent: the runs in which the object moved more than
:data:`MOVED_BAR_M` (at any touch, from its pose after reset), the median translation and
rotation at the last touch over those runs, and the success rate at touch 15 among those runs
beside that over all runs.
"""

from __future__ import annotations

import numpy as np

from agents.harness.results import (
    LABELS,
    METRIC_NAMES,
    SUCCESS_ADI_M,
    SUCCESS_TOUCH,
    Results,
    success_column,
)
from agents.harness.tables import deg, mm

MOVED_BAR_M = 1e-3
"""A run counts as one in which the object moved when it moved more than this (m)."""


def has_moved(res: Results) -> bool:
    """Whether any run's object moved (a non-zero ``object_moved_m``)."""
    return any(np.any(res.data[c]["object_moved_m"] > 0.0) for c in res.criteria)


def _rate(err: np.ndarray) -> str:
    """Percentage of the finite values of ``err`` (R,) below the 1 cm bar; "–" if none."""
    done = np.isfinite(err)
    return f"{100 * np.mean(err[done] < SUCCESS_ADI_M):.0f} %" if done.any() else "–"


def moved_lines(res: Results, success_metric: str = "add") -> list[str]:
    """Markdown lines of the section (module docstring); [] when no object moved."""
    if not has_moved(res):
        return []
    column, name = success_column(success_metric), METRIC_NAMES[success_metric]
    t_succ = min(SUCCESS_TOUCH, int(res.touches[-1]))
    t_end = int(res.touches[-1])
    lines = [
        "## The object moved (object_dynamics = free)",
        "",
        "Touches pushed the object; every error is against its current true pose. Moved: "
        f"runs in which it moved more than {1000 * MOVED_BAR_M:g} mm from its pose after reset; "
        f"the median is over those runs, at the last touch ({t_end}).",
        "",
        f"| agent | runs | moved > {1000 * MOVED_BAR_M:g} mm | median moved at touch {t_end}, "
        f"mm / deg | success@{t_succ} ({name} < 1 cm) in those runs | success@{t_succ}, all "
        "runs |",
        "|---|---|---|---|---|---|",
    ]
    for c in res.criteria:
        shift, turn = res.data[c]["object_moved_m"], res.data[c]["object_moved_deg"]
        moved = np.nanmax(np.where(np.isfinite(shift), shift, -np.inf), axis=1) > MOVED_BAR_M
        err = res.at(c, column, t_succ)
        last = (shift[moved, -1], turn[moved, -1])
        median = (
            f"{mm(float(np.nanmedian(last[0])))} / {deg(float(np.nanmedian(last[1])))}"
            if moved.any()
            else "–"
        )
        lines.append(
            f"| {LABELS.get(c, c)} | {len(moved)} | {int(moved.sum())} | {median} | "
            f"{_rate(err[moved])} | {_rate(err)} |"
        )
    return lines + [""]
