"""The arm's kinematics for ``TactilePoseArm-v0``: inverse kinematics (mink) and path checks.

*Inverse kinematics.* A ray (origin o, unit direction d) asks for the tool point
(``envs.arm_model``) at o with the tool's +z along d; the roll about d is free. mink's
differential IK (a QP per iteration, solver daqp, with mink's ``ConfigurationLimit`` keeping
joints 2 and 3 in their range) minimizes the frame task's body-twist error e (6,) with the cost
(1, 1, 1, 1, 1, 0) (no cost on the roll), from a *seed*: the configuration, among
:data:`N_SEEDS` drawn once (fixed generator) uniformly in the joints' ranges (continuous joints in
[-pi, pi]), whose tool pose is nearest to the ray's, in the metric
|p - o|^2 + (:data:`SEED_DIRECTION_WEIGHT`)^2 |z - d|^2 (a KD-tree); the next nearest is tried
if the first fails. A solve succeeds when |e_p| <= :data:`POSITION_TOL` and the tool axis is
within :data:`ANGLE_TOL` of d; it fails after :data:`MAX_ITERATIONS` iterations or once the
error has stopped falling (less than 10 % in 4 iterations: a joint limit or the edge of the
workspace). The solution is a function of the ray alone (cached by the ray's bytes).

*Path.* The arm moves from its rest configuration q0 (:attr:`ArmKinematics.ready`: the tool
0.35 m above the table, pointing down) to the solution q1 in joint space: the continuous joints
by the shorter way round (q1 is shifted by multiples of 2 pi), the path q(s) = q0 + s (q1 - q0),
checked at s = 1/K, ..., 1 (K = :data:`PATH_CHECKS`) with MuJoCo's collision detection
(``mj_kinematics`` + ``mj_collision`` on a scratch ``MjData``) for contacts of an arm geom
(links and tool) with another arm geom, the table or the object. The limited joints' ranges are
convex, so the path stays within them. The tool point then holds the ray's start while the
probe's finger moves along the ray (``envs.probe``), and after the touch the arm goes back to
rest the way it came (the same checked path). So whether a ray can be made is a function of the
ray alone (and of the object, for the object check), not of the touches before it (the README's
arm section says what paths straight from the previous touch's configuration did).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.spatial import cKDTree

from envs._mujoco import mujoco
from envs.arm_model import TOOL_SITE, ArmScene

try:
    import mink
except ImportError as err:  # the optional extra
    raise ImportError(
        "TactilePoseArm-v0 needs mink (the 'arm' extra): pip install 'tactilepose[arm]'"
    ) from err

N_SEEDS = 20000  #: seed configurations (fixed generator, seed 0)
SEED_DIRECTION_WEIGHT = 0.15  #: m per unit of tool-axis difference in the seed metric
POSITION_TOL = 1e-3  #: m, tool point to the ray origin
ANGLE_TOL = math.radians(0.6)  #: rad, tool axis to the ray direction
MAX_ITERATIONS = 25
PATH_CHECKS = 8  #: configurations checked along a joint path
CACHE_SIZE = 65536  #: rays whose solution is kept
_READY_RAY = (np.array([-0.2, 0.0, 0.35]), np.array([0.0, 0.0, -1.0]))  # the arm's rest pose


_LIBRARY: dict[bytes, tuple[np.ndarray, cKDTree]] = {}  # this process's seed libraries


@dataclasses.dataclass(frozen=True)
class ArmPlan:
    """The arm's move to a ray's start.

    Attributes:
        reachable: an IK solution exists and the path to it from rest meets neither the arm
            itself nor the table nor (when checked) the object.
        arm_contact: the path met the object (only when the object is checked).
        q: (6,) joint angles at the ray's start (rad), or None without a solution.
    """

    reachable: bool
    arm_contact: bool
    q: np.ndarray | None


class ArmKinematics:
    """IK and path checks of the arm in ``scene`` (an ``envs.arm_model.ArmScene``)."""

    def __init__(self, scene: ArmScene):
        self.scene = scene
        m = scene.model
        self._config = mink.Configuration(m)
        self._task = mink.FrameTask(
            TOOL_SITE, "site", position_cost=1.0, orientation_cost=(1.0, 1.0, 0.0)
        )
        self._limits = [mink.ConfigurationLimit(m)]
        self._seeds, self._tree = self._seed_library()
        self._cache: dict[bytes, np.ndarray | None] = {}
        self._is_object = np.zeros(m.ngeom, dtype=bool)  # (ngeom,) the object's hulls
        self._is_object[list(scene.object_geoms)] = True
        ready = self.solve(*_READY_RAY)
        if ready is None:
            raise RuntimeError("the arm cannot reach its rest pose")
        self.ready = ready  #: (6,) rad, the configuration after a reset

    def _seed_library(self) -> tuple[np.ndarray, cKDTree]:
        """(N_SEEDS, 6) seed configurations and a KD-tree of their tool poses (module doc);
        built once per process for the arm's kinematics (the same in every scene)."""
        s, m = self.scene, self.scene.model
        key = b"".join(
            np.ascontiguousarray(a).tobytes()
            for a in (m.body_pos[s.arm_bodies], m.body_quat[s.arm_bodies], m.site_pos, m.jnt_range)
        )
        if key not in _LIBRARY:
            _LIBRARY[key] = self._build_library()
        return _LIBRARY[key]

    def _build_library(self) -> tuple[np.ndarray, cKDTree]:
        s = self.scene
        lo = np.where(s.limited, s.lower, -np.pi)
        hi = np.where(s.limited, s.upper, np.pi)
        seeds = np.random.default_rng(0).uniform(lo, hi, (N_SEEDS, len(lo)))
        feats = np.empty((N_SEEDS, 6))
        for i, q in enumerate(seeds):
            pos, axis = self.tool_pose(q)
            feats[i, :3], feats[i, 3:] = pos, SEED_DIRECTION_WEIGHT * axis
        return seeds, cKDTree(feats)

    def tool_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(tool point (3,) m, tool axis (3,) unit) in the world at joint angles ``q`` (6,)."""
        s = self.scene
        s.data.qpos[s.qpos_adr] = q
        mujoco.mj_kinematics(s.model, s.data)
        mat = s.data.site_xmat[s.tool_site].reshape(3, 3)
        return s.data.site_xpos[s.tool_site].copy(), mat[:, 2].copy()

    def solve(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray | None:
        """(6,) joint angles (rad) that put the tool point at ``origin`` (3,) m with its axis
        along the unit ``direction`` (3,), or None (module docstring)."""
        key = np.concatenate([origin, direction]).tobytes()
        if key in self._cache:
            q = self._cache[key]
            return None if q is None else q.copy()
        _, idx = self._tree.query(np.r_[origin, SEED_DIRECTION_WEIGHT * direction], k=2)
        target = _target_pose(origin, direction)
        q = None
        for i in np.atleast_1d(idx):
            q = self._iterate(self._seeds[i], target, origin, direction)
            if q is not None:
                break
        if len(self._cache) >= CACHE_SIZE:
            del self._cache[next(iter(self._cache))]
        self._cache[key] = q
        return None if q is None else q.copy()

    def _iterate(self, seed, target, origin, direction) -> np.ndarray | None:
        """mink's IK iterations from ``seed`` (6,) to ``target`` (mink.SE3); None if they fail."""
        config, task, site = self._config, self._task, self.scene.tool_site
        config.update(seed)
        task.set_target(target)
        history = []
        for it in range(MAX_ITERATIONS + 1):
            pos = config.data.site_xpos[site]
            axis = config.data.site_xmat[site].reshape(3, 3)[:, 2]
            gap = float(np.linalg.norm(pos - origin))  # m
            angle = math.acos(min(1.0, float(axis @ direction)))  # rad
            if gap <= POSITION_TOL and angle <= ANGLE_TOL:
                q = config.q.copy()
                inside = np.all((q >= self.scene.lower) & (q <= self.scene.upper))
                return q if inside else None  # mink's limits keep it inside: checked anyway
            history.append(gap + SEED_DIRECTION_WEIGHT * angle)
            if it == MAX_ITERATIONS or (it >= 4 and history[-1] > 0.9 * history[-5]):
                return None
            velocity = mink.solve_ik(config, [task], 1.0, "daqp", damping=1e-4, limits=self._limits)
            config.integrate_inplace(velocity, 1.0)
        return None

    def path_contacts(self, q0: np.ndarray, q1: np.ndarray, objects: bool) -> tuple[bool, bool]:
        """(static, object): whether the joint path from ``q0`` to ``q1`` (6,) rad, checked at
        :data:`PATH_CHECKS` configurations, meets the arm itself or the table (static) or, when
        ``objects``, the object."""
        s, m, d = self.scene, self.scene.model, self.scene.data
        static = hit_object = False
        for k in range(1, PATH_CHECKS + 1):
            d.qpos[s.qpos_adr] = q0 + (k / PATH_CHECKS) * (q1 - q0)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            if d.ncon:
                on_object = self._is_object[d.contact.geom[: d.ncon]].any(axis=1)  # (ncon,)
                hit_object = hit_object or (objects and bool(on_object.any()))
                static = static or not on_object.all()  # arm-arm or arm-table (the bits)
            if static or hit_object:
                break
        return static, hit_object

    def plan(self, origin, direction, objects: bool = True) -> ArmPlan:
        """The move from rest (:attr:`ready`) to the start of the ray (``origin`` (3,) m, unit
        ``direction`` (3,)); ``objects``: check the object too (the env's step), else only what
        the arm knows of itself (the table and its own links)."""
        q = self.solve(origin, direction)
        if q is None:
            return ArmPlan(False, False, None)
        q = self.nearest_turn(self.ready, q)
        static, hit_object = self.path_contacts(self.ready, q, objects)
        return ArmPlan(not (static or hit_object), hit_object, q)

    def nearest_turn(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1`` with each continuous joint shifted by a multiple of 2 pi to within pi of
        ``q0`` (the same pose)."""
        turn = 2.0 * np.pi * np.round((q1 - q0) / (2.0 * np.pi))
        return np.where(self.scene.limited, q1, q1 - turn)


def _target_pose(origin: np.ndarray, direction: np.ndarray) -> mink.SE3:
    """The tool frame at ``origin`` (3,) with +z along the unit ``direction`` (3,) (roll: any)."""
    quat = np.empty(4)
    mujoco.mju_quatZ2Vec(quat, direction)
    return mink.SE3.from_rotation_and_translation(mink.SO3(wxyz=quat), origin)
