"""agents/harness/objects_summary.py and the success interval of the answer tables."""

from __future__ import annotations

import numpy as np
import pytest

from agents.harness.comparison import answer_table, success_cell, success_interval
from agents.harness.objects_summary import objects_markdown, pooled_table
from agents.harness.results import LABELS, Results

T = np.arange(1, 16)


def _results(final_add: dict[str, list[float]]) -> Results:
    """Results whose ADD (= ADI) is 5 cm until touch 14 and ``final_add`` (m) at touch 15."""
    data = {}
    for c, last in final_add.items():
        err = np.full((len(last), len(T)), 0.05)
        err[:, -1] = last
        zeros = np.zeros_like(err)
        data[c] = {"adi_m": err, "add_m": err, "decide_ms": zeros, "update_ms": zeros}
    runs = np.arange(len(next(iter(final_add.values()))))
    return Results(list(final_add), T, runs, data)


def test_the_wilson_interval_has_its_textbook_values():
    # Wilson (1927): centre (k + z^2 / 2) / (n + z^2), half-width z sqrt(k (n - k) / n + z^2 / 4)
    # / (n + z^2), z = 1.96 at 95 %
    z, k, n = 1.959964, 17, 30
    centre = (k + z**2 / 2) / (n + z**2)
    half = z * np.sqrt(k * (n - k) / n + z**2 / 4) / (n + z**2)
    assert success_interval(k, n) == pytest.approx((centre - half, centre + half), abs=1e-6)
    low, high = success_interval(30, 30)
    assert high == pytest.approx(1.0) and low == pytest.approx(n / (n + z**2), abs=1e-6)
    assert success_interval(0, 30)[0] == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(success_interval(0, 0)).all()
    assert success_cell(17, 30) == "57 % [39–73]" and success_cell(0, 0) == "–"


def test_the_answer_table_prints_the_interval_beside_the_rate():
    res = _results({"mi": [0.005] * 9 + [0.02], "random": [0.02] * 10})
    text = "\n".join(answer_table(res, LABELS))
    assert "success@15 (ADD < 1 cm) [95 % CI]" in text
    assert f"| {success_cell(9, 10)} |" in text and "| 90 % [60–98] |" in text
    assert "| 0 % [0–28] |" in text  # random: none of 10


def test_pooled_rows_count_every_objects_runs_and_the_paired_wins():
    # mi succeeds in runs 0-6 of the bunny and 0-3 of the block; random in runs 5-7 of each
    ok, no = 0.005, 0.02
    bunny = _results({"mi": [ok] * 7 + [no] * 3, "random": [no] * 5 + [ok] * 3 + [no] * 2})
    block = _results({"mi": [ok] * 4 + [no] * 6, "random": [no] * 5 + [ok] * 3 + [no] * 2})
    lines = pooled_table({"bunny": bunny, "block": block}, LABELS, {"bunny": "adi"})
    text = "\n".join(lines)
    assert "2 objects, each by its own success metric (ADD or ADI)." in text
    mi_row = next(ln for ln in lines if ln.startswith("| MI (belief)"))
    assert f"| 20 | {success_cell(11, 20)} | 40 / 70 % |" in mi_row
    random_row = next(ln for ln in lines if ln.startswith("| random |"))
    assert f"| 20 | {success_cell(6, 20)} | 30 / 30 % |" in random_row
    # won: bunny runs 0-4, block runs 0-3 (9); lost: bunny run 7, block runs 5-7 (4)
    test_row = [ln for ln in lines if ln.startswith("| random |")][-1]  # the paired tests' row
    assert test_row.startswith("| random | 9 / 4 |")


def test_objects_markdown_pools_only_several_objects_and_agents_everywhere():
    bunny = _results({"mi": [0.005] * 10, "random": [0.02] * 10})
    block = _results({"mi": [0.02] * 10})
    one = objects_markdown({"bunny": bunny}, LABELS)
    assert "All objects pooled" not in one
    both = objects_markdown({"bunny": bunny, "block": block}, LABELS)
    pooled = both.split("## All objects pooled", 1)[1]
    assert "| MI (belief) | 20 | 50 % [30–70] | 0 / 100 % |" in pooled
    assert "| random |" not in pooled  # not run on the block: no pooled row, no test
