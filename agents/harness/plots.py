"""The paper's two figures from :class:`agents.harness.results.Results`, written atomically.

- :func:`plot_errors_vs_touches` (paper Fig. 2): position (m), rotation (deg) and ADI (m) vs
  touches, median and IQR band per criterion, the ICP baseline dashed;
- :func:`plot_adi_boxplots` (paper Fig. 3): ADI box plots per criterion at increasing touches.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from agents.harness.results import (
    CRITERIA_ORDER,
    LABELS,
    SUCCESS_ADI_M,
    Results,
    checkpoints,
    pooled_icp,
)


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
    icp = pooled_icp(res)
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
