"""How soon do agents touch the object at all? Paired episodes played until the first contact.

    python docs/examples/first_contact.py --task global --object bracket --agents mi,mi_random

Plays every agent of ``--agents`` (names :func:`agents.make_agent` accepts, a
``package.module:Factory`` included) on the same ``--episodes`` episodes (seeds ``--seed``,
``--seed`` + 1, ...; each agent's generator seeded with the episode's seed, as the harness
does) until its first contact or ``--touches`` touches, and prints per agent the share of the
episodes touched by touch 1, 5, 10, 15 and 20, the mean touch of the first contact (T + 1 when
none) and, against the first agent, the Wilcoxon p of the paired first-contact touches. The
shares compare with ``docs/examples/search_bound.py``'s greedy coverage and its bound on any
agent. Only the search is played: no touch after the first contact, so it is much cheaper than
a batch of whole episodes.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from scipy.stats import wilcoxon  # noqa: E402

import envs  # noqa: E402,F401  (registers TactilePose-v0)
from agents import make_agent  # noqa: E402


def first_contacts(env, name: str, seeds: list[int], touches: int) -> np.ndarray:
    """(E,) touch (1-based) of agent ``name``'s first contact in each episode (``touches`` + 1:
    none)."""
    out = np.full(len(seeds), touches + 1)
    for e, seed in enumerate(seeds):
        obs, info = env.reset(seed=seed)
        agent = make_agent(
            name, env.unwrapped.object_mesh, np.random.default_rng(seed), task=info["task"]
        )
        agent.reset(obs, info)
        for t in range(touches):
            obs, *_ = env.step(agent.act())
            if obs["contact"]:
                out[e] = t + 1
                break
            agent.observe(obs)
    return out


def summary(first: dict[str, np.ndarray], touches: int) -> list[str]:
    """The lines :func:`main` prints for first-contact touches per agent (``first``)."""
    names, lines = list(first), []
    marks = [n for n in (1, 5, 10, 15, 20) if n <= touches]
    for name in names:
        f = first[name]
        shares = " ".join(f"{n}: {np.mean(f <= n):.2f}" for n in marks)
        line = f"{name}: touched by touch {shares}; mean first contact {f.mean():.2f}"
        base = first[names[0]]
        if name != names[0]:
            p = wilcoxon(base, f).pvalue if np.any(base != f) else 1.0
            line += f" (paired against {names[0]}: Wilcoxon p = {p:.3g})"
        lines.append(line)
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="global")
    p.add_argument("--object", default="bracket")
    p.add_argument("--agents", default="mi,mi_random")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--touches", type=int, default=20)
    args = p.parse_args(argv)
    if args.episodes < 1 or args.touches < 1:
        p.error(f"--episodes and --touches must be >= 1, got {args.episodes}, {args.touches}")
    env = gymnasium.make("TactilePose-v0", object=args.object, task=args.task)
    seeds = list(range(args.seed, args.seed + args.episodes))
    try:
        first = {
            name: first_contacts(env, name, seeds, args.touches) for name in args.agents.split(",")
        }
    finally:
        env.close()
    print(
        f"{args.object}, {args.task}, {args.episodes} paired episodes, seeds {seeds[0]}-{seeds[-1]}"
    )
    print("\n".join(summary(first, args.touches)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
