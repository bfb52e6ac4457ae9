"""Benchmark of the simulation half: physical touches per second and offscreen frames per second.

``run()`` returns JSON-able numbers; ``scripts/bench.py`` calls it. Touches use rays like the
planner's candidates (origins 0.12 m outside the faces of the object's bounding box at the true
pose, pointing inward with a small tilt), on one core (MuJoCo steps single-threaded).
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402,F401  (registers TactilePose-v0)

BACKOFF = 0.12  # m, origin distance behind the box face (agents.candidates.DEFAULT_MARGIN)
TILT = 0.15  # rad-ish lateral jitter of the inward direction


def face_rays(mesh, T: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 6) rays from the faces of ``mesh``'s object-frame box at pose ``T`` (4x4), inward."""
    lo, hi = mesh.bounds
    axis = rng.integers(0, 3, n)
    side = rng.choice([-1.0, 1.0], n)
    local = rng.uniform(lo, hi, (n, 3))
    local[np.arange(n), axis] = np.where(side > 0, hi[axis], lo[axis])
    inward = np.zeros((n, 3))
    inward[np.arange(n), axis] = -side
    inward += rng.uniform(-TILT, TILT, (n, 3))
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    local = local - BACKOFF * inward
    origin = local @ T[:3, :3].T + T[:3, 3]
    direction = inward @ T[:3, :3].T
    return np.hstack([np.clip(origin, -0.5, 0.5), direction])


def pose_matrix(pose: np.ndarray) -> np.ndarray:
    """4x4 transform of a pose [x, y, z, qw, qx, qy, qz]."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.roll(pose[3:], -1)).as_matrix()
    T[:3, 3] = pose[:3]
    return T


def bench_touches(n_touches: int = 2000, seed: int = 0) -> dict:
    """Touches per second on the bunny and where the contacts lie relative to its true surface."""
    import trimesh

    env = gymnasium.make("TactilePose-v0").unwrapped
    rng = np.random.default_rng(seed)
    _, info = env.reset(seed=seed)
    T = pose_matrix(info["object_pose"])
    rays = face_rays(env.object_mesh, T, n_touches, rng)
    for a in rays[:50]:  # warm-up
        env.step(a)
    points, sim_time = [], 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in rays:
        _, _, _, _, info = env.step(a)
        sim_time += info["sim_time"]
        if np.isfinite(info["true_point"][0]):
            points.append(info["true_point"])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    local = (np.asarray(points) - T[:3, 3]) @ T[:3, :3]
    _, dist, _ = trimesh.proximity.closest_point(env.object_mesh, local)
    return {
        "touches": n_touches,
        "touches_per_s": n_touches / wall,
        "touches_per_cpu_s": n_touches / cpu,  # robust to other load on the machine
        "wall_ms_per_touch": 1e3 * wall / n_touches,
        "contact_fraction": len(points) / n_touches,
        "sim_s_per_touch": sim_time / n_touches,
        "contact_to_surface_m": {
            "median": float(np.median(dist)),
            "p90": float(np.percentile(dist, 90)),
            "max": float(dist.max()),
        },
    }


def bench_frames(n_frames: int = 120, width: int = 640, height: int = 480) -> dict:
    """Offscreen frames per second at ``width`` x ``height`` with the overlays shown."""
    env = gymnasium.make("TactilePose-v0", render_mode="rgb_array", width=width, height=height)
    env = env.unwrapped
    _, info = env.reset(seed=0)
    T = pose_matrix(info["object_pose"])
    rays = face_rays(env.object_mesh, T, 10, np.random.default_rng(0))
    points = [env.step(a)[4]["true_point"] for a in rays]
    points = np.asarray([p for p in points if np.isfinite(p[0])])
    offset = np.eye(4)
    offset[:3, 3] = 0.02
    env.set_overlay(estimate=T @ offset, initial=offset, rays=rays, points=points)
    env.render()  # creates the GL context
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n_frames):
        frame = env.render()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    return {
        "frames": n_frames,
        "size": [width, height],
        "frames_per_s": n_frames / wall,
        "frames_per_cpu_s": n_frames / cpu,  # all threads (Mesa llvmpipe renders multi-threaded)
        "frame_shape": list(frame.shape),
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
    }


def run() -> dict:
    """Both benchmarks; JSON-able."""
    return {
        "touch": bench_touches(),
        "render": bench_frames(),
        "load_average_1min": os.getloadavg()[0],
        "cpu_count": os.cpu_count(),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
