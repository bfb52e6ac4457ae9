"""Check the paper's experimental claims (§III) against a batch of rollouts, by stated rules.

Each claim becomes one generated sentence: the claim, the numbers measured on this run, the rule
used and the verdict (holds / does not hold / not checked when the run lacks what the rule needs).
Nothing here is hand-written about a particular run; every number comes from
:class:`agents.harness.results.Results`. The claims are the paper's, so they are checked by the
paper's metric, ADI, whatever the batch's success metric; :mod:`agents.harness.report` prints
this block only when the batch has a paper criterion (:data:`PAPER_CRITERIA`).

The claims (paper §III) and the rules:

1. "for all the criteria the ADI metric is < 1 cm for ~15 measurements": the median ADI at touch 15
   is < 1 cm for every paper criterion present.
2. "the pose error iteratively reduces with increasing number of measurements": for every criterion
   present (but ``prior``, which never moves) and each error (position, rotation, ADI), the median
   at the last touch is below the median at touch 1 (the prior: registration starts after the
   random touches).
3. "very similar performance for each criteria": the spread (max - min) of the paper criteria's
   median ADI at touch 15 is <= :data:`SIMILAR_SPREAD_M` (2 mm, a fifth of the 1 cm bar). The
   Friedman test p-value over the paired runs is reported beside it (needs >= 3 criteria).
4. "comparatively lower variance for Rényi divergence and Wasserstein distance": the ADI IQR over
   runs, averaged over the checkpoints >= 10 touches, is lower for Rényi and for Wasserstein than
   the mean of that IQR over the other paper criteria present.
5. "KL divergence has comparatively slightly lower accuracy ... still < 1 cm": KL's median ADI at
   touch 15 is above the median of the other paper criteria's medians, and below 1 cm.
"""

from __future__ import annotations

import numpy as np

from agents import GAIN_CRITERIA
from agents.harness.results import SUCCESS_ADI_M, Results, checkpoints

PAPER_CRITERIA = ("kl", "renyi", "fisher", "bhattacharyya", "wasserstein")
"""The five criteria the paper compares (``eig`` and ``random`` are ours)."""

SIMILAR_SPREAD_M = 0.002
"""Claim 3 rule: max - min of the median ADI at touch 15 over criteria (m)."""

CLAIM_TOUCH = 15


def _mm(x: float) -> str:
    return f"{1000 * x:.1f} mm" if np.isfinite(x) else "n/a"


def _verdict(ok: bool) -> str:
    return "**holds**" if ok else "**does not hold**"


def _list(values: dict[str, float]) -> str:
    return ", ".join(f"{c} {_mm(v)}" for c, v in values.items())


def _medians_at(res: Results, crits: list[str], metric: str, touch: int) -> dict[str, float]:
    return {c: float(np.nanmedian(res.at(c, metric, touch))) for c in crits}


