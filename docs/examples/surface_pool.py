"""How many of `mi`'s candidates can it use? Box-face rays against surface-aimed rays.

    python docs/examples/surface_pool.py --objects ycb:scissors,bracket --task global

For each object, ``--episodes`` resets of the task; at each, the belief agent's first
decision's candidates (``agent.last_decision``) are drawn twice from its prior belief: every
one on a box face of its hypothesis (``surface_share=0``) and every one aimed at a surface
sample of its hypothesis (``surface_share=1``, :class:`agents.candidates.SurfaceAim`).
Prints the share of each kind that hits its own hypothesis robustly (the agent's pool: incidence
and 1 cm sideways, :meth:`agents.geometry.RayCaster.robust_hits_object_frame`). A thin object
(the scissors' blades and loops) fills little of its box, so few box-face rays reach it. No
MuJoCo touch is made: the env only draws the prior.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np

import envs  # noqa: F401  (registers the envs)
from agents import make_agent


def pool_shares(name: str, task: str, episodes: int, seed: int = 0) -> dict:
    """Shares (in [0, 1]) of the first decision's candidates in the pool, averaged over
    ``episodes`` resets: keys ``box`` (box-face rays) and ``surface`` (surface-aimed rays)."""
    env = gymnasium.make("TactilePose-v0", object=name, task=task)
    shares = {"box": [], "surface": []}
    for episode in range(episodes):
        obs, info = env.reset(seed=seed + episode)
        for key, share in (("box", 0.0), ("surface", 1.0)):
            rng = np.random.default_rng(seed + episode)
            agent = make_agent(
                "mi",
                env.unwrapped.object_mesh,
                rng,
                task=info["task"],
                surface_share=share,
                surface_from="start",  # at the first decision too (the default waits for a contact)
            )
            agent.reset(obs, info)
            agent.act()  # scores only the pool's rays: the others are -inf
            scores = agent.last_decision.scores[: agent.n_candidates]  # (C,) without search rays
            shares[key].append(float(np.mean(np.isfinite(scores))))
    env.close()
    return {key: float(np.mean(v)) for key, v in shares.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default="ycb:scissors,ycb:adjustable_wrench,ycb:mug,bracket,block")
    p.add_argument("--task", default="standard")
    p.add_argument("--episodes", type=int, default=4)
    args = p.parse_args()
    for name in args.objects.split(","):
        r = pool_shares(name, args.task, args.episodes)
        print(
            f"{name}: candidates that hit their hypothesis robustly: box-face "
            f"{100 * r['box']:.0f} %, surface-aimed {100 * r['surface']:.0f} %"
        )


if __name__ == "__main__":
    main()
