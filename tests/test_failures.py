"""The per-run failure list of summary.md: which runs end above 1 cm, sorted, bounded."""

from __future__ import annotations

import numpy as np
import pytest

from agents.harness.failures import failed_runs, failure_lines
from agents.harness.results import Results

T = np.arange(1, 5)


def _results(final_add: dict[str, list[float]], adi_scale: float = 0.2) -> Results:
    """Runs whose ADD at the last touch is ``final_add[c][r]`` (m); ADI = ``adi_scale`` x ADD."""
    data, seeds = {}, {}
    for c, final in final_add.items():
        add = np.repeat(np.asarray(final, float)[:, None], len(T), axis=1)
        rot = 1e3 * np.nan_to_num(add)  # deg, 1° per mm
        nees = np.full_like(add, 2.5)
        sure = np.full_like(add, np.nan if c != "mi" else 1.0)  # mi says it is sure
        data[c] = {"add_m": add, "adi_m": adi_scale * add, "rot_err_deg": rot, "rot_nees": nees}
        data[c]["converged"] = sure
        seeds[c] = 500 + np.arange(len(final))
    return Results(list(final_add), T, np.arange(len(next(iter(final_add.values())))), data, seeds)


def test_failures_are_listed_worst_first_with_seed_and_errors():
    res = _results({"kl": [0.005, 0.03, np.nan], "mi": [0.012, 0.004, 0.004]})
    assert failed_runs(res, "add") == [("kl", 1), ("mi", 0)]
    lines = failure_lines(res, "add")
    text = "\n".join(lines)
    assert "1 runs did not reach touch 4" in text  # kl run 2: no value at the last touch
    assert "2 failures: KL 1, MI (belief) 1. Of the 1 failures" in text
    rows = [ln for ln in lines if ln.startswith("| ") and ln[2].isalpha() and "agent" not in ln]
    assert rows == [
        "| KL | 1 | 501 | 30.0 | 6.0 | 30.0 | 2.5 | – |",
        "| MI (belief) | 0 | 500 | 12.0 | 2.4 | 12.0 | 2.5 | yes |",
    ]
    assert failed_runs(res, "adi") == []  # ADI = 0.2 x ADD: every ADI is below 1 cm
    assert failure_lines(res, "adi")[-2:] == ["none", ""]


def test_failure_list_is_bounded():
    res = _results({"random": [0.02 + 0.001 * k for k in range(60)]})
    lines = failure_lines(res, "add", limit=50)
    assert sum(ln.startswith("| random |") for ln in lines) == 50
    assert "... and 10 more." in lines
    assert lines[lines.index("|---|---|---|---|---|---|---|---|") + 1].startswith("| random | 59 |")
    with pytest.raises(ValueError, match="limit"):
        failure_lines(res, "add", limit=-1)
    with pytest.raises(ValueError, match="success_metric"):
        failure_lines(res, "rot")


def test_failures_say_whether_the_agent_was_sure():
    res = _results({"kl": [0.03, 0.004], "mi": [0.012, 0.004]})
    text = "\n".join(failure_lines(res, "add"))
    assert "| sure? |" in text
    assert "Of the 1 failures of agents that say how sure they are, 1 said converged" in text
    rows = [
        line for line in text.splitlines() if line.startswith("| KL") or line.startswith("| MI")
    ]
    assert rows[0].endswith("| – |") and rows[1].endswith("| yes |")
