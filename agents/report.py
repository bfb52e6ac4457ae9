"""Paper-style report of a batch of rollouts: ``summary.md`` and the paper's two figures.

Reads ``results.csv`` (columns :data:`agents.rollout.CSV_COLUMNS`, one row per episode x touch) and
writes

- ``summary.md``: per criterion, median [IQR] of ADI, position and rotation error at touch
  checkpoints (5/10/15/20/30, those <= the episode length), success rates at touch 15, touches
  needed to reach ADI < 1 cm, median decision and update times, an ICP baseline row, and a
  generated paragraph that checks the paper's claims (§III) against these numbers with a stated
  rule each (:mod:`agents.claims`);
- ``plots/errors_vs_touches.png`` (paper Fig. 2): position (m), rotation (deg) and ADI (m) vs
  touches, mean +- std band per criterion, the ICP baseline dashed;
- ``plots/adi_boxplots.png`` (paper Fig. 3): ADI box plots per criterion at increasing touches.

Errors are stored in SI units (m, deg for rotation); tables show mm and deg.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents import AGENT_NAMES
from agents.claims import SUCCESS_ADI_M, check_claims
from agents.comparison import answer_table
from agents.results_dir import write_text_atomic
from agents.rollout import CSV_COLUMNS

CHECKPOINTS = (5, 10, 15, 20, 30)
"""Touch counts at which the tables and box plots report the error distribution."""

SUCCESS_TOUCH = 15
"""Touch count at which success rates are reported (the paper's ~15 touches)."""

CRITERIA_ORDER = AGENT_NAMES
"""Canonical order (and colour index) of the criteria in tables and plots."""

LABELS = {
    "kl": "KL",
    "renyi": "Rényi (α=0.3)",
    "fisher": "Fisher",
    "bhattacharyya": "Bhattacharyya",
    "wasserstein": "Wasserstein",
    "eig": "EIG",
    "random": "random",
    "mi": "MI (belief)",
    "mi_random": "random (belief)",
}

METRICS = ("pos_err_m", "rot_err_deg", "add_m", "adi_m", "decide_ms", "update_ms", "rot_nees")
ICP_METRICS = ("icp_pos_err_m", "icp_rot_err_deg", "icp_adi_m")


@dataclass
class Results:
    """Per-criterion error arrays, shape (runs, touches), NaN where a run did not finish.

    Attributes:
        criteria: criterion names in report order.
        touches: (T,) touch counts 1..T present in the CSV.
        runs: (R,) run indices present.
        data: ``data[criterion][metric]`` -> (R, T) float array for every metric in
            :data:`METRICS` and :data:`ICP_METRICS`.
    """

    criteria: list[str]
    touches: np.ndarray
    runs: np.ndarray
    data: dict[str, dict[str, np.ndarray]]

    def at(self, criterion: str, metric: str, touch: int) -> np.ndarray:
        """(R,) values of ``metric`` at touch count ``touch`` (NaN for missing runs)."""
        idx = np.searchsorted(self.touches, touch)
        if idx >= len(self.touches) or self.touches[idx] != touch:
            raise ValueError(f"touch {touch} not in results (touches 1..{self.touches[-1]})")
        return self.data[criterion][metric][:, idx]


def load_results(csv_path: str | Path) -> Results:
    """Read ``results.csv`` into :class:`Results`; ValueError on a wrong header or no rows."""
    path = Path(csv_path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != CSV_COLUMNS:
            raise ValueError(f"{path}: header {reader.fieldnames} != expected {list(CSV_COLUMNS)}")
        rows = list(reader)
    if not rows:
        raise ValueError(f"{path}: no data rows")
    names = {r["criterion"] for r in rows}
    criteria = [c for c in CRITERIA_ORDER if c in names] + sorted(names - set(CRITERIA_ORDER))
    runs = np.array(sorted({int(r["run"]) for r in rows}))
    touches = np.array(sorted({int(r["touch"]) for r in rows}))
    shape = (len(runs), len(touches))
    data = {c: {m: np.full(shape, np.nan) for m in METRICS + ICP_METRICS} for c in criteria}
    run_idx = {int(r): i for i, r in enumerate(runs)}
    touch_idx = {int(t): i for i, t in enumerate(touches)}
    for r in rows:
        cell = (run_idx[int(r["run"])], touch_idx[int(r["touch"])])
        for m in METRICS + ICP_METRICS:
            data[r["criterion"]][m][cell] = float(r[m])
    return Results(criteria=criteria, touches=touches, runs=runs, data=data)


def checkpoints(max_touch: int) -> list[int]:
    """Checkpoints <= ``max_touch`` from :data:`CHECKPOINTS`, plus ``max_touch`` itself."""
    pts = [c for c in CHECKPOINTS if c <= max_touch]
    return pts if pts and pts[-1] == max_touch else [*pts, max_touch]


def touches_to_reach(adi: np.ndarray, touches: np.ndarray, threshold: float) -> np.ndarray:
    """(R,) first touch count with ADI < ``threshold`` per run; inf if never reached."""
    below = adi < threshold
    first = np.where(below.any(axis=1), touches[np.argmax(below, axis=1)], np.inf)
    return first.astype(float)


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


def _pooled_icp(res: Results) -> dict[str, np.ndarray]:
    """ICP baseline pooled over every episode of every criterion: metric -> (N, T)."""
    return {m: np.concatenate([res.data[c][m] for c in res.criteria], axis=0) for m in ICP_METRICS}


def _metric_table(res: Results, metric: str, icp_metric: str, fmt, unit: str) -> list[str]:
    cps = checkpoints(int(res.touches[-1]))
    head = "| criterion | " + " | ".join(f"{t} touches" for t in cps) + " |"
    lines = [head, "|---" * (len(cps) + 1) + "|"]
    for c in res.criteria:
        cells = [_median_iqr(res.at(c, metric, t), fmt) for t in cps]
        lines.append(f"| {LABELS.get(c, c)} | " + " | ".join(cells) + " |")
    icp = _pooled_icp(res)[icp_metric]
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


def _plot_labels(res: Results) -> dict[str, str]:
    """Legend labels; a criterion whose errors equal an earlier one's in every run and touch is
    labelled "X (= Y)", since its curve lies exactly under Y's."""
    labels = {}
    for i, c in enumerate(res.criteria):
        label = LABELS.get(c, c)
        for prev in res.criteria[:i]:
            if all(
                np.array_equal(res.data[c][m], res.data[prev][m], equal_nan=True)
                for m in ("pos_err_m", "rot_err_deg", "adi_m")
            ):
                label += f" (= {LABELS.get(prev, prev)})"
                break
        labels[c] = label
    return labels


def _colors(criteria: list[str]) -> dict[str, tuple]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    extra = [c for c in criteria if c not in CRITERIA_ORDER]
    colors = {
        c: cmap(CRITERIA_ORDER.index(c) if c in CRITERIA_ORDER else 7 + extra.index(c) % 3)
        for c in criteria
    }
    if "mi" in colors:
        colors["mi"] = (0.0, 0.0, 0.0, 1.0)  # the answer's agent: black, beside the dashed ICP
    return colors


def _plain_log_ticks(ax) -> None:
    """Log y axis with tick labels as plain numbers (0.005, 0.01, 0.02) instead of 10^x."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: ""))


def plot_errors_vs_touches(res: Results, path: str | Path, n_random_touches: int = 3) -> Path:
    """Paper Fig. 2: three panels (position mm, rotation deg, ADI mm) vs touches, the median
    with its IQR band per criterion (medians: a few diverged runs do not hide the typical one).

    The touches before the paper agents' registration (``n_random_touches``) are shaded grey.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors, labels = _colors(res.criteria), _plot_labels(res)
    panels = (
        ("pos_err_m", "icp_pos_err_m", "position error (mm)", 1e3),
        ("rot_err_deg", "icp_rot_err_deg", "rotation error (deg)", 1.0),
        ("adi_m", "icp_adi_m", "ADI (mm)", 1e3),
    )
    icp = _pooled_icp(res)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    t = res.touches
    for ax, (metric, icp_metric, ylabel, scale) in zip(axes, panels, strict=True):
        for c in res.criteria:
            q25, q50, q75 = scale * np.nanpercentile(res.data[c][metric], [25, 50, 75], axis=0)
            ax.plot(t, q50, color=colors[c], lw=1.8, label=labels[c])
            ax.fill_between(t, q25, q75, color=colors[c], alpha=0.08, lw=0)
        ax.plot(t, scale * np.nanmedian(icp[icp_metric], axis=0), "k--", lw=1.5,
                label="ICP baseline")  # fmt: skip
        if metric == "adi_m":
            ax.axhline(1e3 * SUCCESS_ADI_M, color="grey", ls=":", lw=1.2, label="1 cm")
        if n_random_touches > 0:
            ax.axvspan(t[0], n_random_touches + 0.5, color="0.85", alpha=0.5, lw=0)
        ax.set_xlabel("touches")
        ax.set_ylabel(ylabel)
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    h2, l2 = axes[2].get_legend_handles_labels()
    handles.append(h2[l2.index("1 cm")])
    labels.append("1 cm")
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6),
               frameon=False)  # fmt: skip
    fig.suptitle(
        f"Pose error vs touches, median and IQR over {len(res.runs)} runs (grey: the "
        f"{n_random_touches} random touches before the paper agents register)"
    )
    return _save(fig, path)


