"""Paper-style report of a batch of rollouts: ``summary.md`` and the paper's two figures.

Reads ``results.csv`` (columns :data:`agents.harness.rollout.CSV_COLUMNS`, one row per episode x
touch) and writes

- ``summary.md``: per criterion, median [IQR] of ADI, position and rotation error at touch
  checkpoints (5/10/15/20/30, those <= the episode length), success rates at touch 15, touches
  needed to reach ADI < 1 cm, median decision and update times, an ICP baseline row, and a
  generated paragraph that checks the paper's claims (§III) against these numbers with a stated
  rule each (:mod:`agents.harness.claims`);
- ``plots/errors_vs_touches.png`` and ``plots/adi_boxplots.png``: the paper's Fig. 2 and 3
  (:mod:`agents.harness.plots`).

Errors are stored in SI units (m, deg for rotation); tables show mm and deg.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agents.harness.claims import check_claims
from agents.harness.comparison import answer_table
from agents.harness.plots import plot_adi_boxplots, plot_errors_vs_touches
from agents.harness.results import (
    LABELS,
    SUCCESS_ADI_M,
    SUCCESS_TOUCH,
    Results,
    checkpoints,
    load_results,
    pooled_icp,
    touches_to_reach,
)
from agents.harness.results_dir import write_text_atomic


def _mm(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{1000 * x:.1f}"


def _deg(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{x:.1f}"


def _median_iqr(x: np.ndarray, fmt) -> str:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "–"
    q25, q50, q75 = np.percentile(x, [25, 50, 75])
    return f"{fmt(q50)} [{fmt(q25)}–{fmt(q75)}]"


def _metric_table(res: Results, metric: str, icp_metric: str, fmt, unit: str) -> list[str]:
    cps = checkpoints(int(res.touches[-1]))
    head = "| criterion | " + " | ".join(f"{t} touches" for t in cps) + " |"
    lines = [head, "|---" * (len(cps) + 1) + "|"]
    for c in res.criteria:
        cells = [_median_iqr(res.at(c, metric, t), fmt) for t in cps]
        lines.append(f"| {LABELS.get(c, c)} | " + " | ".join(cells) + " |")
    icp = pooled_icp(res)[icp_metric]
    idx = [int(np.searchsorted(res.touches, t)) for t in cps]
    cells = [_median_iqr(icp[:, i], fmt) for i in idx]
    lines.append("| ICP baseline (same touches, all episodes) | " + " | ".join(cells) + " |")
    return [f"Median [IQR], {unit}:", "", *lines, ""]


def _stats_table(res: Results, diameter: float, n_random_touches: int) -> list[str]:
    t_succ = min(SUCCESS_TOUCH, int(res.touches[-1]))
    lines = [
        f"| criterion | runs | success@{t_succ} (ADI < 1 cm) | success@{t_succ} (ADI < 10 % diam.)"
        " | touches to ADI < 1 cm (median) | decide ms (median) | update ms (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    registered = res.touches > n_random_touches
    for c in res.criteria:
        adi = res.at(c, "adi_m", t_succ)
        done = np.isfinite(adi)
        s_cm = np.mean(adi[done] < SUCCESS_ADI_M) if done.any() else np.nan
        s_d = np.mean(adi[done] < 0.1 * diameter) if done.any() else np.nan
        reach = touches_to_reach(res.data[c]["adi_m"], res.touches, SUCCESS_ADI_M)
        med = float(np.median(reach)) if reach.size else np.inf
        reach_s = f"{med:.0f}" if np.isfinite(med) else f"> {int(res.touches[-1])}"
        dec = np.nanmedian(res.data[c]["decide_ms"][:, registered]) if registered.any() else np.nan
        upd = np.nanmedian(res.data[c]["update_ms"][:, registered]) if registered.any() else np.nan
        lines.append(
            f"| {LABELS.get(c, c)} | {int(done.sum())} | {100 * s_cm:.0f} % | {100 * s_d:.0f} % | "
            f"{reach_s} | {dec:.2f} | {upd:.2f} |"
        )
    return lines + [""]


def summary_markdown(
    res: Results, diameter: float, n_random_touches: int = 3, preset: str | None = None
) -> str:
    """The text of ``summary.md`` for ``res``; ``diameter`` (m) is the object diameter,
    ``preset`` the paper agents' preset (:mod:`agents.config`), named in the text."""
    if not (math.isfinite(diameter) and diameter > 0):
        raise ValueError(f"diameter must be a positive length in m, got {diameter}")
    n_runs, n_touches = len(res.runs), int(res.touches[-1])
    setup = f"Preset of the paper agents: `{preset}`. " if preset else ""
    out = [
        "# Rollout summary",
        "",
        f"{len(res.criteria)} criteria x {n_runs} runs x {n_touches} touches; object diameter "
        f"{1000 * diameter:.1f} mm; for the paper agents the first {n_random_touches} touches are "
        "random, registration starts at the next one (the belief agents `mi`, `mi_random` use "
        "every touch from the first). Runs are paired: run r of every criterion shares the true "
        f"pose, the prior and the noise seed. The ICP baseline is fed the same touches as TIQF. "
        f"{setup}",
        "",
        "## Does choosing touches pay off?",
        "",
        *answer_table(res, LABELS),
        "",
        "## ADI (ADD-S)",
        "",
        *_metric_table(res, "adi_m", "icp_adi_m", _mm, "mm"),
        "## Position error",
        "",
        *_metric_table(res, "pos_err_m", "icp_pos_err_m", _mm, "mm"),
        "## Rotation error",
        "",
        *_metric_table(res, "rot_err_deg", "icp_rot_err_deg", _deg, "deg"),
        "## Success, touches needed and timing",
        "",
        f"Decision and update times are medians over touches > {n_random_touches}.",
        "",
        *_stats_table(res, diameter, n_random_touches),
        "## The paper's claims on this run",
        "",
        check_claims(res),
        "",
    ]
    return "\n".join(out)


def write_report(
    out_dir: str | Path,
    diameter: float,
    n_random_touches: int = 3,
    preset: str | None = None,
    note: str = "",
) -> Results:
    """Write ``summary.md`` and ``plots/*.png`` under ``out_dir`` from ``out_dir/results.csv``,
    each to a temporary file renamed over the target.

    Args:
        out_dir: batch output folder holding ``results.csv``.
        diameter: object diameter (m), for the 10 %-of-diameter success rate.
        n_random_touches: random touches before registration (timing medians skip them).
        preset: the paper agents' preset, named in the summary.
        note: a paragraph put under the summary's title (e.g. that the batch was interrupted).

    Returns:
        the loaded :class:`Results`.
    """
    out = Path(out_dir)
    res = load_results(out / "results.csv")
    text = summary_markdown(res, diameter, n_random_touches, preset)
    if note:
        title, rest = text.split("\n", 1)
        text = f"{title}\n\n{note}\n{rest}"
    write_text_atomic(out / "summary.md", text)
    plot_errors_vs_touches(res, out / "plots" / "errors_vs_touches.png", n_random_touches)
    plot_adi_boxplots(res, out / "plots" / "adi_boxplots.png")
    return res
