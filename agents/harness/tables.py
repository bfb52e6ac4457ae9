"""The markdown tables of ``summary.md`` (:mod:`agents.harness.report`), one function each.

- :func:`metric_table`: median [IQR] over runs of one error (ADD, ADI, position or rotation) per
  agent at the touch checkpoints (:func:`agents.harness.results.checkpoints`);
- :func:`icp_tables`: the ICP baseline (point-to-point ICP from the prior) fed each agent's *own*
  touches, one row per agent, never pooled over agents: a row does not change with the other
  agents of the batch;
- :func:`stats_table`: success rates at touch 15 (by the success metric, by the seed's ADI, by the
  paper's 10 % of the diameter), the median first touch below 1 cm (censored: "> T" when at
  least half of the runs never got there) and the median decision and update times.

Errors are stored in SI units (m, deg); the tables show mm and deg.
"""

from __future__ import annotations

import warnings

import numpy as np

from agents.harness.comparison import median_touches
from agents.harness.results import (
    LABELS,
    METRIC_NAMES,
    SUCCESS_ADI_M,
    SUCCESS_TOUCH,
    Results,
    checkpoints,
    success_column,
    touches_to_reach,
)


def mm(x: float) -> str:
    """A length in m as mm with one decimal; "–" if not finite."""
    return "–" if not np.isfinite(x) else f"{1000 * x:.1f}"


def deg(x: float) -> str:
    """An angle in deg with one decimal; "–" if not finite."""
    return "–" if not np.isfinite(x) else f"{x:.1f}"


def median_iqr(x: np.ndarray, fmt) -> str:
    """The "median [q25–q75]" of the finite values of ``x``, each through ``fmt``; "–" if none."""
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "–"
    q25, q50, q75 = np.percentile(x, [25, 50, 75])
    return f"{fmt(q50)} [{fmt(q25)}–{fmt(q75)}]"


def _nanmedian(x: np.ndarray) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN (an agent without timings)
        return float(np.nanmedian(x)) if x.size else float("nan")


def _rate(x: np.ndarray, bar: float) -> str:
    """Percentage of the finite values of ``x`` (R,) below ``bar``; "–" if none."""
    done = np.isfinite(x)
    return f"{100 * np.mean(x[done] < bar):.0f} %" if done.any() else "–"


def metric_table(res: Results, metric: str, fmt, unit: str) -> list[str]:
    """Markdown lines: median [IQR] over runs of column ``metric`` per agent at the checkpoints;
    ``fmt`` formats one value (SI) in ``unit``."""
    cps = checkpoints(int(res.touches[-1]))
    head = "| agent | " + " | ".join(f"{t} touches" for t in cps) + " |"
    lines = [f"Median [IQR] over runs, {unit}:", "", head, "|---" * (len(cps) + 1) + "|"]
    for c in res.criteria:
        cells = [median_iqr(res.at(c, metric, t), fmt) for t in cps]
        lines.append(f"| {LABELS.get(c, c)} | " + " | ".join(cells) + " |")
    return lines + [""]


def _icp_rows(res: Results, icp_metric: str, fmt, bar: float | None) -> list[str]:
    cps = checkpoints(int(res.touches[-1]))
    t_succ = min(SUCCESS_TOUCH, int(res.touches[-1]))
    rows = []
    for c in res.criteria:
        if c == "prior":  # it touches nothing: its ICP row would be the prior again
            continue
        cells = [median_iqr(res.at(c, icp_metric, t), fmt) for t in cps]
        if bar is not None:
            cells.append(_rate(res.at(c, icp_metric, t_succ), bar))
        rows.append(f"| ICP on {LABELS.get(c, c)}'s touches | " + " | ".join(cells) + " |")
    return rows


def icp_tables(res: Results, success_metric: str = "add") -> list[str]:
    """Markdown lines: the ICP baseline on each agent's own touches, by the success metric
    (median [IQR] in mm at the checkpoints and success at touch 15) and by rotation error."""
    col = "icp_" + success_column(success_metric)
    m = METRIC_NAMES[success_metric]
    cps = checkpoints(int(res.touches[-1]))
    t_succ = min(SUCCESS_TOUCH, int(res.touches[-1]))
    touches = " | ".join(f"{t} touches" for t in cps)
    return [
        "Point-to-point ICP from the prior, fed the contacts of each agent's own runs (one row "
        "per agent, never pooled over agents: a row does not depend on the other agents of the "
        "batch; none for `prior`, which touches nothing). Median [IQR] over runs.",
        "",
        f"{m}, mm:",
        "",
        f"| ICP baseline | {touches} | success@{t_succ} ({m} < 1 cm) |",
        "|---" * (len(cps) + 2) + "|",
        *_icp_rows(res, col, mm, SUCCESS_ADI_M),
        "",
        "Rotation error modulo the object's symmetry, deg:",
        "",
        f"| ICP baseline | {touches} |",
        "|---" * (len(cps) + 1) + "|",
        *_icp_rows(res, "icp_rot_err_deg", deg, None),
        "",
    ]


def stats_table(
    res: Results, diameter: float, n_random_touches: int, success_metric: str = "add"
) -> list[str]:
    """Markdown lines: per agent, the runs finished at touch 15, success@15 by the success
    metric (< 1 cm), by ADI (< 1 cm, the seed's metric; left out when it is the success metric)
    and by ADI < 10 % of ``diameter`` (m, the paper's), the median first touch with the success
    metric < 1 cm (censored), and the median decide / update times (ms) over touches >
    ``n_random_touches``."""
    col, m = success_column(success_metric), METRIC_NAMES[success_metric]
    t_end = int(res.touches[-1])
    t_succ = min(SUCCESS_TOUCH, t_end)
    seed_col = success_metric != "adi"
    head = f"| agent | runs | success@{t_succ} ({m} < 1 cm) | "
    head += f"success@{t_succ} (ADI < 1 cm, the seed's metric) | " if seed_col else ""
    head += (
        f"success@{t_succ} (ADI < 10 % diam., the paper's) | touches to {m} < 1 cm, first "
        "(median) | decide ms (median) | update ms (median) |"
    )
    lines = [head, "|---" * (7 + seed_col) + "|"]
    registered = res.touches > n_random_touches
    for c in res.criteria:
        adi = res.at(c, "adi_m", t_succ)
        cells = [str(int(np.isfinite(res.at(c, col, t_succ)).sum()))]
        cells.append(_rate(res.at(c, col, t_succ), SUCCESS_ADI_M))
        if seed_col:
            cells.append(_rate(adi, SUCCESS_ADI_M))
        cells.append(_rate(adi, 0.1 * diameter))
        reach = touches_to_reach(res.data[c][col], res.touches, SUCCESS_ADI_M)
        cells.append(median_touches(reach, t_end))
        for timing in ("decide_ms", "update_ms"):
            v = _nanmedian(res.data[c][timing][:, registered])
            cells.append(f"{v:.2f}" if np.isfinite(v) else "–")
        lines.append(f"| {LABELS.get(c, c)} | " + " | ".join(cells) + " |")
    return lines + [""]
