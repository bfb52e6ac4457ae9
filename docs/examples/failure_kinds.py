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
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from agents.belief_moves import offsets_to_poses
from agents.harness.rollout import EpisodeRunner, EpisodeSpec, RolloutSettings
from agents.mode_search import refine_poses
from tiqf.metrics import add
from tiqf.quaternion import pose_to_matrix

MARGIN = 1.0
"""Nats between L(near truth) and L(answer) that make a failure *inference* or *evidence*."""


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


class _LastTouch:
    """Episode hooks that weigh the answer against the truth at the episode's last touch."""

    def __init__(self, touches: int, metric: str, near: float, n: int) -> None:
        self.touches, self.metric, self.near, self.n = touches, metric, near, n
        self.out: dict = {}

    def on_reset(self, obs, info, agent) -> None:
        if not hasattr(agent, "belief"):
            raise ValueError(f"{type(agent).__name__} has no belief: expected mi or mi_random")
        self.truth = pose_to_matrix(np.asarray(info["object_pose"], dtype=float))

    def before_touch(self, touch, action, agent) -> None:
        pass

    def after_touch(self, touch, obs, info, agent, row) -> None:
        if touch != self.touches:
            return
        b = agent.belief
        answer, best = b.log_posterior(np.stack([agent.estimate, b.best()]))
        self.out = {"error_m": float(row[self.metric]), "contacts": int(b.contact.sum())}
        self.out["confidence"] = float(agent.confidence)
        self.out["mass_near_truth"] = float(b.confidence(self.truth))
        if self.out["contacts"] == 0:
            nan = float("nan")
            self.out |= {"kind": "no contact", "truth_minus_answer": nan, "truth_minus_best": nan}
            return
        top = near_truth(b, self.truth, self.near, self.n, np.random.default_rng(0))
        gap = top - answer  # L(near truth) − L(answer), nats
        kind = "inference" if gap > MARGIN else ("evidence" if gap < -MARGIN else "ambiguous")
        self.out |= {"kind": kind, "truth_minus_answer": gap, "truth_minus_best": top - best}


def classify(batch: str | Path, criterion: str = "mi", near: float = 0.005, n: int = 300):
    """One dict per failed run of ``criterion`` in the batch directory ``batch`` (its
    ``config.json`` and ``results.csv``): ``run``, ``error_m``, ``contacts``, ``confidence``,
    ``mass_near_truth``, ``kind`` and the gaps ``truth_minus_answer``, ``truth_minus_best``
    (nats; module docstring)."""
    batch = Path(batch)
    config = json.loads((batch / "config.json").read_text())
    settings = RolloutSettings(**config["settings"])
    metric = config["success_metric"] + "_m"
    with open(batch / "results.csv", newline="") as f:
        last = [
            r
            for r in csv.DictReader(f)
            if r["criterion"] == criterion and int(r["touch"]) == settings.touches
        ]
    if not last:
        raise ValueError(f"no rows of criterion {criterion!r} in {batch}/results.csv")
    runner, out = EpisodeRunner(settings), []
    for r in sorted(last, key=lambda r: int(r["run"])):
        if float(r[metric]) < 0.01:
            continue
        run = int(r["run"])
        hooks = _LastTouch(settings.touches, metric, near, n)
        runner.run(EpisodeSpec(criterion=criterion, run=run, seed=config["run_seeds"][run]), hooks)
        out.append({"run": run} | hooks.out)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("batches", nargs="+", help="batch directories (config.json, results.csv)")
    p.add_argument("--criterion", default="mi")
    p.add_argument("--near", type=float, default=0.005, help="ADD (m) that counts as near")
    p.add_argument("--perturb", type=int, default=300, help="poses tried near the truth")
    args = p.parse_args()
    for batch in args.batches:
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


if __name__ == "__main__":
    main()
