"""docs/examples/table_stop.py: the env's probe stops at the table where the agents' touch model
says it does (``agents.touch_model.table_stop``), to about a millimetre."""

from __future__ import annotations

import numpy as np
import pytest
from _examples import load_example


@pytest.mark.slow
def test_the_probe_makes_contact_before_the_tables_stop_and_not_past_it():
    module = load_example("table_stop")
    r = module.stop_zone("block", resets=2, rays=200)
    edges, rays, share = np.array(module.EDGES_MM), np.array(r["rays"]), np.array(r["contact"])
    past, before = edges[1:] <= -1.0, edges[:-1] >= 1.5  # bins wholly past / before the stop
    assert rays[past].sum() >= 20 and rays[before].sum() >= 20
    assert np.nansum(share[past] * rays[past]) / rays[past].sum() <= 0.1  # stopped: misses
    assert np.nansum(share[before] * rays[before]) / rays[before].sum() >= 0.9  # contacts
    assert 0.0 < np.nanmedian(np.array(r["past_mm"])[before]) < 3.0  # the force threshold's press
