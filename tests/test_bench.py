"""The benchmark sections (scripts/_bench_*.py) run and report what the README quotes, tiny.

Timings are not asserted (the machines are shared and noisy); the structure and the sanity of the
numbers are.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from agents import AGENT_NAMES

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

pytestmark = pytest.mark.slow


def test_env_touches_report_rates_and_contacts():
    import _bench_env

    r = _bench_env.bench_touches(n_touches=80)
    assert r["touches"] == 80 and r["touches_per_s"] > 0 and r["touches_per_cpu_s"] > 0
    assert len(r["touches_per_s_by_quarter"]) == 4 and min(r["touches_per_s_by_quarter"]) > 0
    assert 0.3 < r["contact_fraction"] <= 1.0  # rays aimed at faces mostly touch
    assert r["contact_to_surface_m"]["max"] < 0.01


def test_arm_touches_report_rates_and_their_split():
    pytest.importorskip("mink")
    import _bench_arm

    r = _bench_arm.bench_arm(n_touches=40)
    assert r["touches"] == 40 and r["touches_per_s"] > 0
    assert 0.0 < r["reachable_fraction_of_candidates"] < 1.0
    assert sum(r["share_of_wall"].values()) <= 1.0
    assert r["contact_fraction"] > 0.3


def test_tiqf_section_reports_updates_lookahead_and_accuracy():
    import _bench_tiqf

    r = _bench_tiqf.run(np.random.default_rng(0), episodes=2, candidates=20)
    assert set(r["tiqf_update_sequential"]) == {"k5", "k15", "k30"}
    assert r["tiqf_update_sequential"]["k30"]["median_ms"] > 0
    assert r["tiqf_lookahead_20"]["median_ms"] > 0
    assert 0 < r["accuracy_30_sequential"]["median_adi_m"] < 0.05


def test_decision_and_mi_scaling_run_every_agent_and_setting():
    import _bench_agents
    import _bench_belief

    r = _bench_agents.decision(candidates=20, touches=4, repeats=2)
    assert r["candidates"] == 20 and set(r["agents"]) == set(AGENT_NAMES) - {"prior"}
    assert all(a["median_ms"] > 0 for a in r["agents"].values())
    s = _bench_belief.mi_scaling(touches=3, repeats=1)
    assert len(s["decide_median_ms"]) == 16 and set(s["update_median_ms"]) == {
        "K=200",
        "K=500",
        "K=1000",
    }


def test_soak_replays_bit_for_bit():
    import _bench_soak

    r = _bench_soak.run(touches=300, replay=100, warmup=100)
    assert r["mujoco_warnings"] == 0 and r["replay_bit_identical"] is True
    assert r["rss_mb_after_warmup"] > 0 and r["contact_to_surface_max_m"] < 0.01
    with pytest.raises(ValueError, match="warmup"):
        _bench_soak.run(touches=300, warmup=300)


def test_belief_cost_vs_touch_reports_each_block_and_prior():
    import _bench_belief

    r = _bench_belief.cost_vs_touch(touches=4, episodes=1, block=2)
    assert set(r) == {"standard", "global"}
    for prior in r.values():
        assert set(prior["blocks"]) == {"touches_1-2", "touches_3-4"}
        assert all(
            b["update_mean_ms"] > 0 and b["decide_p90_ms"] > 0 for b in prior["blocks"].values()
        )
