"""How soon can any agent touch the object at all under a wide prior? A bound from coverage.

    python docs/examples/search_bound.py --objects bracket,block,bunny,bottle --trans 0.1 --rot 180

Draws ``--poses`` poses from the prior's support (±``--trans`` m, ±``--rot`` deg per Euler axis,
as the env draws the prior's offset; the prior at the origin: coverage does not depend on where)
and ``--rays`` candidate rays of ``mi``'s kind (:class:`agents.candidates.BoxRaySampler`, each
through the box of one of those poses), and decides for every ray and pose whether the probe's
tip, a sphere of radius ``--tip`` m, meets the reference surface on its way (:func:`tip_hits`).

Before its first contact an agent learns only "missed", so whatever it does is one fixed
sequence of rays, and it has touched the object by touch n exactly when the pose lies in the
union of what those n rays hit. The example prints, per object, the share of the prior's mass
that the best single ray hits; the share that the greedy choice of n rays hits (each ray the one
that hits the most sampled poses not yet hit: what a planner that knows only the prior reaches by
touch n), counted on as many other poses drawn apart from the choice (chosen and counted on the
same poses it would be optimistic); and an upper bound on every sequence of n candidate rays, the
optimum of the linear relaxation of maximum coverage over the sampled poses
(:func:`coverage_lp_bound`, never below the greedy choice's share of the poses it chose on, never
above n × the single-ray share). The bound holds over the candidate rays (another draw moves it
by a few per cent); it bounds a first contact, not a localization, which needs more touches.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from agents.belief_moves import offsets_to_poses
from agents.candidates import BoxRaySampler
from agents.geometry import RayCaster, perpendicular_frames
from agents.task import DEFAULT_TIP_RADIUS
from envs.objects import resolve_object

TIP_RING = 16
"""Parallel rays on the tip's rim (radius r) in :func:`tip_hits`; half as many at r / 2."""


