"""The answer a batch exists for: does choosing touches pay off? Touches to 1 cm and paired tests.

Everything is measured by the batch's success metric M (:data:`agents.harness.results.
SUCCESS_METRICS`: ADD for objects without symmetry, ADI = ADD-S for symmetric ones), and every
column header names it. For every agent of a batch (:class:`agents.harness.results.Results`),
over the paired runs:

* touches to M < 1 cm, two ways: the *first* touch at which M is below 1 cm, and the touch from
  which it *stays* below 1 cm to the end of the episode (a lucky early estimate can cross once and
  leave again). These counts are censored at the episode length T: a run that never gets there
  only tells that it needs more than T touches. The means count such a run as T + 1 (a lower
  bound of the true mean, stated in the table); the median is printed "> T" when at least half
  of the runs never got there (:func:`median_touches`), since it is then one of the unknown counts;
* success@15 (M < 1 cm at touch 15, over the runs that reached touch 15) with its 95 % Wilson
  score interval (:func:`success_interval`: the spread from the draw of runs alone),
  and the median [IQR] of M at touch 15, mm;
* paired tests (same true pose, prior and noise in run r of every agent): the Wilcoxon
  signed-rank test of M at touch 10 and of the touches-to-stay between ``mi`` and each
  baseline present (:data:`BASELINES`), two-sided, with the median of the paired differences.

The ``prior`` agent touches nothing: its estimate is the prior pose throughout, so every other
row's lead over it is what touching adds.

:func:`agents.harness.objects_summary.objects_markdown` puts the answer tables of several objects
(one batch each) side by side, and pools them.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import binomtest, wilcoxon

from agents.harness.results import (
    METRIC_NAMES,
    SUCCESS_ADI_M,
    Results,
    success_column,
    touches_to_reach,
)

ANSWER_TOUCH = 15
"""Touch at which success and the error are reported in the answer table."""

TEST_TOUCH = 10
"""Touch at which the paired error test is run."""

BASELINES = ("prior", "random", "mi_random", "kl")
"""What ``mi`` is tested against, when present: ``prior`` (no touch: what touching adds),
``random`` (today's baseline), ``mi_random`` (random touches with the same belief: what the
*choice* of touch gives), ``kl`` (the paper)."""


def touches_to_stay(err: np.ndarray, touches: np.ndarray, threshold: float) -> np.ndarray:
    """(R,) first touch from which ``err`` stays below ``threshold`` to the end; inf if never.

    Args:
        err: (R, T) error per run and touch (m; NaN counts as above). touches: (T,) touch
            counts. threshold: m.
    """
    above = ~(err < threshold)  # NaN counts as above
    last_above = np.where(above.any(axis=1), above.shape[1] - 1 - np.argmax(above[:, ::-1], 1), -1)
    out = np.full(len(err), np.inf)
    ok = last_above < above.shape[1] - 1
    out[ok] = touches[last_above[ok] + 1]
    return out


def censored_mean(x: np.ndarray, cap: int) -> float:
    """Mean of touch counts ``x`` (R,) with a never-reached run (inf) counted as ``cap`` + 1:
    a lower bound of the true mean when some runs never got there."""
    return float(np.mean(np.where(np.isfinite(x), x, cap + 1)))


def median_touches(x: np.ndarray, cap: int) -> str:
    """Median of touch counts ``x`` (R,), inf = never within ``cap`` touches, as text.

    The median is a number only when more than half of the runs got there (it is then set by
    counts that are known); otherwise at least half of the runs needed more than ``cap`` touches
    and it reads "> cap" (e.g. [3, 4, 12, inf, inf, inf] with cap 15: "> 15"); "–" if empty.
    """
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return "–"
    finite = np.isfinite(x)
    if 2 * int(finite.sum()) <= x.size:
        return f"> {cap}"
    return f"{float(np.median(x)):g}"  # inf sorts last; both middle values are finite here


def fmt_touches(x: np.ndarray, cap: int) -> str:
    """Censored "mean / median (k never)" of touch counts ``x`` (R,), over ``cap`` touches."""
    never = int(np.sum(~np.isfinite(x)))
    tail = f" ({never} never)" if never else ""
    return f"{censored_mean(x, cap):.1f} / {median_touches(x, cap)}{tail}"


def success_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval (fractions) of a success rate: ``k`` successes in ``n``
    independent runs, at confidence ``level``; (NaN, NaN) when ``n`` = 0. It stays inside [0, 1]
    and is not empty at k = 0 or k = n (30 of 30 runs: [0.886, 1])."""
    if n == 0:
        return float("nan"), float("nan")
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def success_cell(k: int, n: int) -> str:
    """ "57 % [39–73]": the success rate ``k`` / ``n`` and its 95 % Wilson interval, in percent;
    "–" when ``n`` = 0."""
    if n == 0:
        return "–"
    lo, hi = success_interval(k, n)
    return f"{100 * k / n:.0f} % [{100 * lo:.0f}–{100 * hi:.0f}]"


