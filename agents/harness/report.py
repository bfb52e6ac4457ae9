"""Paper-style report of a batch of rollouts: ``summary.md`` and the paper's figures.

Reads ``results.csv`` (columns :data:`agents.harness.rollout.CSV_COLUMNS`, one row per episode x
touch) and writes

- ``summary.md``: the task and the success metric (ADD < 1 cm for objects without symmetry,
  ADI = ADD-S < 1 cm for symmetric ones: the BOP convention, Hinterstoisser et al. 2012); the
  answer table (:func:`agents.harness.comparison.answer_table`: touches to 1 cm, success@15 and
  paired tests, by the success metric); for a free object that moved, how far and the success
  in those runs (:mod:`agents.harness.moved`); per agent, median [IQR] of ADD, ADI, rotation error
  (modulo the object's symmetry) and position error at touch checkpoints
  (:func:`agents.harness.tables.metric_table`); the ICP baseline on each agent's own touches
  (:func:`agents.harness.tables.icp_tables`); success rates, touches needed and timing, with the
  seed's ADI success beside the success metric's (:func:`agents.harness.tables.stats_table`);
  the paper's claims checked by stated rules (:mod:`agents.harness.claims`), only when the batch
  has a paper agent; and the runs that end above 1 cm (:mod:`agents.harness.failures`);
- ``plots/errors_vs_touches.png``, ``plots/adi_boxplots.png`` (the paper's Fig. 2 and 3) and,
  when the success metric is ADD, ``plots/add_boxplots.png`` (:mod:`agents.harness.plots`).

Errors are stored in SI units (m, deg for rotation); tables show mm and deg.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from agents.harness.claims import PAPER_CRITERIA, check_claims
from agents.harness.comparison import answer_table
from agents.harness.failures import failure_lines
from agents.harness.moved import moved_lines
from agents.harness.plots import plot_adi_boxplots, plot_error_boxplots, plot_errors_vs_touches
from agents.harness.results import LABELS, METRIC_NAMES, Results, load_results, success_column
from agents.harness.results_dir import write_text_atomic
from agents.harness.tables import deg, icp_tables, metric_table, mm, stats_table

_METRIC_TEXT = {
    "add": "ADD < 1 cm (the mean distance between the model points under the true and the "
    "estimated pose: the measure for an object without symmetry)",
    "adi": "ADI (ADD-S) < 1 cm (the mean distance from each model point under the estimate to "
    "the closest one under the truth: the measure for a symmetric object)",
}


def _value(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return "(" + ", ".join(_value(x) for x in v) + ")"
    return str(v)


def task_text(task: Mapping | None) -> str:
    """One sentence naming the task and its settings (``task``: a mapping with ``name`` and
    settings such as prior ranges, noise and tip radius, SI units; None if not recorded)."""
    if task is None:
        return "Task: not recorded."
    if not isinstance(task, Mapping):
        raise ValueError(f"task must be a mapping of its settings or None, got {task!r}")
    name = task.get("name")
    rest = ", ".join(f"{k} = {_value(v)}" for k, v in task.items() if k != "name")
    head = f"Task `{name}`" if name is not None else "Task (unnamed)"
    return f"{head}: {rest}." if rest else f"{head}."


def _intro(res: Results, diameter: float, n_random_touches: int, preset, success_metric, task):
    setup = f" Preset of the paper agents: `{preset}`." if preset else ""
    return (
        f"{len(res.criteria)} agents x {len(res.runs)} runs x {int(res.touches[-1])} touches; "
        f"object diameter {1000 * diameter:.1f} mm. {task_text(task)} Success means "
        f"{_METRIC_TEXT[success_metric]}, the BOP convention (Hinterstoisser et al. 2012); every "
        "success and touches-to-1-cm column names its metric, and the seed's ADI success is kept "
        f"beside it. For the paper agents the first {n_random_touches} touches are random, "
        "registration starts at the next one (the belief agents `mi`, `mi_random` use every "
        "touch from the first). Runs are paired: run r of every agent shares the true pose, the "
        "prior and the noise seed. The ICP baseline is fed each agent's own touches." + setup
    )


def summary_markdown(
    res: Results,
    diameter: float,
    n_random_touches: int = 3,
    preset: str | None = None,
    success_metric: str = "add",
    task: Mapping | None = None,
) -> str:
    """The text of ``summary.md`` for ``res`` (sections: see the module docstring).

    Args:
        res: the batch's results.
        diameter: object diameter (m), for the paper's 10 %-of-diameter success rate.
        n_random_touches: random touches before registration (timing medians skip them).
        preset: the paper agents' preset (:mod:`agents.config`), named in the text.
        success_metric: "add" (objects without symmetry) or "adi" (symmetric objects); the
            metric of every success rate, touch count, paired test and the failure list.
        task: the task's name and settings (:func:`task_text`), named in the first paragraph.
    """
    if not (math.isfinite(diameter) and diameter > 0):
        raise ValueError(f"diameter must be a positive length in m, got {diameter}")
    success_column(success_metric)  # ValueError on an unknown metric
    m = METRIC_NAMES[success_metric]
    out = [
        "# Rollout summary",
        "",
        _intro(res, diameter, n_random_touches, preset, success_metric, task),
        "",
        f"## Does choosing touches pay off? (success metric: {m} < 1 cm)",
        "",
        *answer_table(res, LABELS, success_metric),
        "",
        *moved_lines(res, success_metric),  # a free object that moved only
        "## ADD",
        "",
        *metric_table(res, "add_m", mm, "mm"),
        "## ADI (ADD-S)",
        "",
        *metric_table(res, "adi_m", mm, "mm"),
        "## Rotation error",
        "",
        "Rotation error modulo the object's symmetry (the smallest angle between the estimate "
        "and any pose equivalent to the truth under the symmetry).",
        "",
        *metric_table(res, "rot_err_deg", deg, "deg"),
        "## Position error",
        "",
        *metric_table(res, "pos_err_m", mm, "mm"),
        "## ICP baseline on each agent's touches",
        "",
        *icp_tables(res, success_metric),
        f"## Success, touches needed and timing (success metric: {m} < 1 cm)",
        "",
        f"Decision and update times are medians over touches > {n_random_touches}.",
        "",
        *stats_table(res, diameter, n_random_touches, success_metric),
    ]
    if any(c in PAPER_CRITERIA for c in res.criteria):
        out += ["## The paper's claims on this run", "", check_claims(res), ""]
    out += [f"## Failures: runs that end with {m} above 1 cm", ""]
    out += failure_lines(res, success_metric)
    return "\n".join(out)


def write_report(
    out_dir: str | Path,
    diameter: float,
    n_random_touches: int = 3,
    preset: str | None = None,
    note: str = "",
    success_metric: str = "add",
    task: Mapping | None = None,
) -> Results:
    """Write ``summary.md`` and ``plots/*.png`` under ``out_dir`` from ``out_dir/results.csv``,
    each to a temporary file renamed over the target.

    Args:
        out_dir: batch output folder holding ``results.csv``.
        diameter: object diameter (m), for the 10 %-of-diameter success rate.
        n_random_touches: random touches before registration (timing medians skip them).
        preset: the paper agents' preset, named in the summary.
        note: a paragraph put under the summary's title (e.g. that the batch was interrupted).
        success_metric: "add" (objects without symmetry) or "adi" (symmetric ones); ValueError
            otherwise.
        task: the task's name and settings, named in the summary's first paragraph (or None).

    Returns:
        the loaded :class:`Results`.
    """
    out = Path(out_dir)
    success_column(success_metric)  # fail before reading anything
    res = load_results(out / "results.csv")
    text = summary_markdown(res, diameter, n_random_touches, preset, success_metric, task)
    if note:
        title, rest = text.split("\n", 1)
        text = f"{title}\n\n{note}\n{rest}"
    write_text_atomic(out / "summary.md", text)
    plots = out / "plots"
    plot_errors_vs_touches(res, plots / "errors_vs_touches.png", n_random_touches, success_metric)
    plot_adi_boxplots(res, plots / "adi_boxplots.png")
    if success_metric == "add":
        plot_error_boxplots(res, plots / "add_boxplots.png", "add_m")
    return res
