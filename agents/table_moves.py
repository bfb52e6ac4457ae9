"""MH moves of the pose hypotheses on the ``table`` task: they stay on the table.

On the table the prior (:class:`agents.table_prior.TablePrior`) puts the object in one of its
stable poses S_i: T = Trans(x, y, h) Rz(ψ) S_i with i ~ p, ψ ~ U[−π, π) and (x, y) uniform on
the square |x − x0|, |y − y0| <= r. A hypothesis k is the state q_k = (i_k, x_k, y_k, ψ_k)
(:meth:`agents.table_prior.TablePrior.coordinates`) and the target is the tempered posterior

    π_φ(q) ∝ p_i 1[(x, y) in the square] Π_{j<n} L_j(T(q)) · L_n(T(q))^φ

(the newest touch n at the temperature φ, :mod:`agents.tempering`). A sweep proposes per
hypothesis:

* random walk, i fixed: (x', y', ψ') = (x, y, ψ) + ε, ε ~ N(0, diag(s²)), ψ' wrapped to
  [−π, π); symmetric, and the prior is uniform on the square × circle, so
  α = min(1, Π_j (L_j(q') / L_j(q))^{c_j}) inside the square (c_j = 1, c_n = φ), 0 outside;
* stable-pose jump, with probability ``p_jump``: i' ~ p (an independence proposal from the
  prior's probabilities), (x, y, ψ) kept; q(i' | i) p_i = p_{i'} p_i = q(i | i') p_{i'}, so the
  same likelihood ratio is the exact acceptance.

The acceptance is :class:`agents.belief_moves.MoveKernel`'s (delayed acceptance, the newest
``screen`` touches first), on the poses of the proposed states.
"""

from __future__ import annotations

import numpy as np

from agents.belief_moves import MoveKernel, ScoreFn, _wrap


def planar_step(q: np.ndarray, w: np.ndarray, r: float) -> np.ndarray:
    """(3,) the weighted spread of (x, y, ψ) of states q (K, 4) with weights w (K,) (m, m,
    rad; ψ about its circular mean, differences wrapped), at least 10⁻³ of (r, r, π)."""
    mean_xy = w @ q[:, 1:3]
    spread_xy = np.sqrt(w @ (q[:, 1:3] - mean_xy) ** 2)  # (2,)
    mean_psi = np.angle(w @ np.exp(1j * q[:, 3]))  # circular mean
    spread_psi = np.sqrt(w @ _wrap(q[:, 3] - mean_psi) ** 2)
    floor = 1e-3 * np.array([r, r, np.pi])
    return np.maximum(np.append(spread_xy, spread_psi), floor)


class TableMoveKernel(MoveKernel):
    """Delayed-acceptance MH sweeps of planar states q (K, 4) (module docstring).

    Args:
        prior: T0 (4, 4): (x0, y0) = its translation's x, y.
        table: the :class:`agents.table_prior.TablePrior`.
        p_jump: probability that a hypothesis's proposal is a stable-pose jump (none with a
            single stable pose).
        screen: touches (the newest) scored in stage 1.
    """

    def __init__(self, prior, table, p_jump: float = 0.2, screen: int = 1) -> None:
        super().__init__(prior, np.zeros(6), None, p_jump, screen)
        self.table = table
        self.jumps = len(table.probabilities) > 1 and self.p_jump > 0.0

    def sweep(self, q, ll, coef, step, score: ScoreFn, rng, jumps_only=False, moved=None):
        """One sweep: returns q (K, 4), the cache ll (K, n) and the accepted mask (K,).

        Args:
            q: (K, 4) states (i, x, y, ψ). ll: (K, n) per-touch log-likelihoods of q's poses.
            coef: (n,) the target's exponent per touch (1, the newest φ).
            step: (3,) the random walk's std of (x, y, ψ) (m, m, rad).
            score: the per-touch likelihood. rng: the generator.
            jumps_only: every proposal a stable-pose jump (p_jump = 1 for this sweep).
            moved: propose for this many hypotheses only (None: all), as
                :meth:`agents.belief_moves.MoveKernel.sweep`.
        """
        K = len(q)
        prop = q.copy()
        prop[:, 1:] = q[:, 1:] + rng.standard_normal((K, 3)) * step  # random walk
        prop[:, 3] = _wrap(prop[:, 3])  # ψ on the circle
        if self.jumps:
            jump = rng.uniform(size=K) < (1.0 if jumps_only else self.p_jump)
            if jump.any():
                probs = self.table.probabilities
                prop[jump, 1:] = q[jump, 1:]  # (x, y, ψ) kept
                prop[jump, 0] = rng.choice(len(probs), size=int(jump.sum()), p=probs)  # i' ~ p
        inside = self.table.inside(self.prior, prop)
        log_q = np.zeros(K)  # symmetric walk, independence jump from the prior: no correction
        return self._finish(q, prop, inside, ll, coef, log_q, score, rng, moved)

    def _poses(self, prop: np.ndarray) -> np.ndarray:
        """(P, 4, 4) T = Trans(x, y, h) Rz(ψ) S_i of proposed states (P, 4)."""
        return self.table.poses(prop)
