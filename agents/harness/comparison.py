"""The answer a batch exists for: does choosing touches pay off? Touches to 1 cm and paired tests.

For every agent of a batch (:class:`agents.harness.results.Results`), over the paired runs:

* touches to ADI < 1 cm, two ways: the *first* touch at which the ADI is below 1 cm, and the
  touch from which it *stays* below 1 cm to the end of the episode (a lucky early estimate can
  cross once and leave again). A run that never gets there counts as T + 1 in the means (T the
  episode length; a lower bound on the truth, stated in the table);
* success@15 (ADI < 1 cm at touch 15) and the median [IQR] ADI at touch 15, mm;
* paired tests (same true pose, prior and noise in run r of every agent): the Wilcoxon
  signed-rank test of ADI at touch 10 and of the touches-to-stay between ``mi`` and each
  baseline present (``random``: today's baseline; ``mi_random``: random touches with the same
  belief, so the difference is what the *choice* of touch gives; ``kl``: the paper), two-sided,
  with the median of the paired differences.

:func:`objects_markdown` puts the answer tables of several objects (one batch each) side by side.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import wilcoxon

from agents.harness.results import SUCCESS_ADI_M

ANSWER_TOUCH = 15
"""Touch at which success and ADI are reported in the answer table."""

TEST_TOUCH = 10
"""Touch at which the paired ADI test is run."""

BASELINES = ("random", "mi_random", "kl")
"""What ``mi`` is tested against, when present."""


def touches_to_stay(adi: np.ndarray, touches: np.ndarray, threshold: float) -> np.ndarray:
    """(R,) first touch from which ADI stays below ``threshold`` to the end; inf if never.

    Args:
        adi: (R, T) ADI per run and touch (m). touches: (T,) touch counts. threshold: m.
    """
    above = ~(adi < threshold)  # NaN counts as above
    last_above = np.where(above.any(axis=1), above.shape[1] - 1 - np.argmax(above[:, ::-1], 1), -1)
    out = np.full(len(adi), np.inf)
    ok = last_above < above.shape[1] - 1
    out[ok] = touches[last_above[ok] + 1]
    return out


def _first(adi: np.ndarray, touches: np.ndarray, threshold: float) -> np.ndarray:
    below = adi < threshold
    return np.where(below.any(axis=1), touches[np.argmax(below, axis=1)], np.inf).astype(float)


def _censored_mean(x: np.ndarray, cap: float) -> float:
    return float(np.mean(np.where(np.isfinite(x), x, cap)))


def _fmt_touches(x: np.ndarray, cap: int) -> str:
    never = int(np.sum(~np.isfinite(x)))
    med = float(np.median(np.where(np.isfinite(x), x, cap + 1)))
    med_s = f"{med:.0f}" if med <= cap else f"> {cap}"
    tail = f" ({never} never)" if never else ""
    return f"{_censored_mean(x, cap + 1):.1f} / {med_s}{tail}"


def agent_stats(res, criterion: str) -> dict:
    """Per-run arrays and summary numbers of one agent (see the module docstring)."""
    t_end = int(res.touches[-1])
    t_ans = min(ANSWER_TOUCH, t_end)
    adi = res.data[criterion]["adi_m"]
    first = _first(adi, res.touches, SUCCESS_ADI_M)
    stay = touches_to_stay(adi, res.touches, SUCCESS_ADI_M)
    at = res.at(criterion, "adi_m", t_ans)
    return {
        "first": first,
        "stay": stay,
        "adi_answer": at,
        "adi_test": res.at(criterion, "adi_m", min(TEST_TOUCH, t_end)),
        "success": float(np.mean(at < SUCCESS_ADI_M)),
        "mean_first": _censored_mean(first, t_end + 1),
        "mean_stay": _censored_mean(stay, t_end + 1),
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


def answer_table(res, labels: dict[str, str]) -> list[str]:
    """Markdown lines: one row per agent (touches to 1 cm, success, ADI) and the paired tests."""
    t_end = int(res.touches[-1])
    t_ans = min(ANSWER_TOUCH, t_end)
    stats = {c: agent_stats(res, c) for c in res.criteria}
    lines = [
        f"| agent | runs | touches to ADI < 1 cm, first: mean / median | stays below: mean / "
        f"median | success@{t_ans} | ADI@{t_ans} median [IQR], mm |",
        "|---|---|---|---|---|---|",
    ]
    for c, s in stats.items():
        q25, q50, q75 = 1e3 * np.nanpercentile(s["adi_answer"], [25, 50, 75])
        lines.append(
            f"| {labels.get(c, c)} | {len(s['first'])} | {_fmt_touches(s['first'], t_end)} | "
            f"{_fmt_touches(s['stay'], t_end)} | {100 * s['success']:.0f} % | "
            f"{q50:.1f} [{q25:.1f}–{q75:.1f}] |"
        )
    lines += ["", f"A run that never gets below 1 cm counts as {t_end + 1} touches in the means."]
    if "mi" in stats:
        lines += ["", *_test_lines(stats, labels, min(TEST_TOUCH, t_end), t_end)]
    return lines


def _test_lines(stats: dict, labels: dict[str, str], t_test: int, t_end: int) -> list[str]:
    mi = stats["mi"]
    lines = [
        "Paired tests of `mi` against each baseline (Wilcoxon signed-rank, two-sided; "
        "difference = mi − baseline, negative favours mi):",
        "",
        f"| baseline | ADI@{t_test}: median difference, mm | p | touches to stay below 1 cm: "
        "median difference | p | pairs |",
        "|---|---|---|---|---|---|",
    ]
    for b in BASELINES:
        if b not in stats:
            continue
        d_adi, p_adi, n = paired_test(mi["adi_test"], stats[b]["adi_test"])
        stay_a = np.where(np.isfinite(mi["stay"]), mi["stay"], t_end + 1)  # never: T + 1
        stay_b = np.where(np.isfinite(stats[b]["stay"]), stats[b]["stay"], t_end + 1)
        d_st, p_st, _ = paired_test(stay_a, stay_b)
        lines.append(
            f"| {labels.get(b, b)} | {1e3 * d_adi:+.1f} | {_p(p_adi)} | {d_st:+.1f} | {_p(p_st)} "
            f"| {n} |"
        )
    return lines


def _p(p: float) -> str:
    return "–" if not np.isfinite(p) else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")


def objects_markdown(results: dict, labels: dict[str, str]) -> str:
    """Markdown of the answer table of each object: ``results`` maps an object's name to its
    :class:`agents.harness.results.Results` (one batch each, the same seeds)."""
    out = ["# Active touches on several objects", ""]
    for name, res in results.items():
        n = len(res.runs)
        out += [f"## {name} ({n} paired runs x {int(res.touches[-1])} touches)", ""]
        out += answer_table(res, labels) + [""]
    return "\n".join(out)