def plot_adi_boxplots(res: Results, path: str | Path) -> Path:
    """Paper Fig. 3: ADI box plots, one group per touch checkpoint, one box per criterion."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors, labels = _colors(res.criteria), _plot_labels(res)
    cps = checkpoints(int(res.touches[-1]))
    n = len(res.criteria)
    width = 0.8 / n
    fig, ax = plt.subplots(figsize=(max(7.0, 0.3 * n * len(cps) + 2.5), 5.0))
    for j, c in enumerate(res.criteria):
        data = [1e3 * v[np.isfinite(v)] for v in (res.at(c, "adi_m", t) for t in cps)]
        pos = np.arange(len(cps)) + (j - (n - 1) / 2) * width
        bp = ax.boxplot(data, positions=pos, widths=0.9 * width, patch_artist=True, showfliers=True)
        for box in bp["boxes"]:
            box.set(facecolor=colors[c], alpha=0.75, edgecolor="black", linewidth=0.8)
        for med in bp["medians"]:
            med.set(color="black", linewidth=1.2)
        for fl in bp["fliers"]:
            fl.set(marker=".", markeredgecolor=colors[c], markersize=5)
        ax.plot([], [], "s", color=colors[c], markersize=9, label=labels[c])
    ax.axhline(1e3 * SUCCESS_ADI_M, color="grey", ls=":", lw=1.2, label="1 cm")
    ax.set_xticks(np.arange(len(cps)), [str(t) for t in cps])
    ax.set_xlim(-0.5, len(cps) - 0.5)
    _plain_log_ticks(ax)
    ax.set_xlabel("touches")
    ax.set_ylabel("ADI (mm)")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(f"ADI per criterion at increasing touches ({len(res.runs)} runs, log scale)")
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    """Save ``fig`` to a temporary file beside ``path``, then rename it over ``path``."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path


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
