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


@pytest.mark.slow
def test_every_touch_of_the_chosen_runs_is_replayed_and_marked(tmp_path, capsys):
    config = BatchConfig(criteria=("mi",), runs=3, videos=0, backend="serial", settings=SHORT)
    run_batch(config, tmp_path, report=False)
    with open(tmp_path / "results.csv", newline="") as f:
        errors = {(int(r["run"]), int(r["touch"])): float(r["add_m"]) for r in csv.DictReader(f)}
    example = load_example("failure_kinds")
    runs = example.timeline(tmp_path, "mi", runs=[2, 0], n=20)
    assert list(runs) == [2, 0]  # the runs asked for, in that order
    for run, touches in runs.items():
        assert len(touches) == SHORT.touches
        for t, weighed in enumerate(touches, start=1):
            error = errors[(run, t)]
            assert weighed["error_m"] == pytest.approx(error)  # the same episode, touch by touch
            if error < 0.01:
                assert weighed["kind"] == "solved"
                continue
            assert weighed["mass_near_truth"] <= weighed["mass_within_wide"] + 1e-12
            if weighed["contacts"] == 0:
                assert weighed["kind"] == "no contact"
                continue
            gap = weighed["truth_minus_answer"]
            expected = "inference" if gap > 1.0 else ("evidence" if gap < -1.0 else "ambiguous")
            assert weighed["kind"] == expected
        marks = example.strip(touches).split()
        assert len(marks) == SHORT.touches
        assert [m[0] for m in marks] == [example.MARKS[w["kind"]] for w in touches]
    with pytest.raises(ValueError, match=r"runs \[7\]"):
        example.timeline(tmp_path, "mi", runs=[7], n=20)
    assert example.main([str(tmp_path), "--every-touch", "--runs", "1", "--perturb", "20"]) == 0
    assert "run   1:" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        example.main([str(tmp_path), "--every-touch", "--runs", "1,x"])
    assert exit_info.value.code == 2
    assert "expected run indices" in capsys.readouterr().err
