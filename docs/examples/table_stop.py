"""How close before the table's stop does a touch still make contact? (the touch model's margin)

    python docs/examples/table_stop.py --objects block,ycb:scissors,ycb:mug

On the ``table`` task the probe's tip collides with the table top, so a ray into the object's
base may be stopped by the table first: a step with no contact. The belief predicts that from
the travel s_f at which the tip meets the table (``agents.touch_model.table_stop``) and counts a
touch predicted less than ``TABLE_STOP_MARGIN`` before it as stopped. This measures where the
env's probe actually stops: per reset it aims rays descending 3-40° at surface points within
8 mm of the table (the true pose's; from outside, along the surface's horizontal normal turned
up to ±34°), keeps those whose predicted touch (``agents.touch_model.tip_travel`` without the
table) lies within 4 mm of s_f, steps them, and prints per bin of the gap g = s_f − predicted
travel how many made contact, and how far past the predicted touch the probe's travel ended.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np
import trimesh

import envs  # noqa: F401  (registers the envs)
from agents.geometry import RayCaster
from agents.touch_model import table_stop, tip_travel
from tiqf.quaternion import pose_to_matrix

EDGES_MM = (-4.0, -2.0, -1.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
"""Bin edges of the gap g (mm; negative: the predicted touch lies past the table's stop)."""


def _aimed_rays(mesh, T: np.ndarray, height: float, n: int, rng) -> np.ndarray:
    """(m <= n, 6) rays descending onto surface points of ``mesh`` at the pose T (4, 4) within
    8 mm of the table top at ``height``, whose normal is not horizontal-down (module doc)."""
    points, faces = trimesh.sample.sample_surface(mesh, 20000, seed=rng)
    world = points @ T[:3, :3].T + T[:3, 3]
    normals = mesh.face_normals[faces] @ T[:3, :3].T
    side = np.hypot(normals[:, 0], normals[:, 1])
    low = np.flatnonzero((world[:, 2] - height < 0.008) & (normals[:, 2] > -0.3) & (side > 0.3))
    if low.size == 0:
        return np.empty((0, 6))
    k = rng.choice(low, n)
    out = normals[k, :2] / side[k, None]  # (n, 2) horizontal outward
    turn = rng.uniform(-0.6, 0.6, n)  # rad about z
    c, s = np.cos(turn), np.sin(turn)
    out = np.column_stack([c * out[:, 0] - s * out[:, 1], s * out[:, 0] + c * out[:, 1]])
    up = np.deg2rad(rng.uniform(3.0, 40.0, n))  # descent angle
    back = np.column_stack([out * np.cos(up)[:, None], np.sin(up)])  # (n, 3) unit, from target
    return np.hstack([world[k] + 0.15 * back, -back])


def stop_zone(name: str, resets: int = 10, rays: int = 400, seed: int = 0) -> dict:
    """Per bin of :data:`EDGES_MM`: ``rays`` (counts), ``contact`` (share with a contact, NaN
    for an empty bin) and ``past_mm`` (median of the probe's travel minus the predicted
    touch's, mm); ``tip_radius`` (m)."""
    env = gymnasium.make("TactilePose-v0", object=name, task="table")
    mesh = env.unwrapped.object_mesh
    caster, rng = RayCaster(mesh), np.random.default_rng(seed)
    gaps, contacts, past = [], [], []
    for reset in range(resets):
        info = env.reset(seed=seed + reset)[1]
        height, r = info["task"]["table"]["height"], info["task"]["tip_radius"]
        T = pose_to_matrix(np.asarray(info["object_pose"], dtype=float))
        candidates = _aimed_rays(mesh, T, height, rays, rng)
        if len(candidates) == 0:
            continue
        travel = tip_travel(caster, candidates, T[None], r)[0][0]  # (m,), no table
        gap = table_stop(candidates, height, r) - travel  # NaN where the ray misses
        for ray, g, t in zip(candidates, gap, travel, strict=True):
            if not abs(g) <= 0.004:
                continue
            obs, _, _, _, step = env.step(ray.astype(np.float32))
            gaps.append(g)
            contacts.append(int(obs["contact"]))
            past.append(step["travel"] - t)
    env.close()
    gaps, contacts, past = np.array(gaps) * 1e3, np.array(contacts), np.array(past) * 1e3
    index = np.digitize(gaps, EDGES_MM) - 1  # bin of each ray
    out = {"rays": [], "contact": [], "past_mm": [], "tip_radius": r}
    for b in range(len(EDGES_MM) - 1):
        inside = index == b
        out["rays"].append(int(inside.sum()))
        out["contact"].append(float(contacts[inside].mean()) if inside.any() else float("nan"))
        out["past_mm"].append(float(np.median(past[inside])) if inside.any() else float("nan"))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default="block,ycb:scissors,ycb:mug")
    p.add_argument("--resets", type=int, default=10)
    p.add_argument("--rays", type=int, default=400, help="rays aimed per reset (before the cut)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    for name in args.objects.split(","):
        r = stop_zone(name, args.resets, args.rays, args.seed)
        print(f"{name}: gap = table stop - predicted touch (mm), rays, contact share, past (mm)")
        for b in range(len(EDGES_MM) - 1):
            lo, hi = EDGES_MM[b], EDGES_MM[b + 1]
            share, past = r["contact"][b], r["past_mm"][b]
            print(f"  [{lo:5.1f}, {hi:4.1f}) {r['rays'][b]:5d}  {share:5.2f}  {past:6.2f}")


if __name__ == "__main__":
    main()
