"""Rays and poses shared by the planning-score tests (update_information, update_risk)."""

from __future__ import annotations

import numpy as np

from agents.belief import offsets_to_poses


def rays_at_origin(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 6) rays from a sphere of 0.3 m towards points near the origin."""
    start = rng.normal(size=(n, 3))
    start *= 0.3 / np.linalg.norm(start, axis=1, keepdims=True)
    aim = rng.uniform(-0.03, 0.03, (n, 3))
    d = (aim - start) / np.linalg.norm(aim - start, axis=1, keepdims=True)
    return np.hstack([start, d])


def poses_near_identity(n: int, rng: np.random.Generator, spread: float) -> np.ndarray:
    """(n, 4, 4) poses within ±2 cm and ±``spread`` rad per Euler axis of the identity."""
    theta = rng.uniform(-1.0, 1.0, (n, 6)) * np.array([0.02, 0.02, 0.02, *[spread] * 3])
    return offsets_to_poses(np.eye(4), theta)
