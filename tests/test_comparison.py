"""The answer table: touches to 1 cm (first / stays), success, paired tests; several objects."""

from __future__ import annotations

import numpy as np
import pytest

from agents.harness.comparison import (
    answer_table,
    median_touches,
    paired_test,
    touches_to_stay,
)
from agents.harness.objects_summary import objects_markdown
from agents.harness.results import LABELS, Results
from agents.harness.tables import stats_table

T = np.arange(1, 7)


def test_touches_to_stay_and_first_differ_when_an_estimate_crosses_back():
    adi = np.array(
        [
            [0.02, 0.005, 0.02, 0.005, 0.004, 0.003],  # crosses at 2, leaves, stays from 4
            [0.02, 0.02, 0.02, 0.02, 0.02, 0.02],  # never
            [0.001] * 6,  # from the first touch
            [0.02, 0.02, 0.02, 0.02, 0.02, 0.005],  # only the last touch
        ]
    )
    np.testing.assert_array_equal(touches_to_stay(adi, T, 0.01), [4, np.inf, 1, 6])


def test_paired_test_needs_pairs_and_finds_a_shift():
    rng = np.random.default_rng(0)
    a = rng.normal(0.0, 1.0, 30)
    d, p, n = paired_test(a - 1.0, a + 0.1 * rng.normal(size=30))
    assert d < -0.8 and p < 1e-4 and n == 30
    assert np.isnan(paired_test(a[:4], a[:4] + 1)[1])  # < 6 informative pairs: no p-value


def _results(adi_by_agent, touches=T, add_factor=1.0):
    """Results with ADI as given and ADD = ``add_factor`` x ADI (timings zero)."""
    data = {}
    for c, a in adi_by_agent.items():
        zeros = np.zeros_like(a)
        data[c] = {"adi_m": a, "add_m": add_factor * a, "decide_ms": zeros, "update_ms": zeros}
    runs = np.arange(len(next(iter(adi_by_agent.values()))))
    return Results(list(adi_by_agent), touches, runs, data)


@pytest.mark.slow
def test_answer_table_reports_means_success_and_the_tests():
    rng = np.random.default_rng(1)
    base = 0.03 * np.exp(-T / 2.0)[None] * np.exp(0.2 * rng.normal(size=(10, 6)))
    res = _results({"random": base * 2.0, "mi": base * 0.5, "mi_random": base})
    text = "\n".join(answer_table(res, LABELS, "adi"))
    assert "| MI (belief) | 10 |" in text and "| random | 10 |" in text
    assert "success@6 (ADI < 1 cm)" in text and "ADI@6 median" in text
    assert "Paired tests of `mi`" in text and "| random (belief) |" in text
    assert "100 %" in text  # mi's ADI at touch 6 is far below 1 cm in every run
    assert "never" in text  # random's doubled errors stay above 1 cm in some runs
    several = objects_markdown({"bunny": res, "block": res}, LABELS, {"bunny": "adi"})
    assert several.count("## ") == 3 and "## All objects pooled" in several
    assert "## block (10 paired runs x 6 touches; success metric ADD)" in several
    assert "## bunny (10 paired runs x 6 touches; success metric ADI)" in several
    with pytest.raises(ValueError, match="mug"):
        objects_markdown({"bunny": res}, LABELS, {"mug": "adi"})
    with pytest.raises(ValueError, match="success_metric"):
        objects_markdown({"bunny": res}, LABELS, {"bunny": "add-s"})


def test_censored_median_says_more_than_the_episode():
    never = np.inf
    assert median_touches(np.array([3, 4, 12, never, never, never]), 15) == "> 15"
    assert median_touches(np.array([3, 4, 12, 13, never, never]), 15) == "12.5"
    assert median_touches(np.array([3, 4, never]), 15) == "4"
    assert median_touches(np.array([never]), 15) == "> 15"
    # the same runs in the answer table and the stats table: first touches 3, 4, 12, never x 3
    touches = np.arange(1, 16)
    first = [3, 4, 12, 99, 99, 99]
    adi = np.array([np.where(touches >= f, 0.005, 0.02) for f in first])
    res = _results({"random": adi}, touches)
    row = next(ln for ln in answer_table(res, LABELS) if ln.startswith("| random"))
    assert "| 11.2 / > 15 (3 never) |" in row  # mean (3 + 4 + 12 + 3 x 16) / 6, a lower bound
    assert "/ 14" not in row  # not the median of 3, 4, 12, 16, 16, 16
    stats = next(ln for ln in stats_table(res, 0.2, 3) if ln.startswith("| random"))
    assert "| > 15 |" in stats


@pytest.mark.slow
def test_mi_is_tested_against_the_prior_by_the_success_metric():
    rng = np.random.default_rng(2)
    base = 0.03 * np.exp(-T / 2.0)[None] * np.exp(0.2 * rng.normal(size=(10, 6)))
    prior = np.full((10, 6), 0.04) * np.exp(0.2 * rng.normal(size=(10, 1)))
    res = _results({"prior": prior, "mi": base * 0.5}, add_factor=2.0)
    text = "\n".join(answer_table(res, LABELS, "add"))
    assert "what touching adds" in text
    tests = text.split("Paired tests of `mi`")[1].splitlines()
    row = next(ln for ln in tests if ln.startswith("| prior (no touch)"))
    d_mm = float(row.split(" | ")[1])
    expected = 1e3 * np.median(2.0 * (base[:, 5] * 0.5 - prior[:, 5]))  # ADD at touch 6
    assert d_mm == pytest.approx(expected, abs=0.06)
    assert "ADD@6: median difference" in text
