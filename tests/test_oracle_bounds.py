"""docs/examples/oracle_bounds.py: the oracle variants of `mi` and what they compute."""

from __future__ import annotations

import numpy as np
import pytest
from _examples import load_example

oracle = load_example("oracle_bounds")
SIGMA = 0.005


def test_evidence_against_is_zero_for_the_truths_twin_and_large_for_a_contradiction():
    truth = np.array([[0.10, np.nan, 0.20]])  # a hit, a miss, a hit on three rays
    same = np.repeat(truth, 4, axis=0)  # wrong poses predicting what the truth predicts
    np.testing.assert_allclose(
        oracle.evidence_against(np.vstack([truth, same]), SIGMA), 0.0, atol=1e-12
    )
    contra = np.array([[np.nan, 0.15, 0.20 + 10 * SIGMA]] * 4)  # miss / hit / 10 σ farther
    e = oracle.evidence_against(np.vstack([truth, contra]), SIGMA, floor=0.01)
    assert e[1] == pytest.approx(-np.log(0.01))  # the truth misses, every wrong pose hits
    peak = np.log((0.99 / (np.sqrt(2 * np.pi) * SIGMA) + 0.02) / 0.02)  # the truth's own density
    assert 0.8 * peak < e[0] < peak and 0.8 * peak < e[2] < peak  # the wrong ones: the floor
    half = np.vstack([truth, contra[:2], same[:2]])  # half of the wrong poses agree
    assert 0.0 < oracle.evidence_against(half, SIGMA)[2] < np.log(2.0) + 1e-9  # at most log 2


class _Belief:
    """What ModeSearch.starts reads: no contact normal, no twins; project is the identity."""

    contact = np.array([True] * 3)
    points = np.zeros((3, 3))
    normals = np.zeros((3, 3))
    flips = None

    def project(self, poses):
        return poses


def test_the_proposal_oracle_adds_one_start_near_the_truth():
    search = oracle.ProposalSearch()
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.05, 0.02]
    search.truth = T
    starts = search.starts(_Belief(), np.random.default_rng(0))
    assert starts.shape == (1, 4, 4)  # no normals: no point-pair proposals, and no twins
    assert np.linalg.norm(starts[0, :3, 3] - T[:3, 3]) <= oracle.PERTURB[0] + 1e-12
    cos = (np.trace(starts[0, :3, :3].T @ T[:3, :3]) - 1.0) / 2.0
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) <= oracle.PERTURB[1] + 1e-9


def test_the_add_split_measures_from_the_truth():
    points = np.array([[0.01, 0.0, 0.0], [-0.01, 0.0, 0.0]])
    shifted = np.tile(np.eye(4), (2, 1, 1))
    shifted[1, :3, 3] = [0.0, 0.02, 0.0]
    add = [oracle.metrics.add(np.eye(4), T, points) for T in shifted]  # as PlannerOracle splits
    np.testing.assert_allclose(add, [0.0, 0.02], atol=1e-15)


@pytest.mark.slow
def test_the_script_runs_each_variant_paired_against_mi(tmp_path, capsys):
    args = ["--object", "block", "--runs", "2", "--touches", "4", "--candidates", "40"]
    assert oracle.main([*args, "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    heads = [":".join(ln.split(":")[:2]) for ln in lines]
    assert heads == [f"{v}: {w}" for v in oracle.VARIANTS for w in ("block", "pooled")]
    assert all("touches to stay" in ln and " of 2)" in ln for ln in lines[::2])
    with pytest.raises(SystemExit) as bad:
        oracle.main(["--variants", "psychic", "--out", str(tmp_path / "x")])
    assert bad.value.code == 2


def test_both_is_the_planner_oracle_with_the_transplant_search():
    from envs.objects import resolve_object

    mesh = resolve_object("block").reference_mesh
    agent = oracle.both(mesh, np.random.default_rng(0))
    assert isinstance(agent, oracle.PlannerOracle)
    assert isinstance(agent.searcher, oracle.TransplantSearch)


@pytest.mark.slow
def test_the_script_runs_on_the_arm_and_table(tmp_path, capsys):
    args = ["--env", "TactilePoseArm-v0", "--task", "table", "--object", "block", "--runs", "1"]
    more = ["--touches", "3", "--candidates", "40", "--variants", "both", "--workers", "1"]
    assert oracle.main([*args, *more, "--out", str(tmp_path / "arm")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split(":")[0] for ln in lines] == ["both", "both"]
    config = (tmp_path / "arm" / "block" / "config.json").read_text()
    assert '"TactilePoseArm-v0"' in config and '"table"' in config
