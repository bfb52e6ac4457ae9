"""The per-run failure list at the end of ``summary.md``: every run that ends above the bar.

A run *fails* when, at its last touch, the batch's success metric (ADD or ADI,
:data:`agents.harness.results.SUCCESS_METRICS`) is not below 1 cm. Runs that did not reach the
last touch (an interrupted batch) are neither successes nor failures here; their number is said.
Each failure is one row: agent, run, seed, ADD (mm), ADI (mm), rotation error (deg, modulo the
object's symmetry), rotation NEES (eᵀ P⁻¹ e, 3 on average for a consistent estimate) and
whether the agent said it was sure (``converged``; "–" for agents that say nothing), worst first
by the success metric, at most ``limit`` rows, then "... and N more"; the count line says how
many failures the agents reported as certain.
"""

from __future__ import annotations

import numpy as np

from agents.harness.results import (
    LABELS,
    METRIC_NAMES,
    SUCCESS_ADI_M,
    Results,
    success_column,
)

FAILURE_ROWS = 50
"""Most failures listed in ``summary.md``; the rest are counted."""


def failed_runs(res: Results, success_metric: str = "add") -> list[tuple[str, int]]:
    """(criterion, run index into ``res.runs``) of every run finished with the success metric
    >= 1 cm at the last touch, worst first (ties: report order of the agents, then run)."""
    col = success_column(success_metric)
    order = {c: i for i, c in enumerate(res.criteria)}
    out = []
    for c in res.criteria:
        last = res.data[c][col][:, -1]
        for i in np.flatnonzero(np.isfinite(last) & ~(last < SUCCESS_ADI_M)):
            out.append((c, int(i)))
    out.sort(key=lambda ci: (-res.data[ci[0]][col][ci[1], -1], order[ci[0]], ci[1]))
    return out


def _num(x: float, scale: float = 1.0) -> str:
    return "–" if not np.isfinite(x) else f"{scale * x:.1f}"


def _row(res: Results, c: str, i: int) -> str:
    d = res.data[c]
    seeds = res.seeds.get(c)
    seed = str(int(seeds[i])) if seeds is not None and seeds[i] >= 0 else "–"
    return (
        f"| {LABELS.get(c, c)} | {int(res.runs[i])} | {seed} | {_num(d['add_m'][i, -1], 1e3)} | "
        f"{_num(d['adi_m'][i, -1], 1e3)} | {_num(d['rot_err_deg'][i, -1])} | "
        f"{_num(d['rot_nees'][i, -1])} | {_sure(d['converged'][i, -1])} |"
    )


def _sure(flag: float) -> str:
    return "–" if not np.isfinite(flag) else ("yes" if flag > 0.5 else "no")


def _flag_counts(res: Results, failed: list[tuple[str, int]]) -> str:
    """ "Of the N failures of agents that say how sure they are, K said converged.", or ""."""
    flags = [res.data[c]["converged"][i, -1] for c, i in failed]
    told = [f for f in flags if np.isfinite(f)]
    if not told:
        return ""
    sure = int(sum(f > 0.5 for f in told))
    return (
        f" Of the {len(told)} failures of agents that say how sure they are, {sure} said "
        "converged (a wrong answer reported as certain) and the others said unsure."
    )


def failure_lines(
    res: Results, success_metric: str = "add", limit: int = FAILURE_ROWS
) -> list[str]:
    """Markdown lines of the failure list (see the module docstring); "none" when every
    finished run ends below 1 cm. ``limit`` (>= 0) bounds the rows."""
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 0:
        raise ValueError(f"limit must be an integer >= 0, got {limit!r}")
    failed = failed_runs(res, success_metric)  # ValueError on an unknown metric
    col, m = success_column(success_metric), METRIC_NAMES[success_metric]
    t_end = int(res.touches[-1])
    unfinished = sum(int(np.sum(~np.isfinite(res.data[c][col][:, -1]))) for c in res.criteria)
    lines = [
        f"Runs whose {m} at the last touch ({t_end}) is not below 1 cm, worst first; ADD, ADI in "
        "mm, rotation error modulo the object's symmetry in deg, rotation NEES (3 on average "
        "when the agent's covariance is consistent)."
    ]
    if unfinished:
        lines[0] += f" {unfinished} runs did not reach touch {t_end} and are not counted."
    lines.append("")
    if not failed:
        return lines + ["none", ""]
    per_agent = {c: sum(1 for f in failed if f[0] == c) for c in res.criteria}
    counts = ", ".join(f"{LABELS.get(c, c)} {n}" for c, n in per_agent.items() if n)
    lines += [f"{len(failed)} failures: {counts}.{_flag_counts(res, failed)}", ""]
    lines += [
        "| agent | run | seed | ADD, mm | ADI, mm | rotation error, deg | rotation NEES | sure? |",
        "|---|---|---|---|---|---|---|---|",
        *(_row(res, c, i) for c, i in failed[:limit]),
    ]
    if len(failed) > limit:
        lines.append(f"... and {len(failed) - limit} more.")
    return lines + [""]
