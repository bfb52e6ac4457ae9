"""The ``table`` task's planar prior, and the hook that draws the belief's hypotheses from it.

On the ``table`` task the object rests on a table top in one of its stable poses, and the agent
is told (``info["task"]["table"]``, :class:`agents.task.Task`) the table's height h, the stable
poses S_i (4, 4; object frame -> resting on z = 0 with the origin on the z axis) and their
probabilities p_i. The prior pose ``obs["prior_pose"]`` gives the position on the table to ±
``prior_translation_range`` r per axis and nothing more (its yaw and stable pose are drawn apart
from the truth's). So the prior over the true pose is planar:

    T = Trans(x, y, h) Rz(ψ) S_i,  i ~ p,  ψ ~ U[-π, π),  (x, y) ~ x0, y0 + U[-r, r]²,

with (x0, y0) the prior's position (:meth:`TablePrior.sample`). A pose on the table has the
planar coordinates q = (i, x, y, ψ) (:meth:`TablePrior.draw`, :meth:`TablePrior.poses`,
:meth:`TablePrior.coordinates`; :meth:`TablePrior.project` puts any pose on the table). The belief
agent ``mi`` draws its hypotheses from it (:func:`draw_hypotheses`, in
:meth:`agents.belief.PoseBelief.reset` and its refills) and moves them on it
(:mod:`agents.table_moves`); their offsets θ about the prior are kept beside q
(:func:`support_translation_range` makes the box of offsets hold every planar hypothesis: any
rotation, ± max(r, the stable poses' spread of centroid heights)).

The table blocks every ray that reaches it first, and the agents' touch models know only the
object: so on the table their candidate rays start above the table top (:func:`ray_sampler`,
:class:`TableRaySampler`), where a miss means what the models say (the ray passed the object).
"""

from __future__ import annotations

import numpy as np

from agents.belief_moves import offsets_to_poses, poses_to_offsets
from agents.candidates import BoxRaySampler