def _iqr(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan")
    q25, q75 = np.percentile(x, [25, 75])
    return float(q75 - q25)


def _claim1(res: Results, paper: list[str], t15: int) -> str:
    med = _medians_at(res, paper, "adi_m", t15)
    ok = all(v < SUCCESS_ADI_M for v in med.values())
    return (
        f"1. *ADI < 1 cm for all criteria at ~15 touches* {_verdict(ok)}: median ADI at touch "
        f"{t15} is {_list(med)} (rule: every median < 10 mm)."
    )


def _claim2(res: Results, t_last: int) -> str:
    first, last, fails = {}, {}, []
    touching = [c for c in res.criteria if c != "prior"]  # the prior never moves, by design
    for c in touching:
        for metric in ("pos_err_m", "rot_err_deg", "adi_m"):
            a = float(np.nanmedian(res.at(c, metric, int(res.touches[0]))))
            b = float(np.nanmedian(res.at(c, metric, t_last)))
            if metric == "adi_m":
                first[c], last[c] = a, b
            if not b < a:
                fails.append(f"{c} {metric}")
    ratio = {c: last[c] / first[c] for c in touching if first[c] > 0}
    worst = max(ratio, key=ratio.get) if ratio else None
    detail = (
        f"median ADI falls from {_mm(np.median(list(first.values())))} at touch "
        f"{int(res.touches[0])} to {_mm(np.median(list(last.values())))} at touch {t_last} "
        f"(median over criteria)"
    )
    if worst is not None:
        detail += f"; the smallest reduction is {worst}: to {100 * ratio[worst]:.0f} % of its start"
    extra = f"; not lower for: {', '.join(fails)}" if fails else ""
    return (
        f"2. *Pose error reduces with touches* {_verdict(not fails)}: {detail}{extra} (rule: for "
        f"every criterion, the median position, rotation and ADI error at touch {t_last} is below "
        f"its value at touch {int(res.touches[0])})."
    )


def _claim3(res: Results, paper: list[str], t15: int) -> str:
    from scipy.stats import friedmanchisquare

    med = _medians_at(res, paper, "adi_m", t15)
    spread = max(med.values()) - min(med.values())
    ok = spread <= SIMILAR_SPREAD_M
    stat = ""
    table = np.stack([res.at(c, "adi_m", t15) for c in paper], axis=1)  # (R, criteria)
    table = table[np.all(np.isfinite(table), axis=1)]
    if len(paper) >= 3 and table.shape[0] >= 2:
        p = friedmanchisquare(*table.T).pvalue
        stat = f"; Friedman test over {table.shape[0]} paired runs p = {p:.2f}"
    lo, hi = min(med, key=med.get), max(med, key=med.get)
    return (
        f"3. *Very similar performance across criteria* {_verdict(ok)}: median ADI at touch {t15} "
        f"spans {_mm(spread)} (from {lo} {_mm(med[lo])} to {hi} {_mm(med[hi])}){stat} (rule: "
        f"spread <= {_mm(SIMILAR_SPREAD_M)})."
    )


def _claim4(res: Results, paper: list[str], cps: list[int]) -> str:
    late = [t for t in cps if t >= 10] or cps
    iqr = {c: float(np.mean([_iqr(res.at(c, "adi_m", t)) for t in late])) for c in paper}
    others = [c for c in paper if c not in ("renyi", "wasserstein")]
    ref = float(np.mean([iqr[c] for c in others]))
    ok = iqr["renyi"] < ref and iqr["wasserstein"] < ref
    return (
        f"4. *Lower variance for Rényi and Wasserstein* {_verdict(ok)}: mean ADI IQR over touches "
        f"{', '.join(map(str, late))} is renyi {_mm(iqr['renyi'])}, wasserstein "
        f"{_mm(iqr['wasserstein'])} vs {_mm(ref)} for the mean of {', '.join(others)} (rule: both "
        "below that mean)."
    )


def _claim5(res: Results, paper: list[str], t15: int) -> str:
    med = _medians_at(res, paper, "adi_m", t15)
    others = [c for c in paper if c != "kl"]
    ref = float(np.median([med[c] for c in others]))
    ok = ref < med["kl"] < SUCCESS_ADI_M
    return (
        f"5. *KL slightly less accurate than the others, still < 1 cm* {_verdict(ok)}: "
        f"median ADI at touch {t15} is {_mm(med['kl'])} for kl vs {_mm(ref)} for the median of "
        f"{', '.join(others)} (rule: kl above that and below 10 mm)."
    )


def check_claims(res: Results) -> str:
    """Markdown list of the paper's five claims with numbers and verdicts for ``res``."""
    t_last = int(res.touches[-1])
    t15 = min(CLAIM_TOUCH, t_last)
    cps = checkpoints(t_last)
    paper = [c for c in PAPER_CRITERIA if c in res.criteria]
    note = f"Checked at touch {t15} (the run has {t_last} touches). " if t15 != CLAIM_TOUCH else ""
    lines = [
        f"{note}Verdicts follow the rules stated in each line; medians are over runs. "
        f"Paper criteria in this run: {', '.join(paper) or 'none'}.",
        "",
    ]

    def missing(n: int, what: str) -> str:
        return f"{n}. *{what}* not checked: this run lacks the criteria the rule needs."

    lines.append(_claim1(res, paper, t15) if paper else missing(1, "ADI < 1 cm at ~15 touches"))
    lines.append(_claim2(res, t_last) if t_last > 1 else missing(2, "error reduces"))
    lines.append(_claim3(res, paper, t15) if len(paper) >= 2 else missing(3, "similar criteria"))
    has4 = {"renyi", "wasserstein"} <= set(paper) and len(paper) >= 3
    lines.append(_claim4(res, paper, cps) if has4 else missing(4, "lower Rényi/Wasserstein var."))
    has5 = "kl" in paper and len(paper) >= 2
    lines.append(_claim5(res, paper, t15) if has5 else missing(5, "KL slightly less accurate"))
    lines += ["", _baselines(res, t15)]
    return "\n".join(lines)


def _baselines(res: Results, t15: int) -> str:
    """Reference numbers beside the claims (no verdict) at touch t15: the information-gain
    criteria's median ADI, random touches', and the ICP baseline's on each paper criterion's own
    touches (one number per criterion)."""
    gain = [c for c in res.criteria if c in GAIN_CRITERIA]
    parts = []
    if gain:
        med = _medians_at(res, gain, "adi_m", t15)
        parts.append(
            f"the information-gain criteria's median ADI ranges {_mm(min(med.values()))}"
            f" to {_mm(max(med.values()))}"
        )
    if "random" in res.criteria:
        parts.append(f"random touches give {_mm(np.nanmedian(res.at('random', 'adi_m', t15)))}")
    own = [c for c in PAPER_CRITERIA if c in res.criteria] or res.criteria
    icp = _medians_at(res, own, "icp_adi_m", t15)  # per agent, never pooled over agents
    parts.append(
        f"ICP fed each {'paper criterion' if own[0] in PAPER_CRITERIA else 'agent'}'s own touches "
        f"gives {_list(icp)}"
    )
    return f"For reference (not a claim of the paper), at touch {t15}: " + "; ".join(parts) + "."
