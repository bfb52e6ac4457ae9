"""docs/examples/failure_kinds.py: a failed run's answer weighed against the truth, end to end."""

from __future__ import annotations

import csv
import math

import pytest
from _examples import load_example

from agents.harness.batch import BatchConfig, run_batch
from agents.harness.rollout import RolloutSettings

SHORT = RolloutSettings(object="bunny", task="global", touches=4, candidates=100)


@pytest.mark.slow
def test_every_failed_run_is_replayed_and_classified(tmp_path):
    config = BatchConfig(
        criteria=("mi", "random"), runs=3, videos=0, backend="serial", settings=SHORT
    )
    run_batch(config, tmp_path, report=False)
    with open(tmp_path / "results.csv", newline="") as f:
        last = {
            int(r["run"]): float(r["add_m"])
            for r in csv.DictReader(f)
            if r["criterion"] == "mi" and r["touch"] == "4"
        }
    failed = sorted(run for run, e in last.items() if e >= 0.01)
    assert failed  # four touches under a global prior: no agent is done by then
    rows = load_example("failure_kinds").classify(tmp_path, "mi", n=40)
    assert [r["run"] for r in rows] == failed
    for r in rows:
        assert r["error_m"] == pytest.approx(last[r["run"]])  # the replay is the same episode
        assert 0.0 <= r["mass_near_truth"] <= 1.0 and 0.0 <= r["confidence"] <= 1.0
        if r["contacts"] == 0:
            assert r["kind"] == "no contact"
            continue
        gap = r["truth_minus_answer"]
        assert math.isfinite(gap) and math.isfinite(r["truth_minus_best"])
        expected = "inference" if gap > 1.0 else ("evidence" if gap < -1.0 else "ambiguous")
        assert r["kind"] == expected
    with pytest.raises(ValueError, match="no belief"):
        load_example("failure_kinds").classify(tmp_path, "random", n=10)
