"""Property tests (Hypothesis) over actions and TIQF inputs (agents.harness.fuzz's checkers)."""

import functools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.harness import fuzz, fuzz_agents
from envs.actions import validate_action

SETTINGS = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)


@functools.cache
def target(name: str) -> fuzz.Target:
    return fuzz.Target(name, np.random.default_rng(7))


finite = st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=True)


@SETTINGS
@given(st.lists(finite, min_size=3, max_size=3), st.floats(-0.5, 0.5))
def test_any_finite_nonzero_direction_is_a_unit_vector_or_rejected_as_zero(d, x):
    d = np.array(d)
    if not np.any(d):
        with pytest.raises(ValueError, match="nonzero"):
            validate_action([x, 0.0, 0.0, *d])
        return
    _, unit = validate_action([x, 0.0, 0.0, *d])
    squares = [Fraction(float(c)) ** 2 for c in d]  # exact
    reference = [
        math.copysign(math.sqrt(q / sum(squares)), c) for q, c in zip(squares, d, strict=True)
    ]
    # The reference rounds twice (the quotient to a float, then its square root) and so does
    # the code: components near 1 (an ulp of 2.2e-16) may differ by an ulp or two.
    np.testing.assert_allclose(unit, reference, rtol=0, atol=4.5e-16)
    assert abs(np.linalg.norm(unit) - 1.0) < 1e-15


@SETTINGS
@given(
    st.sampled_from(fuzz.OBJECTS),
    st.integers(0, 19_999),
    st.floats(0.0, 5e-3),
    st.sampled_from(fuzz.AIMS),
    st.integers(0, 2**32 - 1),
)
@pytest.mark.slow
def test_origins_near_the_surface_are_touches(name, index, offset, aim, seed):
    t = target(name)
    action = fuzz.near_surface_action(t, index, offset, aim, np.random.default_rng(seed))
    assert fuzz.check_action(t, action, valid=True) in ("contact", "blocked", "miss")


@SETTINGS
@given(
    st.sampled_from(fuzz.OBJECTS[:2]),
    st.sampled_from(fuzz.VALID_ACTIONS + fuzz.INVALID_ACTIONS),
    st.integers(0, 2**32 - 1),
)
@pytest.mark.slow
def test_actions_valid_and_invalid(name, kind, seed):
    t, rng = target(name), np.random.default_rng(seed)
    if kind in fuzz.VALID_ACTIONS:
        assert fuzz.check_action(t, fuzz.valid_action(t, kind, rng), True) != "rejected"
    else:
        assert fuzz.check_action(t, fuzz.invalid_action(kind, rng), False) == "rejected"


@SETTINGS
@given(
    st.sampled_from(fuzz.OBJECTS[2:]),
    st.sampled_from(fuzz.TIQF_KINDS),
    st.integers(0, 2**32 - 1),
)
@pytest.mark.slow
def test_tiqf_inputs(name, kind, seed):
    t = target(name)
    points = fuzz.tiqf_points(t, kind, np.random.default_rng(seed))
    assert fuzz.check_tiqf(t, kind, points) in ("updated", "looked_ahead", "rejected")


@SETTINGS
@given(st.lists(st.floats(allow_subnormal=True), min_size=3, max_size=12))
def test_tiqf_raw_floats_update_or_raise_unchanged(values):
    t = target("block")
    pts = np.array(values[: len(values) // 3 * 3]).reshape(-1, 3)
    with np.errstate(over="ignore", invalid="ignore"):
        dist = np.linalg.norm(pts - t.filter.pose[:3, 3], axis=1)
    far = not np.all(np.isfinite(pts)) or np.any(dist > t.filter.point_range)
    kind = "far" if far else "degenerate"  # accepted iff finite and within range
    assert fuzz.check_tiqf(t, kind, pts) == ("rejected" if far else "updated")


@functools.cache
def agent_target(name: str) -> fuzz_agents.AgentTarget:
    return fuzz_agents.AgentTarget(name, np.random.default_rng(8))


@pytest.mark.slow
@pytest.mark.parametrize("kind", fuzz_agents.OBS_KINDS)
def test_agents_take_the_envs_observations_and_refuse_corrupted_ones_unchanged(kind):
    rng = np.random.default_rng(9)
    want = "accepted" if kind == "valid" else "rejected"
    for _ in range(6):
        assert fuzz_agents.check_observe(agent_target("block"), kind, rng) == want


@pytest.mark.slow
def test_run_reports_no_unexpected_outcome():
    counts, unexpected = fuzz.run(150, np.random.default_rng(1), objects=("bracket", "bottle"))
    assert unexpected == [] and sum(sum(c.values()) for c in counts.values()) == 150
    assert "| **all** | 150 |" in fuzz.table(counts)
