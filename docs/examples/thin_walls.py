"""How often does a contact's nearest surface sample face the other way? (the touch model's lookup)

    python docs/examples/thin_walls.py --objects ycb:mug,ycb:scissors,bunny --task table

Touches the object at its true pose with random rays aimed near its centre (``--episodes``
resets x ``--touches`` rays, downward or level on the ``table`` task), and for each contact
compares the measured normal m with the normal of the surface sample that the belief's touch
model scores it against (``agents.touch_model.Surface``, in the true pose's frame): the nearest
sample in position, and the one nearest in position and normal (the model's lookup). Prints the
share of contacts whose sample normal faces away from m (n·m < 0), at the noisy measured point
and at the noise-free contact point. On a wall thinner than the noise (a mug's) the nearest
sample in position is often on the far side of the wall.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np

import envs  # noqa: F401  (registers the envs)
from agents.touch_model import Surface
from tiqf.quaternion import pose_to_matrix


def facing_away(name: str, task: str, episodes: int, touches: int, seed: int = 0) -> dict:
    """Shares (in [0, 1]) of contacts with n·m < 0: keys ``nearest`` and ``oriented`` at the
    measured point, ``nearest_true`` at the noise-free point; ``contacts``: how many."""
    env = gymnasium.make("TactilePose-v0", object=name, task=task)
    surface = Surface(env.unwrapped.object_mesh)
    rng = np.random.default_rng(seed)
    cos = {"nearest": [], "oriented": [], "nearest_true": []}
    for episode in range(episodes):
        info = env.reset(seed=seed + episode)[1]
        T = pose_to_matrix(np.asarray(info["object_pose"], dtype=float))
        R, t = T[:3, :3], T[:3, 3]
        for _ in range(touches):
            d = rng.normal(size=3)
            d[2] = -abs(d[2]) if task == "table" else d[2]  # never from below the table
            d /= np.linalg.norm(d)
            aim = t + rng.normal(0.0, 0.01, 3)
            obs, _, _, _, info = env.step(np.concatenate([aim - 0.25 * d, d]).astype(np.float32))
            if not obs["contact"]:
                continue
            m = (obs["normal"] @ R)[None]  # object frame
            p, p_true = (obs["point"] - t) @ R, (info["true_point"] - t) @ R
            cos["nearest"].append(float(surface.nearest(p[None])[1][0] @ m[0]))
            cos["oriented"].append(float(surface.nearest(p[None], m)[1][0] @ m[0]))
            cos["nearest_true"].append(float(surface.nearest(p_true[None])[1][0] @ m[0]))
    env.close()
    out = {k: float(np.mean(np.array(v) < 0.0)) if v else float("nan") for k, v in cos.items()}
    return out | {"contacts": len(cos["nearest"])}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default="ycb:mug,ycb:scissors,ycb:adjustable_wrench,bunny")
    p.add_argument("--task", default="table")
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--touches", type=int, default=15)
    args = p.parse_args()
    for name in args.objects.split(","):
        r = facing_away(name, args.task, args.episodes, args.touches)
        print(
            f"{name}: {r['contacts']} contacts; sample facing away from the measured normal: "
            f"nearest {100 * r['nearest']:.0f} % (noise-free point {100 * r['nearest_true']:.0f}"
            f" %), nearest in position and normal {100 * r['oriented']:.0f} %"
        )


if __name__ == "__main__":
    main()
