"""Why did a belief agent fail? Each failed run of a batch replayed, its answer weighed against
the truth under the agent's own model.

    python docs/examples/failure_kinds.py docs/tasks30/global/block docs/arm_table/mug

For every run of ``--criterion`` (a belief agent: ``mi``, ``mi_random``) whose error by the batch's
success metric is 1 cm or more at its last touch, the episode is played again from its seed (the
same touches) and, at that touch, three poses are scored by the belief's log posterior L
(:meth:`agents.belief.PoseBelief.log_posterior`, every touch, misses included): the agent's
answer, the belief's best hypothesis, and the most likely pose *near the truth* (ADD below
``--near`` of it: the truth, ``--perturb`` poses a few mm and degrees off it, the truth's
point-to-plane ICP refinement from the contacts). The truth itself is not that pose: with noisy
touches the maximum of L lies a few nats above the truth's value even when the model is right.

A failure is

* *inference* when L(near truth) > L(answer) + 1 nat: the agent's own model prefers a pose the
  belief did not settle on (a sampler's, a mode search's or an estimator's failure);
* *evidence* when L(near truth) < L(answer) − 1 nat: the touches favour the wrong pose (more or
  other touches, or a better touch model, are needed);
* *ambiguous* in between: the touches do not tell the two apart;
* *no contact* when the agent never touched the object (a search failure).

With ``--every-touch`` every run (or those given with ``--runs``) is weighed at every touch
whose error is 1 cm or more, and printed as a strip, one mark per touch: ``.`` below 1 cm,
``0`` no contact yet, ``I`` inference, ``a`` ambiguous, ``E`` evidence, each followed by a digit
d: the belief held at least d / 10 of its mass within ``--wide`` (ADD, 3 cm by default) of the
truth. It shows where the touches until the error stays below 1 cm go: ``I0`` touches are the
search's or the sampler's (the truth's neighbourhood is more likely and the belief holds none of
it), ``a``/``E`` touches the evidence's (the planner's or the touch model's).

    python docs/examples/failure_kinds.py docs/tasks30/global/block --every-touch --runs 0,1,2
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from agents.belief_moves import offsets_to_poses
from agents.harness.cli import Parser
from agents.harness.results import SUCCESS_ADI_M, load_results, success_column
from agents.harness.rollout import EpisodeRunner, EpisodeSpec, RolloutSettings
from agents.mode_search import refine_poses
from tiqf.metrics import add
from tiqf.quaternion import pose_to_matrix

MARGIN = 1.0
"""Nats between L(near truth) and L(answer) that make a failure *inference* or *evidence*."""

WIDE = 0.03
"""ADD (m) of the wider neighbourhood of the truth whose belief mass ``--every-touch`` prints."""


def near_truth(belief, truth: np.ndarray, near: float, n: int, rng) -> float:
    """The largest log posterior (nats) of the poses near ``truth`` (4, 4) (module docstring):
    ``n`` poses off it by N(0, 3 mm) per axis and N(0, 2°) per Euler angle, and its ICP
    refinement (8 iterations), projected onto the table on the ``table`` task."""
    offsets = np.hstack([rng.normal(0.0, 0.003, (n, 3)), rng.normal(0.0, np.radians(2.0), (n, 3))])
    poses = np.concatenate([truth[None], truth @ offsets_to_poses(np.eye(4), offsets)])
    contacts = belief.points[belief.contact]
    if len(contacts) >= 3:
        poses = np.concatenate([poses, refine_poses(truth[None], contacts, belief.surface, 8)])
    poses = belief.project(poses)
    points = belief.surface.points[::50]
    close = np.array([add(truth, P, points) < near for P in poses])
    return float(np.max(np.where(close, belief.log_posterior(poses), -np.inf)))


def weigh(agent, truth: np.ndarray, error: float, near: float, n: int, wide: float) -> dict:
    """The belief agent's answer at this touch weighed against the pose near ``truth`` (4, 4)
    (module docstring): ``error_m`` (``error``, m), ``contacts``, ``confidence``,
    ``mass_near_truth`` (the belief's mass within 1 cm of the truth, ADD), ``mass_within_wide``
    (within ``wide`` m), ``kind`` and the gaps ``truth_minus_answer``, ``truth_minus_best``
    (nats; NaN with no contact)."""
    b = agent.belief
    out = {"error_m": float(error), "contacts": int(b.contact.sum())}
    out["confidence"] = float(agent.confidence)
    out["mass_near_truth"] = float(b.confidence(truth))
    out["mass_within_wide"] = float(b.confidence(truth, wide))
    if out["contacts"] == 0:
        nan = float("nan")
        return out | {"kind": "no contact", "truth_minus_answer": nan, "truth_minus_best": nan}
    answer, best = b.log_posterior(np.stack([agent.estimate, b.best()]))
    top = near_truth(b, truth, near, n, np.random.default_rng(0))
    gap = top - answer  # L(near truth) − L(answer), nats
    kind = "inference" if gap > MARGIN else ("evidence" if gap < -MARGIN else "ambiguous")
    return out | {"kind": kind, "truth_minus_answer": gap, "truth_minus_best": top - best}


class _Touches:
    """Episode hooks that weigh the answer against the truth after the touches ``touches``
    (a set; None: every touch), those below 1 cm only marked ``solved``."""

    def __init__(self, touches, metric: str, near: float, n: int, wide: float) -> None:
        self.touches, self.metric, self.near, self.n, self.wide = touches, metric, near, n, wide
        self.out: dict[int, dict] = {}

    def on_reset(self, obs, info, agent) -> None:
        if not hasattr(agent, "belief"):
            raise ValueError(f"{type(agent).__name__} has no belief: expected mi or mi_random")
        self.truth = pose_to_matrix(np.asarray(info["object_pose"], dtype=float))

    def before_touch(self, touch, action, agent) -> None:
        pass

    def after_touch(self, touch, obs, info, agent, row) -> None:
        if self.touches is not None and touch not in self.touches:
            return
        error = float(row[self.metric])
        if error < SUCCESS_ADI_M:
            self.out[touch] = {"error_m": error, "kind": "solved"}
            return
        self.out[touch] = weigh(agent, self.truth, error, self.near, self.n, self.wide)


def _batch(batch: str | Path, criterion: str):
    """(settings, metric column, run seeds, {run: error (m) at the last touch} of
    ``criterion``) of the batch directory ``batch``."""
    batch = Path(batch)
    config = json.loads((batch / "config.json").read_text())
    settings = RolloutSettings(**config["settings"])
    metric = success_column(config["success_metric"])
    results = load_results(batch / "results.csv")
    if criterion not in results.data:
        raise ValueError(f"no rows of criterion {criterion!r} in {batch}/results.csv")
    last = results.at(criterion, metric, settings.touches)  # (R,), NaN: a run not finished
    errors = {int(r): float(e) for r, e in zip(results.runs, last, strict=True) if np.isfinite(e)}
    return settings, metric, config["run_seeds"], errors


def classify(batch: str | Path, criterion: str = "mi", near: float = 0.005, n: int = 300):
    """One dict per failed run of ``criterion`` in the batch directory ``batch`` (its
    ``config.json`` and ``results.csv``): ``run`` and :func:`weigh`'s keys at the last touch
    (module docstring)."""
    settings, metric, seeds, errors = _batch(batch, criterion)
    runner, out = EpisodeRunner(settings), []
    for run in sorted(run for run, error in errors.items() if error >= SUCCESS_ADI_M):
        hooks = _Touches({settings.touches}, metric, near, n, WIDE)
        runner.run(EpisodeSpec(criterion=criterion, run=run, seed=seeds[run]), hooks)
        out.append({"run": run} | hooks.out[settings.touches])
    return out


def timeline(
    batch, criterion: str = "mi", runs=None, near: float = 0.005, n: int = 100, wide: float = WIDE
) -> dict[int, list[dict]]:
    """Every touch of the runs ``runs`` (None: all) of ``criterion`` in ``batch``, replayed:
    {run: one dict per touch, :func:`weigh`'s keys, or ``kind`` "solved" and ``error_m``
    below 1 cm} (module docstring, ``--every-touch``)."""
    settings, metric, seeds, errors = _batch(batch, criterion)
    chosen = sorted(errors) if runs is None else list(runs)
    unknown = sorted(set(chosen) - set(errors))
    if unknown:
        raise ValueError(f"runs {unknown} are not in {batch}/results.csv")
    runner, out = EpisodeRunner(settings), {}
    for run in chosen:
        hooks = _Touches(None, metric, near, n, wide)
        runner.run(EpisodeSpec(criterion=criterion, run=run, seed=seeds[run]), hooks)
        out[run] = [hooks.out[t] for t in range(1, settings.touches + 1)]
    return out


MARKS = {"solved": ".", "no contact": "0", "inference": "I", "ambiguous": "a", "evidence": "E"}
"""The ``--every-touch`` strip's mark of each kind."""


def strip(touches: list[dict]) -> str:
    """The ``--every-touch`` strip of one run (module docstring)."""
    marks = []
    for t in touches:
        mark = MARKS[t["kind"]]
        if t["kind"] in ("inference", "ambiguous", "evidence"):
            mark += str(min(9, int(10 * t["mass_within_wide"])))
        marks.append(f"{mark:2s}")
    return " ".join(marks)


def _runs(text: str) -> list[int]:
    """``--runs``: comma-separated run indices."""
    try:
        runs = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected run indices, e.g. 0,3,7") from None
    if any(r < 0 for r in runs):
        raise argparse.ArgumentTypeError(f"{text!r}: expected run indices >= 0")
    return runs


def _print_failures(batch, args) -> None:
    rows = classify(batch, args.criterion, args.near, args.perturb)
    kinds = [r["kind"] for r in rows]
    counts = {k: kinds.count(k) for k in ("inference", "ambiguous", "evidence", "no contact")}
    print(f"{batch}: {len(rows)} failures: {counts}")
    for r in rows:
        print(
            f"  run {r['run']}: {1e3 * r['error_m']:.1f} mm, {r['kind']}, L(near truth) − "
            f"L(answer) {r['truth_minus_answer']:+.1f} nats, mass near the truth "
            f"{r['mass_near_truth']:.2f}, confidence {r['confidence']:.2f}"
        )


def _print_timeline(batch, args) -> None:
    runs = timeline(batch, args.criterion, args.runs, args.near, args.perturb, args.wide)
    counts = dict.fromkeys(MARKS, 0)
    print(f"{batch}: every touch ({', '.join(f'{m} {k}' for k, m in MARKS.items())})")
    for run, touches in runs.items():
        print(f"  run {run:3d}: {strip(touches)}")
        for t in touches:
            counts[t["kind"]] += 1
    print(f"  touches: {counts}")


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=__doc__.splitlines()[0])
    p.add_argument("batches", nargs="+", help="batch directories (config.json, results.csv)")
    p.add_argument("--criterion", default="mi")
    p.add_argument("--near", type=float, default=0.005, help="ADD (m) that counts as near")
    p.add_argument("--perturb", type=int, default=300, help="poses tried near the truth")
    p.add_argument("--every-touch", action="store_true", help="a strip per run (module doc)")
    p.add_argument("--runs", type=_runs, default=None, help="with --every-touch: e.g. 0,3,7")
    p.add_argument("--wide", type=float, default=WIDE, help="ADD (m) of the strip's digit")
    args = p.parse_args(argv)
    try:
        for batch in args.batches:
            (_print_timeline if args.every_touch else _print_failures)(batch, args)
    except ValueError as err:
        p.fail(err)  # one line, exit 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
