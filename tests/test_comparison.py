"""The answer table: touches to 1 cm (first / stays), success, paired tests; several objects."""

from __future__ import annotations

import numpy as np
import pytest

from agents.harness.comparison import answer_table, objects_markdown, paired_test, touches_to_stay
from agents.harness.results import LABELS, Results

T = np.arange(1, 7)


def test_touches_to_stay_and_first_differ_when_an_estimate_crosses_back():
    adi = np.array([
        [0.02, 0.005, 0.02, 0.005, 0.004, 0.003],  # crosses at 2, leaves, stays from 4
        [0.02, 0.02, 0.02, 0.02, 0.02, 0.02],  # never
        [0.001] * 6,  # from the first touch
        [0.02, 0.02, 0.02, 0.02, 0.02, 0.005],  # only the last touch
    ])  # fmt: skip
    np.testing.assert_array_equal(touches_to_stay(adi, T, 0.01), [4, np.inf, 1, 6])


def test_paired_test_needs_pairs_and_finds_a_shift():
    rng = np.random.default_rng(0)
    a = rng.normal(0.0, 1.0, 30)
    d, p, n = paired_test(a - 1.0, a + 0.1 * rng.normal(size=30))
    assert d < -0.8 and p < 1e-4 and n == 30
    assert np.isnan(paired_test(a[:4], a[:4] + 1)[1])  # < 6 informative pairs: no p-value


def _results(adi_by_agent):
    data = {c: {"adi_m": a} for c, a in adi_by_agent.items()}
    return Results(list(adi_by_agent), T, np.arange(len(next(iter(adi_by_agent.values())))), data)


@pytest.mark.slow
def test_answer_table_reports_means_success_and_the_tests():
    rng = np.random.default_rng(1)
    base = 0.03 * np.exp(-T / 2.0)[None] * np.exp(0.2 * rng.normal(size=(10, 6)))
    res = _results({"random": base * 2.0, "mi": base * 0.5, "mi_random": base})
    text = "\n".join(answer_table(res, LABELS))
    assert "| MI (belief) | 10 |" in text and "| random | 10 |" in text
    assert "Paired tests of `mi`" in text and "| random (belief) |" in text
    assert "100 %" in text  # mi's ADI at touch 6 is far below 1 cm in every run
    assert "never" in text  # random's doubled errors stay above 1 cm in some runs
    several = objects_markdown({"bunny": res, "block": res}, LABELS)
    assert several.count("## ") == 2 and "## block (10 paired runs x 6 touches)" in several
