"""docs/examples/paired_batches.py: two batches of the same runs compared run by run."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
from _examples import load_example

from agents.harness.batch import BatchConfig, run_batch
from agents.harness.rollout import RolloutSettings

TINY = RolloutSettings(object="bunny", touches=4, candidates=40)


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    out = tmp_path_factory.mktemp("old") / "bunny"
    config = BatchConfig(criteria=("random",), runs=6, videos=0, backend="serial", settings=TINY)
    run_batch(config, out, report=False)
    return out


def _edited(batch, dest, edit):
    """A copy of ``batch`` whose results.csv rows pass through ``edit(row)``."""
    shutil.copytree(batch, dest)
    with open(batch / "results.csv", newline="") as f:
        reader = csv.DictReader(f)
        fields, rows = reader.fieldnames, [edit(dict(r)) for r in reader]
    with open(dest / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    return dest


def _last_errors(batch):
    with open(batch / "results.csv", newline="") as f:
        return {int(r["run"]): float(r["add_m"]) for r in csv.DictReader(f) if r["touch"] == "4"}


@pytest.mark.slow
def test_the_same_batch_changes_nothing(batch):
    result = load_example("paired_batches").compare(batch, batch, "random", 4)
    row = result["objects"]["bunny"]
    assert row["won"] == row["lost"] == 0 and row["success"][0] == row["success"][1]
    assert row["stay"][0] == row["stay"][1] and np.isnan(row["p_stay"])
    assert np.isnan(result["pooled"]["p_sign"])


@pytest.mark.slow
def test_runs_won_and_lost_are_counted_run_by_run(batch, tmp_path):
    last = _last_errors(batch)
    fixed = {0: 0.001, 1: 0.5}  # run 0 always within 1 cm, run 1 always far off

    def edit(row):
        if int(row["run"]) in fixed:
            row["add_m"] = str(fixed[int(row["run"])])
        return row

    new = _edited(batch, tmp_path / "bunny", edit)
    result = load_example("paired_batches").compare(batch, new, "random", 4)
    row = result["objects"]["bunny"]
    assert row["won"] == int(last[0] >= 0.01) and row["lost"] == int(last[1] < 0.01)
    assert row["success"][1] - row["success"][0] == pytest.approx((row["won"] - row["lost"]) / 6)
    assert result["pooled"]["won"] == row["won"] and result["pooled"]["lost"] == row["lost"]
    lines = load_example("paired_batches").report(result, 4)
    assert lines[0].startswith("bunny: success@4 ") and lines[-1].startswith("pooled: +")


@pytest.mark.slow
def test_other_runs_or_other_episodes_are_refused(batch, tmp_path):
    module = load_example("paired_batches")
    reseeded = _edited(batch, tmp_path / "a" / "bunny", lambda r: r | {"seed": "1"})
    with pytest.raises(ValueError, match="seeds differ"):
        module.compare(batch, reseeded, "random", 4)
    other = _edited(batch, tmp_path / "b" / "bunny", lambda r: r)
    config = json.loads((other / "config.json").read_text())
    config["env_kwargs"]["noise_std"] = 0.002
    (other / "config.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match=r"not the same episodes \(\['env'\] differ\)"):
        module.compare(batch, other, "random", 4)
    with pytest.raises(ValueError, match="no criterion 'mi'"):
        module.compare(batch, batch, "mi", 4)
    with pytest.raises(SystemExit) as exit_info:
        module.main([str(batch), str(tmp_path / "missing")])
    assert exit_info.value.code == 2
