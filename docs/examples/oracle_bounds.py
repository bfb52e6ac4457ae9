"""How far could better planning, or better mode proposals, take `mi`? Oracle variants, paired.

    python docs/examples/oracle_bounds.py --task global --object bunny,block --runs 30 --seed 1 \\
        --out /tmp/oracles
    python docs/examples/oracle_bounds.py --env TactilePoseArm-v0 --task table \\
        --object ycb:mug,ycb:adjustable_wrench --touches 15 --out /tmp/oracles_arm

Runs `mi` and oracle variants of it on the same paired runs (the harness's batch, one folder per
object under ``--out``), then prints, per object and pooled, each variant against `mi` as
``paired_batches.py`` does: success at the last touch (ADD < 1 cm), runs won / lost (with the
sign test when pooled), and the mean touches until ADD stays below 1 cm with the two-sided
Wilcoxon p of the paired counts (a run that never stays counts as T + 1).

Each variant reads the true pose from the env's reset ``info["object_pose"]`` (nothing a robot
has) and uses it in one place only; the belief, its update and the estimate are `mi`'s:

* ``planner``: once the belief holds a contact and more than 5 % of its ``n_plan`` planning draws
  lie 1 cm (ADD) or more from the truth, the ray among `mi`'s candidates with the largest
  E_{z ~ p(z | truth)}[log p(z | truth) − log p(z | wrong draws)] (:func:`evidence_against`): the
  touch whose outcome, drawn from the truth, most refutes the belief's wrong part. Otherwise
  `mi`'s own choice. What planning alone could still gain.
* ``proposal``: the mode search's starts (:meth:`agents.mode_search.ModeSearch.starts`) include
  the truth turned by up to 15° and moved by up to 20 mm (uniform, a fresh draw each search),
  refined by the same ICP and kept by the same rule as any start (within ``margin`` nats of the
  belief's best hypothesis, and not yet held). What a search that always proposes the right
  mode's basin could gain.
* ``transplant``: the exact truth is the search's new mode whenever its log posterior is within
  ``margin`` of the belief's best hypothesis and the belief holds under ``represented`` of its
  mass within 1 cm of it (the evidence still decides whether it stays). An upper bound of
  ``proposal``: the exact truth also fixes the directions a few contacts leave free.
* ``both``: the ``planner`` and the ``transplant`` oracles together: the truth offered to the
  belief and the touches chosen to refute its wrong part. What is left is the belief's update
  and estimate with these touches.

The split by ADD treats a symmetric object's equivalent poses as wrong: use objects without
symmetry (the bunny, the block, the bracket).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from agents import make_agent
from agents.base import Decision
from agents.belief_agent import BeliefAgent
from agents.harness.cli import Parser
from agents.harness.results import SUCCESS_ADI_M
from agents.mode_search import ModeSearch
from agents.plan_modes import MODE_POINTS_STRIDE
from agents.resampling import systematic
from tiqf import metrics
from tiqf.quaternion import pose_to_matrix

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:  # the batch's workers import this module; it imports paired_batches
    sys.path.insert(0, HERE)
import paired_batches  # noqa: E402

VARIANTS = ("planner", "proposal", "transplant", "both")
WRONG_SHARE = 0.05
"""The planner oracle acts while more than this share of the planning draws is 1 cm off."""
PERTURB = (0.02, 15.0)
"""The proposal oracle's start: the truth moved by up to this (m) and turned by up to this (deg)."""
NODES, NODE_WEIGHTS = np.polynomial.hermite_e.hermegauss(9)  # E over N(0, 1), 9 nodes
NODE_WEIGHTS = NODE_WEIGHTS / NODE_WEIGHTS.sum()


def evidence_against(along: np.ndarray, sigma: float, floor: float = 0.01) -> np.ndarray:
    """(C,) nats: E_{z ~ p(z | truth)}[log p(z | truth) − log p(z | wrong)] per ray.

    Args:
        along: (1 + W, C) predicted travel (m, NaN: a miss) of the truth (row 0) and of W wrong
            poses (equal weights) on C rays. sigma: the travel's noise (m).
        floor: the outcome model's robust share: p = (1 − floor) p_model + floor U, U a uniform
            density over 0.5 m for a travel, 1 for a miss.
    """
    truth, wrong = along[0], along[1:]
    hit = np.isfinite(wrong)
    out = np.empty(along.shape[1])
    miss = ~np.isfinite(truth)
    out[miss] = -np.log((1.0 - floor) * np.mean(~hit[:, miss], axis=0) + floor)  # truth: a miss
    c = np.flatnonzero(~miss)
    z = truth[c][None] + sigma * NODES[:, None]  # (J, c) travels drawn from the truth
    d = (z[:, None] - np.where(hit[:, c], wrong[:, c], np.inf)[None]) / sigma  # (J, W, c)
    norm = 1.0 / (np.sqrt(2.0 * np.pi) * sigma)
    p_wrong = norm * np.mean(np.exp(-0.5 * d**2), axis=1)  # (J, c)
    p_truth = norm * np.exp(-0.5 * NODES**2)[:, None]  # (J, 1)
    u = floor / 0.5
    out[c] = NODE_WEIGHTS @ (np.log((1 - floor) * p_truth + u) - np.log((1 - floor) * p_wrong + u))
    return out


