"""TactilePose-v0 with stable-baselines3's PPO: the env as an RL library sees it.

Not part of the test install (torch is large); run it in an environment of its own:

    python -m venv /tmp/sb3 && /tmp/sb3/bin/pip install torch stable-baselines3 -e .
    MUJOCO_GL=egl /tmp/sb3/bin/python docs/examples/sb3_ppo.py --steps 2048

It checks the env with SB3's own ``check_env``, trains PPO (``MultiInputPolicy``: the observation is
a ``Dict``) for ``--steps`` touches on ``--envs`` vectorized copies, and prints the mean episode
reward (minus the simulated seconds the touches took) before and after. The point is that the
tools work together, not a good policy: a touch policy needs far more steps than this.

Import torch (here: through stable-baselines3) before an env that renders is made: Mesa's
libLLVM, loaded with EGL on the first ``render()``, clashes with triton's (a segfault when triton
comes second). Envs made with ``render_mode=None`` load no GL library at all.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402  (imports torch, hence triton, first)
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402

import envs  # noqa: E402,F401  (registers TactilePose-v0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--steps", type=int, default=2048, help="PPO timesteps (touches)")
    p.add_argument("--envs", type=int, default=2, help="vectorized envs (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=4, help="evaluation episodes")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    check_env(gymnasium.make("TactilePose-v0").unwrapped, warn=True)
    kwargs = {"max_episode_steps": 15}
    venv = make_vec_env("TactilePose-v0", n_envs=args.envs, seed=args.seed, env_kwargs=kwargs)
    model = PPO("MultiInputPolicy", venv, n_steps=256, batch_size=64, seed=args.seed, verbose=0)
    before, _ = evaluate_policy(model, venv, n_eval_episodes=args.episodes)
    model.learn(total_timesteps=args.steps)
    after, _ = evaluate_policy(model, venv, n_eval_episodes=args.episodes)
    print(f"PPO, {args.steps} touches on {args.envs} envs: mean episode reward (−s of touching) "
          f"{before:.2f} before, {after:.2f} after; action dtype {venv.action_space.dtype}, "
          f"finite: {bool(np.isfinite([before, after]).all())}")  # fmt: skip
    venv.close()


if __name__ == "__main__":
    main()
