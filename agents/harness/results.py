"""A batch's ``results.csv`` loaded for reports: per-criterion (runs, touches) arrays.

:func:`load_results` reads the CSV (columns :data:`agents.harness.rollout.CSV_COLUMNS`, one row
per episode x touch) into :class:`Results`; the constants here fix the report's checkpoints,
order, labels and success metrics, shared by :mod:`agents.harness.report`,
:mod:`agents.harness.tables`, :mod:`agents.harness.failures`, :mod:`agents.harness.plots`,
:mod:`agents.harness.claims` and :mod:`agents.harness.comparison`. Errors stay in SI units (m,
deg for rotation).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents import AGENT_NAMES
from agents.harness.rollout import CSV_COLUMNS

CHECKPOINTS = (5, 10, 15, 20, 30)
"""Touch counts at which the tables and box plots report the error distribution."""

SUCCESS_ADI_M = 0.01
"""The accuracy bar of every success rate and touches-to-1-cm count: error < 1 cm (m), measured
by the batch's success metric (:data:`SUCCESS_METRICS`); the paper's is ADI."""

SUCCESS_METRICS = {"add": "add_m", "adi": "adi_m"}
"""Success metric name -> its ``results.csv`` column (m). ``add`` (ADD, mean distance of the
model points) for objects without symmetry, ``adi`` (ADD-S = ADI, mean distance to the closest
model point) for symmetric ones: the BOP convention (Hinterstoisser et al. 2012). ADI counts
poses that differ by a symmetry as equal, so on an object without symmetry it passes wrong poses
(a flipped or rotated object whose surface overlaps the truth's)."""

METRIC_NAMES = {"add": "ADD", "adi": "ADI"}
"""Success metric name -> how tables name it."""

SUCCESS_TOUCH = 15
"""Touch count at which success rates are reported (the paper's ~15 touches)."""

CRITERIA_ORDER = ("prior", *(a for a in AGENT_NAMES if a != "prior"))
"""Canonical order (and colour index) of the criteria in tables and plots: ``prior`` (the
no-touch baseline) first, then :data:`agents.AGENT_NAMES`; other names follow, sorted."""

LABELS = {
    "prior": "prior (no touch)",
    "kl": "KL",
    "renyi": "Rényi (α=0.3)",
    "fisher": "Fisher",
    "bhattacharyya": "Bhattacharyya",
    "wasserstein": "Wasserstein",
    "eig": "EIG",
    "random": "random",
    "mi": "MI (belief)",
    "mi_random": "random (belief)",
}

METRICS = (
    "pos_err_m",
    "rot_err_deg",
    "add_m",
    "adi_m",
    "decide_ms",
    "update_ms",
    "rot_nees",
    "converged",
)
ICP_METRICS = ("icp_pos_err_m", "icp_rot_err_deg", "icp_add_m", "icp_adi_m")
MOVED_METRICS = ("object_moved_m", "object_moved_deg")
"""How far the true pose moved since reset (m, deg; ``object_dynamics="free"``); 0 in a file
written before the columns existed (:data:`OLD_COLUMNS`), whose object was fixed, or where the
cells are empty."""
OLD_COLUMNS = tuple(c for c in CSV_COLUMNS if c not in MOVED_METRICS)
"""The header of ``results.csv`` before :data:`MOVED_METRICS` (still loaded)."""
PRE_ARM_COLUMNS = tuple(c for c in OLD_COLUMNS if c not in ("reachable", "arm_contact"))
"""The header before the arm's ``reachable`` and ``arm_contact`` columns too (still loaded; the
report does not read those two)."""


@dataclass
class Results:
    """Per-criterion error arrays, shape (runs, touches), NaN where a run did not finish.

    Attributes:
        criteria: criterion names in report order.
        touches: (T,) touch counts 1..T present in the CSV.
        runs: (R,) run indices present.
        data: ``data[criterion][metric]`` -> (R, T) float array for every metric in
            :data:`METRICS`, :data:`ICP_METRICS` and :data:`MOVED_METRICS`.
        seeds: ``seeds[criterion]`` -> (R,) int64 per-run seed, -1 for a run not in the CSV
            (empty when built by hand).
    """

    criteria: list[str]
    touches: np.ndarray
    runs: np.ndarray
    data: dict[str, dict[str, np.ndarray]]
    seeds: dict[str, np.ndarray] = field(default_factory=dict)

    def at(self, criterion: str, metric: str, touch: int) -> np.ndarray:
        """(R,) values of ``metric`` at touch count ``touch`` (NaN for missing runs)."""
        idx = np.searchsorted(self.touches, touch)
        if idx >= len(self.touches) or self.touches[idx] != touch:
            raise ValueError(f"touch {touch} not in results (touches 1..{self.touches[-1]})")
        return self.data[criterion][metric][:, idx]


def load_results(csv_path: str | Path) -> Results:
    """Read ``results.csv`` into :class:`Results`; ValueError on a wrong header or no rows (the
    headers :data:`OLD_COLUMNS` and :data:`PRE_ARM_COLUMNS` load with 0 for
    :data:`MOVED_METRICS`)."""
    path = Path(csv_path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) not in (CSV_COLUMNS, OLD_COLUMNS, PRE_ARM_COLUMNS):
            raise ValueError(f"{path}: header {reader.fieldnames} != expected {list(CSV_COLUMNS)}")
        rows = list(reader)
    if not rows:
        raise ValueError(f"{path}: no data rows")
    names = {r["criterion"] for r in rows}
    criteria = [c for c in CRITERIA_ORDER if c in names] + sorted(names - set(CRITERIA_ORDER))
    runs = np.array(sorted({int(r["run"]) for r in rows}))
    touches = np.array(sorted({int(r["touch"]) for r in rows}))
    shape = (len(runs), len(touches))
    columns = METRICS + ICP_METRICS + MOVED_METRICS
    data = {c: {m: np.full(shape, np.nan) for m in columns} for c in criteria}
    seeds = {c: np.full(len(runs), -1, dtype=np.int64) for c in criteria}
    run_idx = {int(r): i for i, r in enumerate(runs)}
    touch_idx = {int(t): i for i, t in enumerate(touches)}
    for r in rows:
        cell = (run_idx[int(r["run"])], touch_idx[int(r["touch"])])
        seeds[r["criterion"]][cell[0]] = int(r["seed"])
        for m in METRICS + ICP_METRICS:
            data[r["criterion"]][m][cell] = float(r[m])
        for m in MOVED_METRICS:  # absent or empty (an older or hand-written file): fixed, 0
            data[r["criterion"]][m][cell] = float(r.get(m) or 0.0)
    return Results(criteria=criteria, touches=touches, runs=runs, data=data, seeds=seeds)


def success_column(success_metric: str) -> str:
    """The ``results.csv`` column (m) of ``success_metric`` ("add" or "adi"); ValueError else."""
    if success_metric not in SUCCESS_METRICS:
        raise ValueError(
            f"success_metric must be one of {sorted(SUCCESS_METRICS)}, got {success_metric!r}"
        )
    return SUCCESS_METRICS[success_metric]


def checkpoints(max_touch: int) -> list[int]:
    """Checkpoints <= ``max_touch`` from :data:`CHECKPOINTS`, plus ``max_touch`` itself."""
    pts = [c for c in CHECKPOINTS if c <= max_touch]
    return pts if pts and pts[-1] == max_touch else [*pts, max_touch]


def touches_to_reach(err: np.ndarray, touches: np.ndarray, threshold: float) -> np.ndarray:
    """(R,) first touch count with ``err`` < ``threshold`` per run; inf if never reached.

    Args:
        err: (R, T) error per run and touch (m; NaN counts as not below). touches: (T,) touch
            counts. threshold: m.
    """
    below = err < threshold
    first = np.where(below.any(axis=1), touches[np.argmax(below, axis=1)], np.inf)
    return first.astype(float)
