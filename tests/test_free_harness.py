"""The harness with a free object: settings, results.csv's object_moved columns, the report."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from agents.harness.moved import MOVED_BAR_M, moved_lines
from agents.harness.report import summary_markdown
from agents.harness.results import MOVED_METRICS, OLD_COLUMNS, PRE_ARM_COLUMNS, load_results
from agents.harness.rollout import CSV_COLUMNS, EpisodeRunner, EpisodeSpec, RolloutSettings

DIAMETER = 0.2  # m


def _write(path, columns, moved=None, runs=4, touches=5):
    """A results.csv of ``columns`` for mi and random; ``moved[c]`` (runs, touches) m of the
    object's move, its rotation 10x that in deg. ADD falls from 20 mm to 5 mm."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for c in ("mi", "random"):
            for r in range(runs):
                for t in range(1, touches + 1):
                    err = 0.02 if t < touches else 0.005 + 0.01 * (c == "random") * (r % 2)
                    row = dict.fromkeys(columns, 0.0) | {
                        "criterion": c,
                        "run": r,
                        "seed": 100 + r,
                        "touch": t,
                        "add_m": err,
                        "adi_m": err,
                        "pos_err_m": err,
                        "contact": 1,
                        "converged": float("nan"),
                    }
                    if moved is not None:
                        row["object_moved_m"] = moved[c][r, t - 1]
                        row["object_moved_deg"] = 10 * moved[c][r, t - 1]
                    w.writerow({k: v for k, v in row.items() if k in columns})


@pytest.mark.parametrize("header", ["old", "pre-arm"])
def test_old_files_without_the_columns_load_with_zeros(tmp_path, header):
    assert set(CSV_COLUMNS) - set(OLD_COLUMNS) == set(MOVED_METRICS)
    assert set(OLD_COLUMNS) - set(PRE_ARM_COLUMNS) == {"reachable", "arm_contact"}
    _write(tmp_path / "results.csv", OLD_COLUMNS if header == "old" else PRE_ARM_COLUMNS)
    res = load_results(tmp_path / "results.csv")
    for m in MOVED_METRICS:
        assert np.all(res.data["mi"][m] == 0.0) and res.data["mi"][m].shape == (4, 5)
    assert moved_lines(res) == []


def test_fixed_summary_has_no_moved_section(tmp_path):
    _write(tmp_path / "results.csv", CSV_COLUMNS)
    text = summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER)
    assert "object moved" not in text
    _write(tmp_path / "old.csv", OLD_COLUMNS)
    assert text == summary_markdown(load_results(tmp_path / "old.csv"), DIAMETER)


def test_moved_section_counts_runs_medians_and_success(tmp_path):
    ramp = np.linspace(0.2, 1.0, 5)  # moved grows over the touches
    mi = np.outer([0.0, 0.0005, 0.004, 0.010], ramp)  # two runs over 1 mm at the end
    moved = {"mi": mi, "random": np.zeros((4, 5))}
    _write(tmp_path / "results.csv", CSV_COLUMNS, moved)
    res = load_results(tmp_path / "results.csv")
    lines = moved_lines(res)
    assert lines[0] == "## The object moved (object_dynamics = free)"
    row = next(line for line in lines if line.startswith("| MI (belief)"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:3] == ["4", "2"]
    assert cells[3] == "7.0 / 0.1"  # median of 4 and 10 mm; of 0.04 and 0.1 deg
    assert cells[4:] == ["100 %", "100 %"]
    random_row = next(line for line in lines if line.startswith("| random"))
    assert "| 4 | 0 | – | – | 50 % |" in random_row
    assert MOVED_BAR_M == pytest.approx(1e-3)
    assert "## The object moved" in summary_markdown(res, DIAMETER)


def test_objects_summary_puts_the_moved_section_after_its_object(tmp_path):
    from agents.harness.objects_summary import objects_markdown
    from agents.harness.results import LABELS

    moved = {"mi": np.full((4, 5), 0.002), "random": np.zeros((4, 5))}
    _write(tmp_path / "free.csv", CSV_COLUMNS, moved)
    _write(tmp_path / "fixed.csv", CSV_COLUMNS)
    tables = {"free": load_results(tmp_path / "free.csv")}
    tables["fixed"] = load_results(tmp_path / "fixed.csv")
    extra = {n: moved_lines(r) for n, r in tables.items()}
    text = objects_markdown(tables, LABELS, None, extra)
    assert text.count("## The object moved") == 1
    assert text.index("## free") < text.index("## The object moved") < text.index("## fixed")
    assert objects_markdown(tables, LABELS) == objects_markdown(tables, LABELS, None, {})


def test_settings_pass_object_dynamics_to_the_env():
    assert RolloutSettings().env_kwargs()["object_dynamics"] == "fixed"
    free = RolloutSettings(task="table", object_dynamics="free")
    assert free.env_kwargs()["object_dynamics"] == "free"
    with pytest.raises(ValueError, match="object_dynamics='loose'"):
        RolloutSettings(object_dynamics="loose")


@pytest.mark.slow
def test_free_rollout_rows_follow_the_moving_truth():
    settings = RolloutSettings(
        task="table", object_dynamics="free", touches=4, candidates=20, n_metric_points=200
    )
    runner = EpisodeRunner(settings)
    rows = runner.run(EpisodeSpec("random", 0, 7))
    runner.close()
    assert [r["touch"] for r in rows] == [1, 2, 3, 4]
    for r in rows:
        assert np.isfinite(r["object_moved_m"]) and r["object_moved_m"] >= 0.0
        assert np.isfinite(r["object_moved_deg"]) and r["object_moved_deg"] >= 0.0


class _Refusing:
    """A user's agent that refuses every observation (as a task's bounds refuse a contact
    where the object cannot be) and touches straight down at the prior."""

    def __init__(self, mesh, rng, task=None, **fields):
        self.estimate, self.refused = np.eye(4), 0

    def reset(self, obs, info):
        self.estimate = np.eye(4)
        self.estimate[:3, 3] = obs["prior_pose"][:3]

    def act(self):
        return np.concatenate([self.estimate[:3, 3] + [0.0, 0.0, 0.2], [0.0, 0.0, -1.0]])

    def observe(self, obs):
        self.refused += 1
        raise ValueError("obs['point'] is farther than the object reaches within the task")


@pytest.mark.slow  # 0.6 s to build the envs
@pytest.mark.parametrize("dynamics", ["fixed", "free"])
def test_a_refused_touch_is_left_out_with_a_free_object_only(dynamics):
    from agents import registry

    registry.register("refusing", _Refusing)
    try:
        settings = RolloutSettings(task="table", object_dynamics=dynamics, touches=2)
        runner = EpisodeRunner(settings)
        spec = EpisodeSpec(criterion="refusing", run=0, seed=1)
        if dynamics == "fixed":  # cannot happen by the task's geometry: a bug, raised
            with pytest.raises(ValueError, match="farther than the object reaches"):
                runner.run(spec)
        else:  # the object may have been pushed there: the episode goes on
            rows = runner.run(spec)
            assert [r["touch"] for r in rows] == [1, 2]
        runner.close()
    finally:
        registry.unregister("refusing")