class _Knows(BeliefAgent):
    """`mi` that keeps the episode's true pose (4, 4) from the reset info, for its searcher."""

    def reset(self, obs, info=None, rng=None):
        self.truth = pose_to_matrix(np.asarray(info["object_pose"], dtype=np.float64))
        if isinstance(self.searcher, _TruthSearch):
            self.searcher.truth = self.truth
        super().reset(obs, info, rng)


class PlannerOracle(_Knows):
    """The ``planner`` variant (module docstring)."""

    def _decide(self) -> Decision:
        b = self.belief
        if not b.contact.any():
            return super()._decide()
        poses = b.poses[systematic(b.weights, self.config.n_plan, self.rng)]
        points = b.surface.points[::MODE_POINTS_STRIDE]
        add = np.array([metrics.add(self.truth, T, points) for T in poses])  # (P,) m
        wrong = poses[add >= SUCCESS_ADI_M]
        if len(wrong) <= WRONG_SHARE * len(poses):
            return super()._decide()
        rays, hit = self._candidates(self.estimate)
        pool = np.flatnonzero(hit) if hit.any() else np.arange(len(rays))
        along, _ = self._planning_travel(rays[pool], np.concatenate([self.truth[None], wrong]))
        scores = np.full(len(rays), -np.inf)
        sigma = self.config.plan_sigma * self.sensor.std
        scores[pool] = evidence_against(along, sigma)  # as mi's planner compares
        return Decision(rays, scores, int(np.argmax(scores)))


class _TruthSearch(ModeSearch):
    truth: np.ndarray


class ProposalSearch(_TruthSearch):
    """The ``proposal`` variant's mode search (module docstring)."""

    def starts(self, belief, rng, twins_only=False):
        T = self.truth.copy()
        axis = rng.normal(size=3)
        turn = np.deg2rad(PERTURB[1]) * rng.uniform() * axis / np.linalg.norm(axis)
        T[:3, :3] = Rotation.from_rotvec(turn).as_matrix() @ T[:3, :3]
        shift = rng.normal(size=3)
        T[:3, 3] += PERTURB[0] * rng.uniform() * shift / np.linalg.norm(shift)
        near = belief.project(T[None])  # on the table task: onto the table
        return np.concatenate([super().starts(belief, rng, twins_only), near])


class TransplantSearch(_TruthSearch):
    """The ``transplant`` variant's mode search (module docstring)."""

    def find(self, belief, rng, twins_only=False):
        if int(belief.contact.sum()) >= self.min_contacts:
            lp = float(belief.log_posterior(self.truth[None])[0])
            close = lp > float(np.max(belief.log_lik)) - self.margin
            if close and belief.confidence(self.truth) < self.represented:
                return self.truth.copy()
        return super().find(belief, rng, twins_only)


def _variant(cls, search=None):
    def factory(mesh, rng, task=None, **fields):
        agent = make_agent("mi", mesh, rng, task=task, **fields)
        agent.__class__ = cls
        if search is not None:
            agent.searcher.__class__ = search
        return agent

    return factory


planner = _variant(PlannerOracle)
proposal = _variant(_Knows, ProposalSearch)
transplant = _variant(_Knows, TransplantSearch)
both = _variant(PlannerOracle, TransplantSearch)


def compare(out: Path, variants: list[str], touch: int) -> list[str]:
    """Lines: per object and pooled, each variant against `mi` in the batches under ``out``
    (``paired_batches.compare`` of the two agents of each batch, at ``touch``)."""
    lines = []
    for v in variants:
        result = paired_batches.compare(out, out, "mi", touch, f"oracle_bounds:{v}")
        lines += [f"{v}: {line}" for line in paired_batches.report(result, touch)]
    return lines


def main(argv: list[str] | None = None) -> int:
    from agents.harness.batch import BatchConfig
    from agents.harness.objects_batch import run_objects
    from agents.harness.rollout import RolloutSettings

    p = Parser(description=__doc__)
    p.add_argument("--env", default="TactilePose-v0", help="TactilePose-v0 or TactilePoseArm-v0")
    p.add_argument("--task", default="global")
    p.add_argument("--object", default="bunny,block")
    p.add_argument("--variants", default=",".join(VARIANTS))
    p.add_argument("--runs", type=int, default=30)
    p.add_argument("--touches", type=int, default=20)
    p.add_argument("--candidates", type=int, default=500)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    objects = [o for o in args.object.split(",") if o]
    try:
        if not variants or set(variants) - set(VARIANTS):
            raise ValueError(f"--variants {args.variants!r}: expected some of {VARIANTS}")
        settings = RolloutSettings(
            env=args.env,
            object=objects[0],
            task=args.task,
            touches=args.touches,
            candidates=args.candidates,
        )
        criteria = ("mi", *(f"oracle_bounds:{v}" for v in variants))
        config = BatchConfig(
            criteria=criteria,
            runs=args.runs,
            seed=args.seed,
            workers=args.workers,
            videos=0,
            settings=settings,
        )
        run_objects(config, objects, args.out, existing="overwrite")
    except ValueError as err:
        p.fail(err)  # one line, exit 2
    print("\n".join(compare(args.out, variants, args.touches)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
