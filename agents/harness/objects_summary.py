"""The summary of a several-object run (``out/summary.md``): each object's answer table, then
the objects pooled, one row per agent over every object's runs (:func:`objects_markdown`).

Each object is measured by its own success metric M (ADD, or ADD-S for a symmetric object), as
in its answer table (:func:`agents.harness.comparison.answer_table`). Per agent present for
every object, over all their runs:

* success@15 (M < 1 cm at touch 15) with its 95 % Wilson score interval
  (:func:`agents.harness.comparison.success_interval`), and the lowest and highest object;
* touches until M stays below 1 cm: the censored mean (a run that never does counts as T + 1).

And for ``mi`` against each baseline present (:data:`agents.harness.comparison.BASELINES`): the
runs it wins and loses (M < 1 cm at touch 15 in one of the pair and not the other; run r is the
same true pose, prior and noise for both) with a two-sided sign test, and the two-sided Wilcoxon
signed-rank test of the paired touches to stay.

The interval treats the pooled runs as one sample of independent runs. With as many runs per
object, the pooled rate is the mean of the objects' rates, and the binomial variance of the
pooled rate is at least that of the objects' mean (the objects' own rates differ), so the
interval is, if anything, too wide.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from agents.harness.comparison import (
    ANSWER_TOUCH,
    BASELINES,
    agent_stats,
    answer_table,
    format_p,
    paired_test,
    success_cell,
)
from agents.harness.results import METRIC_NAMES, SUCCESS_ADI_M, Results, success_column


def _pooled(stats: list[dict], t_end: int) -> dict:
    ok = [s["successes"] for s in stats]
    done = [s["finished"] for s in stats]
    stay = np.concatenate([np.where(np.isfinite(s["stay"]), s["stay"], t_end + 1) for s in stats])
    return {"ok": ok, "done": done, "stay": stay, "hit": _hits(stats)}


def _hits(stats: list[dict]) -> np.ndarray:
    """(R,) 1 = M < 1 cm at touch 15, 0 = not, NaN = the run did not reach it."""
    parts = []
    for s in stats:
        err = s["err_answer"]
        parts.append(np.where(np.isfinite(err), (err < SUCCESS_ADI_M).astype(float), np.nan))
    return np.concatenate(parts)


def pooled_table(
    results: dict[str, Results], labels: dict[str, str], metrics: dict[str, str]
) -> list[str]:
    """Markdown lines: the pooled row of every agent present for every object, and ``mi``'s
    paired tests against the baselines present.

    Args:
        results: an object's name -> its :class:`Results` (one batch each, the same seeds and
            touches).
        labels: agent name -> table label.
        metrics: an object's name -> its success metric ("add" or "adi"); "add" when left out.
    """
    names = list(results)
    first = results[names[0]].criteria
    agents = [c for c in first if all(c in r.criteria for r in results.values())]
    t_end = min(int(r.touches[-1]) for r in results.values())
    t_ans = min(ANSWER_TOUCH, t_end)
    per = {c: [agent_stats(results[n], c, metrics.get(n, "add")) for n in names] for c in agents}
    pooled = {c: _pooled(per[c], t_end) for c in agents}
    used = sorted({METRIC_NAMES[metrics.get(n, "add")] for n in names})
    lines = [
        f"{len(names)} objects, each by its own success metric ({' or '.join(used)}).",
        "",
        f"| agent | runs | success@{t_ans} [95 % CI] | lowest / highest object | touches to stay "
        "below 1 cm: mean |",
        "|---|---|---|---|---|",
    ]
    for c in agents:
        p = pooled[c]
        rates = [k / n for k, n in zip(p["ok"], p["done"], strict=True) if n]
        span = f"{100 * min(rates):.0f} / {100 * max(rates):.0f} %" if rates else "–"
        runs, cell = sum(p["done"]), success_cell(sum(p["ok"]), sum(p["done"]))
        stay = f"{np.mean(p['stay']):.2f}"
        lines.append(f"| {labels.get(c, c)} | {runs} | {cell} | {span} | {stay} |")
    if "mi" in pooled:
        lines += ["", *_tests(pooled, labels, t_ans, t_end)]
    return lines + [""]


def _tests(pooled: dict, labels: dict[str, str], t_ans: int, t_end: int) -> list[str]:
    mi = pooled["mi"]
    lines = [
        f"Paired over all objects, `mi` against each baseline: runs won / lost at touch {t_ans} "
        f"(two-sided sign test) and touches to stay (mi − baseline, median; two-sided Wilcoxon; "
        f"never = {t_end + 1}):",
        "",
        "| baseline | runs won / lost | p | touches to stay: median difference | p | pairs |",
        "|---|---|---|---|---|---|",
    ]
    for b in BASELINES:
        if b not in pooled:
            continue
        a, o = mi["hit"], pooled[b]["hit"]
        both = np.isfinite(a) & np.isfinite(o)
        won = int(np.sum((a == 1) & (o == 0) & both))
        lost = int(np.sum((a == 0) & (o == 1) & both))
        p_sign = binomtest(won, won + lost).pvalue if won + lost else float("nan")
        d, p_stay, n = paired_test(mi["stay"], pooled[b]["stay"])
        lines.append(
            f"| {labels.get(b, b)} | {won} / {lost} | {format_p(p_sign)} | {d:+.1f} | "
            f"{format_p(p_stay)} | {n} |"
        )
    return lines


def objects_markdown(
    results: dict[str, Results],
    labels: dict[str, str],
    metrics: dict[str, str] | None = None,
    extra: dict[str, list[str]] | None = None,
) -> str:
    """Markdown of the answer table of each object, each by its own success metric, then (for
    more than one object) the objects pooled (:func:`pooled_table`).

    Args:
        results: an object's name -> its :class:`agents.harness.results.Results` (one batch
            each, the same seeds).
        labels: agent name -> table label.
        metrics: an object's name -> its success metric ("add" or "adi", from the object's
            symmetry); an object left out is measured by "add". A name not in ``results`` or an
            unknown metric raises ValueError.
        extra: an object's name -> markdown lines put after its table (e.g. a free object's
            :func:`agents.harness.moved.moved_lines`); none for an object left out.
    """
    metrics, extra = dict(metrics or {}), dict(extra or {})
    unknown = sorted(set(metrics) - set(results))
    if unknown:
        raise ValueError(f"metrics names objects {unknown} not in results {sorted(results)}")
    out = ["# Active touches on several objects", ""]
    for name, res in results.items():
        metric = metrics.get(name, "add")
        success_column(metric)
        n = len(res.runs)
        out += [
            f"## {name} ({n} paired runs x {int(res.touches[-1])} touches; success metric "
            f"{METRIC_NAMES[metric]})",
            "",
        ]
        out += answer_table(res, labels, metric) + [""]
        out += extra.get(name, [])
    if len(results) > 1:
        out += ["## All objects pooled", "", *pooled_table(results, labels, metrics)]
    return "\n".join(out)


def write_objects_summary(
    out_dir: str | Path, tables: dict[str, Results], metrics: dict[str, str]
) -> None:
    """Write ``out_dir/summary.md``: :func:`objects_markdown` of ``tables`` (an object's name ->
    its :class:`Results`) by ``metrics``, with each free object's movement
    (:func:`agents.harness.moved.moved_lines`) after its table."""
    from agents.harness.moved import moved_lines
    from agents.harness.results import LABELS
    from agents.harness.results_dir import write_text_atomic

    moved = {n: moved_lines(tables[n], metrics[n]) for n in tables}  # a free object's
    text = objects_markdown(tables, LABELS, metrics, moved)
    write_text_atomic(Path(out_dir) / "summary.md", text)