class TablePrior:
    """The planar prior of the ``table`` task (module docstring).

    Args:
        table: ``info["task"]["table"]``: ``height`` (m), ``transforms`` (n, 4, 4),
            ``probabilities`` (n,) (``region`` and ``half_size`` are not used here).
        translation_range: r, the prior position's offset ± per axis (m).
    """

    def __init__(self, table: dict, translation_range: float) -> None:
        try:
            self.height = float(table["height"])
            self.transforms = np.asarray(table["transforms"], dtype=np.float64)
            probs = np.asarray(table["probabilities"], dtype=np.float64)
        except (KeyError, TypeError, ValueError) as err:
            expected = "expected a dict with height, transforms and probabilities"
            raise ValueError(f"table {table!r}: {expected}") from err
        n = len(probs)
        ok = self.transforms.shape == (n, 4, 4) and n > 0 and np.all(probs >= 0.0)
        if not (ok and np.all(np.isfinite(self.transforms)) and abs(probs.sum() - 1.0) < 1e-6):
            raise ValueError(
                f"table: {self.transforms.shape} transforms with probabilities {probs.tolist()}: "
                "expected (n, 4, 4) finite transforms and n probabilities summing to 1"
            )
        self.probabilities = probs / probs.sum()
        self.translation_range = float(translation_range)

    @classmethod
    def from_task(cls, task) -> TablePrior | None:
        """The prior of an :class:`agents.task.Task` with a table; None without one."""
        if task is None or task.table is None:
            return None
        return cls(task.table, task.prior_translation_range)

    def sample(self, prior: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, 4, 4) poses drawn from the planar prior about the prior pose ``prior`` (4, 4):
        stable pose, yaw, then position, each for all n at once."""
        return self.poses(self.draw(prior, n, rng))

    def draw(self, prior: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, 4) planar coordinates q = (i, x, y, ψ) (i the stable pose's index as a float;
        m, m, rad) drawn from the planar prior about the prior pose ``prior`` (4, 4)."""
        index = rng.choice(len(self.probabilities), size=n, p=self.probabilities)
        yaw = rng.uniform(-np.pi, np.pi, n)
        r = self.translation_range
        xy = prior[:2, 3] + rng.uniform(-r, r, (n, 2))  # (x0, y0) + U[-r, r]^2
        return np.column_stack([index.astype(np.float64), xy, yaw])

    def poses(self, q: np.ndarray) -> np.ndarray:
        """(n, 4, 4) poses T = Trans(x, y, h) Rz(ψ) S_i of planar coordinates q (n, 4)."""
        n = len(q)
        place = np.repeat(np.eye(4)[None], n, axis=0)
        c, s = np.cos(q[:, 3]), np.sin(q[:, 3])
        place[:, 0, 0], place[:, 0, 1], place[:, 1, 0], place[:, 1, 1] = c, -s, s, c  # Rz(ψ)
        place[:, :2, 3], place[:, 2, 3] = q[:, 1:3], self.height  # Trans(x, y, h)
        return place @ self.transforms[q[:, 0].astype(int)]  # Trans(x, y, h) Rz(ψ) S_i

    def coordinates(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nearest planar coordinates q (P, 4) of poses (P, 4, 4), with the rotation angle
        (P,) rad and the height error (P,) m between each pose and q's pose.

        For each stable pose S_i: M = R R_iᵀ, ψ_i = atan2(M₁₀ − M₀₁, M₀₀ + M₁₁) (the yaw of the
        nearest Rz to M), angle_i = 2 arcsin(‖Rz(ψ_i)ᵀ M − I‖_F / (2√2)) (exact to round-off
        for small angles, unlike arccos of the trace); i = argmin angle_i, and
        (x, y) = t_xy − (Rz(ψ) t_i)_xy, since t = (x, y, h) + Rz(ψ) t_i."""
        R, t = poses[:, :3, :3], poses[:, :3, 3]
        M = np.einsum("pij,nkj->pnik", R, self.transforms[:, :3, :3])  # (P, n, 3, 3) R R_iᵀ
        psi = np.arctan2(M[..., 1, 0] - M[..., 0, 1], M[..., 0, 0] + M[..., 1, 1])  # (P, n)
        c, s = np.cos(psi)[..., None], np.sin(psi)[..., None]
        A = np.stack([c * M[..., 0, :] + s * M[..., 1, :], c * M[..., 1, :] - s * M[..., 0, :]])
        A = np.concatenate([A, M[None, ..., 2, :]])  # (3, P, n, 3) rows of Rz(ψ)ᵀ M
        chord = np.linalg.norm(A - np.eye(3)[:, None, None], axis=(0, 3))  # ‖Rz(ψ)ᵀ M − I‖_F
        angle = 2.0 * np.arcsin(np.clip(chord / (2.0 * np.sqrt(2.0)), 0.0, 1.0))  # (P, n)
        index = np.argmin(angle, axis=1)
        rows = np.arange(len(poses))
        yaw = psi[rows, index]
        c, s = np.cos(yaw), np.sin(yaw)
        ti = self.transforms[index, :3, 3]  # (P, 3)
        x = t[:, 0] - (c * ti[:, 0] - s * ti[:, 1])  # t_x − (Rz(ψ) t_i)_x
        y = t[:, 1] - (s * ti[:, 0] + c * ti[:, 1])  # t_y − (Rz(ψ) t_i)_y
        height = np.abs(t[:, 2] - self.height - ti[:, 2])  # |t_z − h − t_i,z|
        q = np.column_stack([index.astype(np.float64), x, y, yaw])
        return q, angle[rows, index], height

    def project(self, poses: np.ndarray) -> np.ndarray:
        """(P, 4, 4) the poses on the table nearest poses (P, 4, 4) (:meth:`coordinates`)."""
        return self.poses(self.coordinates(poses)[0])

    def inside(self, prior: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(P,) whether planar coordinates q (P, 4) have |x − x0|, |y − y0| <= r."""
        r = self.translation_range * (1.0 + 1e-9)
        return np.all(np.abs(q[:, 1:3] - prior[:2, 3]) <= r, axis=1)

    def contains(self, prior: np.ndarray, poses: np.ndarray, tol: float = 1e-4) -> np.ndarray:
        """(P,) whether poses (P, 4, 4) lie in the planar prior's support: on a stable pose
        (rotation within ``tol`` rad, height within ``tol`` m) and inside the square."""
        q, angle, height = self.coordinates(poses)
        return (angle <= tol) & (height <= tol) & self.inside(prior, q)

    def height_spread(self) -> float:
        """Largest difference of the stable poses' centroid heights above the table (m)."""
        heights = self.transforms[:, 2, 3]
        return float(heights.max() - heights.min())


def support_translation_range(task) -> float:
    """The belief's translation box half width for ``task`` (m): its prior range, and on the
    table at least the stable poses' spread of heights (module docstring)."""
    prior = TablePrior.from_task(task)
    if prior is None:
        return task.prior_translation_range
    return max(task.prior_translation_range, prior.height_spread())


def sample_offsets(
    prior: np.ndarray,
    half: np.ndarray,
    n: int,
    rng: np.random.Generator,
    table: TablePrior | None = None,
) -> np.ndarray:
    """(n, 6) offsets θ = (d, e) of n hypotheses about the prior pose ``prior`` (4, 4): uniform
    on the box ± ``half`` (6,) without a table (one ``rng.uniform`` call, as the belief always
    drew them), else the offsets of poses drawn from the table's planar prior
    (:meth:`TablePrior.sample`; :func:`agents.belief_moves.poses_to_offsets`)."""
    if table is None:
        return rng.uniform(-half, half, (n, 6))
    theta, _ = poses_to_offsets(prior, table.sample(prior, n, rng), half)
    return theta


def draw_hypotheses(
    prior: np.ndarray,
    half: np.ndarray,
    n: int,
    rng: np.random.Generator,
    table: TablePrior | None = None,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """n hypotheses drawn from the prior about ``prior`` (4, 4): offsets θ (n, 6)
    (:func:`sample_offsets`), the planar states q (n, 4) of :meth:`TablePrior.draw` (None
    without a table) and the poses (n, 4, 4) (on the table: exactly on it, from q)."""
    if table is None:
        theta = sample_offsets(prior, half, n, rng)
        return theta, None, offsets_to_poses(prior, theta)
    q = table.draw(prior, n, rng)
    poses = table.poses(q)
    return poses_to_offsets(prior, poses, half)[0], q, poses


_INSIDE = 1e-6  # m: origins stay this far inside the workspace faces (as the box sampler's)


class TableRaySampler(BoxRaySampler):
    """:class:`agents.candidates.BoxRaySampler` whose ray origins also lie at least
    ``clearance`` (m) above the table top at ``height`` (m, world z): an origin below it is
    moved forward along its ray to there, as one outside the workspace is moved into it; a ray
    that never gets there (or only past its box face) is drawn again."""

    def __init__(self, bounds: np.ndarray, height: float, clearance: float, **kwargs) -> None:
        super().__init__(bounds, **kwargs)
        self.floor = float(height) + float(clearance)  # lowest origin z (m)

    def _advance_into_workspace(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Smallest s >= 0 with origin + s direction inside the cube and z >= the floor."""
        enter = super()._advance_into_workspace(origin, direction)
        below = origin[:, 2] < self.floor
        with np.errstate(divide="ignore", invalid="ignore"):
            rise = np.where(
                direction[:, 2] > 0.0, (self.floor - origin[:, 2]) / direction[:, 2], np.inf
            )
        s = np.where(below, np.maximum(enter, rise), enter)
        point = origin + np.where(np.isfinite(s), s, 0.0)[:, None] * direction
        inside = np.all(np.abs(point) < self.workspace_half - _INSIDE, axis=1)
        return np.where(np.isfinite(s) & inside, s, np.inf)


def ray_sampler(bounds: np.ndarray, task) -> BoxRaySampler:
    """The agents' candidate sampler for ``task``: a :class:`TableRaySampler` (origins 2 tip
    radii above the table top) when it has a table, else the plain ``BoxRaySampler(bounds)``."""
    if task is None or task.table is None:
        return BoxRaySampler(bounds)
    return TableRaySampler(bounds, float(task.table["height"]), 2.0 * task.tip_radius)