def tip_hits(caster: RayCaster, rays: np.ndarray, poses: np.ndarray, tip: float) -> np.ndarray:
    """(P, C) whether a sphere of radius ``tip`` (m) moved along each ray (C, 6) meets the mesh
    at each pose (P, 4, 4): the ray itself, :data:`TIP_RING` parallel rays at distance ``tip``
    and half as many at ``tip`` / 2 (a bundle across the tip's disc); ``tip`` = 0: the ray."""
    u, v = perpendicular_frames(rays[:, 3:])  # (C, 3) each, across the ray
    shifts = [(0.0, 0.0)]
    if tip > 0.0:
        for radius, count in ((tip, TIP_RING), (0.5 * tip, TIP_RING // 2)):
            angle = 2.0 * np.pi * np.arange(count) / count
            shifts += [(radius * np.cos(a), radius * np.sin(a)) for a in angle]
    hit = np.zeros((len(poses), len(rays)), dtype=bool)
    for a, b in shifts:
        shifted = rays.copy()
        shifted[:, :3] += a * u + b * v  # origin moved across the ray, direction kept
        travel, _ = caster.cast_poses_travel(shifted, poses)
        hit |= np.isfinite(travel)
    return hit


def hit_matrix(name: str, trans: float, rot_deg: float, poses: int, rays: int, tip: float):
    """(poses, rays) :func:`tip_hits` of ``rays`` candidate rays at ``poses`` prior draws, each
    ray through the box of one of them, and (poses, rays) those rays' hits at ``poses`` other
    draws (the held-out poses that :func:`greedy_shares` counts on)."""
    mesh = resolve_object(name).reference_mesh
    rng = np.random.default_rng(0)
    half = np.array([trans] * 3 + [np.deg2rad(rot_deg)] * 3)
    T = offsets_to_poses(np.eye(4), rng.uniform(-half, half, (2 * poses, 6)))  # (2P, 4, 4)
    candidates, _, _ = BoxRaySampler(mesh.bounds).sample_at(T[rng.integers(poses, size=rays)], rng)
    hit = tip_hits(RayCaster(mesh), candidates, T, tip)
    return hit[:poses], hit[poses:]


def greedy_shares(hit: np.ndarray, touches: int, held_out: np.ndarray | None = None) -> list:
    """Share of the poses hit at least once by the greedy 1..``touches`` rays chosen on ``hit``
    (P, C), counted on ``held_out`` (Q, C), the same rays at other poses (None: on ``hit``)."""
    count = hit if held_out is None else held_out
    covered, counted, shares = np.zeros(len(hit), dtype=bool), np.zeros(len(count), bool), []
    for _ in range(touches):
        ray = int(np.argmax((hit & ~covered[:, None]).sum(axis=0)))
        covered |= hit[:, ray]
        counted |= count[:, ray]
        shares.append(float(counted.mean()))
    return shares


def coverage_lp_bound(hit: np.ndarray, n: int) -> float:
    """Upper bound on the share of the poses any n rays of ``hit`` (P, C) hit at least once:
    max (1/P) Σ_p y_p s.t. y_p ≤ Σ_c hit_pc x_c, Σ_c x_c = n, 0 ≤ x, y ≤ 1 (the linear
    relaxation of maximum coverage; an integer choice of n rays is one of its points)."""
    P, C = hit.shape
    cost = np.r_[np.zeros(C), -np.ones(P) / P]  # minimize −(1/P) Σ y_p
    cover = sparse.hstack([-sparse.csr_matrix(hit.astype(float)), sparse.eye(P)])  # y − H x ≤ 0
    budget = sparse.hstack([sparse.csr_matrix(np.ones((1, C))), sparse.csr_matrix((1, P))])
    out = linprog(cost, cover, np.zeros(P), budget, [n], bounds=(0.0, 1.0), method="highs-ipm")
    if out.status != 0:
        raise RuntimeError(f"the coverage LP did not solve: {out.message}")
    return float(min(1.0, -out.fun))


def _bound(hit: np.ndarray, n: int, greedy_in_sample: float) -> float:
    """:func:`coverage_lp_bound`, 1 without solving where n greedy rays already hit every
    sampled pose (the LP's optimum is at least that share)."""
    return 1.0 if greedy_in_sample >= 1.0 else coverage_lp_bound(hit, n)


def first_contact_mean(touched: list[float]) -> float:
    """E[min(F, T + 1)] of the first contact's touch F from P(F <= n), n = 1..T (``touched``):
    Σ_{n=0}^{T} P(F > n); from upper bounds on P(F <= n), a lower bound on it."""
    return 1.0 + float(np.sum(1.0 - np.asarray(touched)))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default="bracket,block,bunny,bottle")
    p.add_argument("--trans", type=float, default=0.1, help="prior translation range, m")
    p.add_argument("--rot", type=float, default=180.0, help="prior rotation range, deg")
    p.add_argument("--tip", type=float, default=DEFAULT_TIP_RADIUS, help="tip radius, m")
    p.add_argument("--poses", type=int, default=3000)
    p.add_argument("--rays", type=int, default=3000)
    p.add_argument("--touches", type=int, default=20)
    args = p.parse_args()
    marks = [n for n in (1, 2, 3, 5, 10, 15, 20) if n <= args.touches]
    for name in args.objects.split(","):
        hit, held_out = hit_matrix(name, args.trans, args.rot, args.poses, args.rays, args.tip)
        shares = greedy_shares(hit, args.touches, held_out)
        in_sample = greedy_shares(hit, args.touches)
        upper = [_bound(hit, n, in_sample[n - 1]) for n in range(1, args.touches + 1)]
        greedy = " ".join(f"{n}: {shares[n - 1]:.2f}" for n in marks)
        bound = " ".join(f"{n}: {upper[n - 1]:.2f}" for n in marks if n > 1)
        print(f"{name}: best single ray {hit.mean(axis=0).max():.3f}")
        print(f"  greedy rays, share touched by n (held-out poses): {greedy}")
        print(f"  no n rays touch more than (LP): {bound}")
        print(
            f"  mean touch of the first contact ({args.touches + 1} = none by"
            f" {args.touches}): greedy {first_contact_mean(shares):.2f}, any agent at least"
            f" {first_contact_mean(upper):.2f}"
        )


if __name__ == "__main__":
    main()
