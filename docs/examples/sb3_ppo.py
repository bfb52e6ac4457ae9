"""TactilePoseAP-v0 with stable-baselines3's PPO: the env as an RL library sees it.

Not part of the test install (torch is large); run it in an environment of its own:

    python -m venv /tmp/sb3 && /tmp/sb3/bin/pip install torch stable-baselines3 -e .
    MUJOCO_GL=egl /tmp/sb3/bin/python docs/examples/sb3_ppo.py --steps 2048

``TactilePoseAP-v0`` (``envs.ap_env``) rewards predicting the object's pose: each action is a
ray *and* a pose prediction, the reward is a small time cost minus the prediction's ADD(-S) (m).
SB3 has no ``Dict`` action spaces, so :class:`FlatPredictionAction` offers the policy one
``Box(13)`` (ray 6 + pose 7) and splits it into the env's dict. The observation stays a ``Dict``
(``MultiInputPolicy``). The script checks the wrapped env with SB3's own ``check_env``, trains PPO
for ``--steps`` steps on ``--envs`` vectorized copies, and prints the mean episode reward before
and after. The point is that the tools work together, not a good policy: a touch-and-predict
policy needs far more steps than this.

Import torch (here: through stable-baselines3, inside ``main`` before any env is made) before an
env that renders is made: Mesa's libLLVM, loaded with EGL on the first ``render()``, clashes with
triton's (a segfault when triton comes second). Envs made with ``render_mode=None`` load no GL
library at all. The wrappers need no SB3: the tests import this file without it.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

import envs  # noqa: E402,F401  (registers TactilePoseAP-v0)


class FlatPredictionAction(gymnasium.ActionWrapper, gymnasium.utils.RecordConstructorArgs):
    """``Box(13,)`` float32 actions -> ``{"action": a[:6], "prediction": a[6:]}``.

    The box is the two sub-boxes side by side: ray origin (m) and direction, then the predicted
    pose [x, y, z, qw, qx, qy, qz] (m, quaternion of any nonzero length). Nothing is clipped or
    rescaled: the env checks each part as it checks its own dict. ``RecordConstructorArgs`` lets
    the wrapped env's ``spec`` remake it, as for Gymnasium's own wrappers.
    """

    def __init__(self, env: gymnasium.Env):
        gymnasium.utils.RecordConstructorArgs.__init__(self)
        gymnasium.ActionWrapper.__init__(self, env)
        ray, pose = env.action_space["action"], env.action_space["prediction"]
        self._split = ray.shape[0]
        low = np.concatenate([ray.low, pose.low])
        high = np.concatenate([ray.high, pose.high])
        self.action_space = spaces.Box(low, high, dtype=np.float32)

    def action(self, action):
        a = np.asarray(action)
        return {"action": a[: self._split], "prediction": a[self._split :]}


def make_env(**kwargs) -> gymnasium.Env:
    """``TactilePoseAP-v0`` with a flat action; kwargs go to ``gymnasium.make``."""
    return FlatPredictionAction(gymnasium.make("TactilePoseAP-v0", **kwargs))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--steps", type=int, default=2048, help="PPO timesteps (touches)")
    p.add_argument("--envs", type=int, default=2, help="vectorized envs (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=4, help="evaluation episodes")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    from stable_baselines3 import PPO  # imports torch, hence triton, before any env exists
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    check_env(make_env(), warn=True)
    kwargs = {"max_episode_steps": 15}
    venv = make_vec_env(make_env, n_envs=args.envs, seed=args.seed, env_kwargs=kwargs)
    model = PPO("MultiInputPolicy", venv, n_steps=256, batch_size=64, seed=args.seed, verbose=0)
    before, _ = evaluate_policy(model, venv, n_eval_episodes=args.episodes)
    model.learn(total_timesteps=args.steps)
    after, _ = evaluate_policy(model, venv, n_eval_episodes=args.episodes)
    finite = bool(np.isfinite([before, after]).all())
    print(
        f"PPO, {args.steps} steps on {args.envs} envs: mean episode reward (m: minus the ADD(-S) "
        f"of each step's prediction, minus 0.01 per s of touching) {before:.3f} before, "
        f"{after:.3f} after; action {venv.action_space}, finite: {finite}"
    )
    venv.close()


if __name__ == "__main__":
    main()