def agent_stats(res: Results, criterion: str, success_metric: str = "add") -> dict:
    """Per-run arrays and summary numbers of one agent by ``success_metric`` ("add"/"adi").

    Returns a dict: ``first``, ``stay`` (R,) touch counts (inf: never), ``err_answer``,
    ``err_test`` (R,) the metric (m) at touches 15 and 10 (or the last), ``success`` fraction of
    the runs finished at touch 15 with the metric < 1 cm, ``successes`` and ``finished`` those two
    counts, ``mean_first``, ``mean_stay`` censored means (never = T + 1).
    """
    col = success_column(success_metric)
    t_end = int(res.touches[-1])
    err = res.data[criterion][col]
    first = touches_to_reach(err, res.touches, SUCCESS_ADI_M)
    stay = touches_to_stay(err, res.touches, SUCCESS_ADI_M)
    at = res.at(criterion, col, min(ANSWER_TOUCH, t_end))
    done = np.isfinite(at)
    return {
        "first": first,
        "stay": stay,
        "err_answer": at,
        "err_test": res.at(criterion, col, min(TEST_TOUCH, t_end)),
        "success": float(np.mean(at[done] < SUCCESS_ADI_M)) if done.any() else float("nan"),
        "successes": int(np.sum(at[done] < SUCCESS_ADI_M)),
        "finished": int(done.sum()),
        "mean_first": censored_mean(first, t_end),
        "mean_stay": censored_mean(stay, t_end),
    }


def paired_test(a: np.ndarray, b: np.ndarray) -> tuple[float, float, int]:
    """(median of a − b, two-sided Wilcoxon signed-rank p, pairs) over runs finite in both;
    p = NaN with fewer than 6 informative pairs, or when every difference is zero."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    if np.count_nonzero(d) < 6:
        return (float(np.median(d)) if d.size else float("nan")), float("nan"), int(ok.sum())
    return float(np.median(d)), float(wilcoxon(a[ok], b[ok]).pvalue), int(ok.sum())


def _mm_iqr(x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "–"
    q25, q50, q75 = 1e3 * np.percentile(x, [25, 50, 75])
    return f"{q50:.1f} [{q25:.1f}–{q75:.1f}]"


def answer_table(res: Results, labels: dict[str, str], success_metric: str = "add") -> list[str]:
    """Markdown lines: one row per agent (touches to 1 cm, success, error at touch 15, all by
    ``success_metric``), the censoring and ``prior`` notes, and the paired tests of ``mi``."""
    success_column(success_metric)  # ValueError on an unknown metric
    m = METRIC_NAMES[success_metric]
    t_end = int(res.touches[-1])
    t_ans = min(ANSWER_TOUCH, t_end)
    stats = {c: agent_stats(res, c, success_metric) for c in res.criteria}
    lines = [
        f"| agent | runs | touches to {m} < 1 cm, first: mean / median | stays below: mean / "
        f"median | success@{t_ans} ({m} < 1 cm) [95 % CI] | {m}@{t_ans} median [IQR], mm |",
        "|---|---|---|---|---|---|",
    ]
    for c, s in stats.items():
        lines.append(
            f"| {labels.get(c, c)} | {len(s['first'])} | {fmt_touches(s['first'], t_end)} | "
            f"{fmt_touches(s['stay'], t_end)} | {success_cell(s['successes'], s['finished'])} | "
            f"{_mm_iqr(s['err_answer'])} |"
        )
    lines += [
        "",
        f"A run that never gets below 1 cm counts as {t_end + 1} touches in the means (so a mean "
        f'is a lower bound); a median reads "> {t_end}" when at least half of the runs never got '
        f"there within {t_end} touches. The range after each success rate is its 95 % Wilson "
        "score interval over the runs: the spread from the draw of runs alone (at 30 runs, 90 % "
        "reads [74–97]).",
    ]
    if "prior" in stats:
        lines += [
            "",
            f"The {labels.get('prior', 'prior')} row is the prior pose itself, never updated: "
            "the other rows' lead over it is what touching adds.",
        ]
    if "mi" in stats:
        lines += ["", *_test_lines(stats, labels, min(TEST_TOUCH, t_end), t_end, m)]
    return lines


def _test_lines(stats: dict, labels: dict[str, str], t_test: int, t_end: int, m: str) -> list[str]:
    mi = stats["mi"]
    lines = [
        "Paired tests of `mi` against each baseline (Wilcoxon signed-rank, two-sided; "
        "difference = mi − baseline, negative favours mi; a run that never stays below 1 cm "
        f"counts as {t_end + 1} touches):",
        "",
        f"| baseline | {m}@{t_test}: median difference, mm | p | touches to stay below "
        f"{m} < 1 cm: median difference | p | pairs |",
        "|---|---|---|---|---|---|",
    ]
    for b in BASELINES:
        if b not in stats:
            continue
        d_err, p_err, n = paired_test(mi["err_test"], stats[b]["err_test"])
        stay_a = np.where(np.isfinite(mi["stay"]), mi["stay"], t_end + 1)  # never: T + 1
        stay_b = np.where(np.isfinite(stats[b]["stay"]), stats[b]["stay"], t_end + 1)
        d_st, p_st, _ = paired_test(stay_a, stay_b)
        lines.append(
            f"| {labels.get(b, b)} | {1e3 * d_err:+.1f} | {format_p(p_err)} | {d_st:+.1f} | "
            f"{format_p(p_st)} | {n} |"
        )
    return lines


def format_p(p: float) -> str:
    """A p-value as text: "1.9e-09" below 0.001, else "0.024"; "–" if not finite."""
    return "–" if not np.isfinite(p) else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")
