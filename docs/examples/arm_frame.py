"""The README's arm picture: the JACO touching a YCB object on the table (docs/arm/arm_table.png).

    MUJOCO_GL=egl python docs/examples/arm_frame.py --out docs/arm/arm_table.png

Touches along rays aimed at the prior position from random directions that the arm can reach
(``env.unwrapped.reachable``), then one frame of the arm env's ``overview`` camera with the rays,
the measured contacts and the hit/miss marks drawn over the scene.
"""

from __future__ import annotations

import argparse

import gymnasium
import imageio.v3 as iio
import numpy as np

import envs  # noqa: F401  (registers the envs)


def arm_frame(obj: str, seed: int, touches: int) -> np.ndarray:
    """(H, W, 3) uint8: the frame after ``touches`` reachable touches on ``obj``, seed ``seed``."""
    env = gymnasium.make("TactilePoseArm-v0", object=obj, render_mode="rgb_array")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(400, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    rays = np.hstack([obs["prior_pose"][:3] + 0.25 * u, -u])  # (400, 6) aimed at the prior
    rays = rays[env.unwrapped.reachable(rays)][:touches]
    points, marks = [], []
    for ray in rays:
        obs, _, _, _, info = env.step(ray.astype(np.float32))
        hit = bool(obs["contact"])
        if hit:
            points.append(obs["point"])
        marks.append((info["true_point"] if hit else ray[:3] + 0.25 * ray[3:], hit))
    env.unwrapped.set_overlay(rays=list(rays[-1:]), points=np.array(points), marks=marks)
    frame = env.render()
    env.close()
    return frame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="ycb:mug")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--touches", type=int, default=4)
    parser.add_argument("--out", default="arm_table.png")
    args = parser.parse_args()
    iio.imwrite(args.out, arm_frame(args.object, args.seed, args.touches))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
