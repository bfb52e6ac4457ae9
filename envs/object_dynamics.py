"""``object_dynamics="free"``: the object rests on the table and the touches may push it.

With ``"fixed"`` (the default) the object is a static body at its true pose and nothing here is
used. With ``"free"`` (a task with a table only: without one the object would fall):

- the object body gets a free joint, gravity (:data:`GRAVITY`) is on and the probe's finger is
  gravity-compensated (``gravcomp`` 1: its servo and its trajectory see no weight);
- its mass is the reference mesh's volume times ``object_density`` (kg/m^3, default
  :data:`DEFAULT_DENSITY`), its centre of mass and inertia tensor those of the mesh as a solid
  of that density (trimesh's mass properties), written as the body's ``inertial``;
- an object pushed off the table falls onto a hidden floor (:data:`FLOOR_HEIGHT`);
- its contacts with the table have the scene's friction (``envs.object_mjcf.FRICTION``: sliding
  0.3, torsional 0.005, rolling 1e-4; the table's geom has the same), ``condim`` 3;
- its state (qpos, qvel of the free joint) persists across touches (``envs.probe`` keeps every
  joint but the finger's at its per-touch reset), and after each touch, and at reset, it is let
  settle: :meth:`FreeObject.settle` steps (at reset at least :data:`RESET_STEPS`) until its
  speed is below :data:`SETTLE_SPEED` m/s and :data:`SETTLE_SPIN` rad/s, at most
  :data:`SETTLE_STEPS` steps;
- the env's true pose is then read from the joint (:meth:`FreeObject.pose`) and
  ``info["object_moved"]`` (:func:`moved`) says how far it is from the pose after reset.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from envs._mujoco import mujoco

DYNAMICS = ("fixed", "free")
#: kg/m^3. The YCB objects' listed masses over their meshes' volumes come to 0.86-1.5 times
#: water (mustard bottle 603 g / 612 cm^3, mug 118 g / 138 cm^3, power drill 895 g / 580 cm^3):
#: water's density is their order, neither a hollow shell's nor a metal's.
DEFAULT_DENSITY = 1000.0
GRAVITY = (0.0, 0.0, -9.81)  #: m/s^2, world frame (z up)
#: m: a floor (an infinite plane, hidden) at the workspace's bottom, where an object pushed off
#: the table comes to rest instead of falling for ever
FLOOR_HEIGHT = -0.5
SETTLE_SPEED = 1e-3  #: m/s: the object counts as at rest below this speed of its origin ...
SETTLE_SPIN = 1e-2  #: rad/s: ... and this angular speed
SETTLE_STEPS = 400  #: at most this many physics steps of settling (2 s at the 5 ms step)
#: steps of settling at reset at least (0.1 s): the object starts at rest at its drawn pose
RESET_STEPS = 20


def check_dynamics(object_dynamics, object_density, table: bool) -> None:
    """ValueError naming the keyword unless ``object_dynamics`` is one of :data:`DYNAMICS`
    (``"free"`` only with a ``table``) and ``object_density`` a finite number > 0 (kg/m^3)."""
    if object_dynamics not in DYNAMICS:
        raise ValueError(f"object_dynamics={object_dynamics!r}: expected 'fixed' or 'free'")
    if object_dynamics == "free" and not table:
        raise ValueError(
            "object_dynamics='free' needs a task with a table (task='table'): "
            "without a support the object would fall"
        )
    ok = isinstance(object_density, int | float | np.floating) and not isinstance(
        object_density, bool
    )
    if not (ok and math.isfinite(object_density) and object_density > 0.0):
        raise ValueError(f"object_density={object_density!r}: expected a finite number > 0 kg/m^3")


def add_free_joint(root, frame, mesh, density: float, table_geom: dict) -> None:
    """Make the object attached at ``frame`` (the attachment frame of ``root``, a
    ``dm_control.mjcf`` root) free: a free joint, the ``inertial`` of ``mesh`` (a watertight
    trimesh in the object frame, m) as a solid of ``density`` kg/m^3, gravity on and the
    probe's finger (``probe/finger``, attached later or before) gravity-compensated, and the
    floor (:data:`FLOOR_HEIGHT`), with the contact parameters of ``table_geom`` (a dict)."""
    if not mesh.is_watertight:
        raise ValueError("object_dynamics='free' needs a watertight reference mesh (its volume)")
    mass = float(mesh.volume) * density  # m = V rho
    inertia = np.asarray(mesh.moment_inertia, dtype=float) * density  # I = rho I_unit (kg m^2)
    full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2])
    frame.add("freejoint", name="free")
    frame.add(
        "inertial",
        pos=np.asarray(mesh.center_mass, dtype=float),
        mass=mass,
        fullinertia=(*full, inertia[1, 2]),
    )
    root.option.gravity = GRAVITY
    floor = {"type": "plane", "size": (0.0, 0.0, 1.0), "pos": (0.0, 0.0, FLOOR_HEIGHT)}
    root.worldbody.add("geom", name="floor", group=3, **(table_geom | floor))


def compensate_finger(probe) -> None:
    """Gravity compensation of the probe's finger body (the probe's ``mjcf`` model)."""
    probe.find("body", "finger").gravcomp = 1.0


class FreeObject:
    """The free object's joint in a compiled scene.

    Args:
        model, data: the compiled scene (with :func:`add_free_joint`) and its data.
        body: the object body's id.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, body: int):
        if model.body_jntnum[body] != 1:
            raise ValueError(f"body {body} has {model.body_jntnum[body]} joints: expected 1 free")
        joint = int(model.body_jntadr[body])
        self.model, self.data, self.body = model, data, body
        self.qadr, self.vadr = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])

    def set_pose(self, position: np.ndarray, quat: np.ndarray) -> None:
        """The object at ``position`` (3,) m, ``quat`` (4,) (w, x, y, z), at rest; also the
        joint's reference pose (``qpos0``), where ``mj_resetData`` puts it."""
        q = np.concatenate([position, quat])
        self.model.qpos0[self.qadr : self.qadr + 7] = q
        self.data.qpos[self.qadr : self.qadr + 7] = q
        self.data.qvel[self.vadr : self.vadr + 6] = 0.0

    def pose(self) -> np.ndarray:
        """(7,) the object's pose [x, y, z, qw, qx, qy, qz] (m), the quaternion normalized."""
        q = self.data.qpos[self.qadr : self.qadr + 7].copy()
        q[3:] /= np.linalg.norm(q[3:])
        return q

    def speeds(self) -> tuple[float, float]:
        """(speed of the origin m/s, angular speed rad/s) of the object."""
        v = self.data.qvel[self.vadr : self.vadr + 6]
        return float(np.linalg.norm(v[:3])), float(np.linalg.norm(v[3:]))

    def settle(self, min_steps: int = 0) -> int:
        """Step the scene (contacts on, the drive's control 0) until the object is at rest
        (:data:`SETTLE_SPEED`, :data:`SETTLE_SPIN`), at least ``min_steps`` and at most
        :data:`SETTLE_STEPS` steps; returns the steps run (0 if it was at rest). RuntimeError
        on a MuJoCo warning."""
        self.data.ctrl[:] = 0.0
        for n in range(SETTLE_STEPS + 1):
            speed, spin = self.speeds()
            rest = speed < SETTLE_SPEED and spin < SETTLE_SPIN and n >= min_steps
            if rest or n == SETTLE_STEPS:
                break
            mujoco.mj_step(self.model, self.data)
        if self.data.warning.number.any():
            raise RuntimeError("MuJoCo warning while the free object settled")
        return n


def moved(start: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(2,) [translation m, rotation deg] of ``pose`` (7,) from ``start`` (7,) (both
    [x, y, z, qw, qx, qy, qz]): |p - p0| and the angle of R0^T R."""
    shift = float(np.linalg.norm(pose[:3] - start[:3]))  # |p - p0| (m)
    r0 = Rotation.from_quat(start[3:], scalar_first=True)
    r1 = Rotation.from_quat(pose[3:], scalar_first=True)
    angle = float(np.degrees((r0.inv() * r1).magnitude()))  # |log(R0^T R)| (deg)
    return np.array([shift, angle])


def kept_dofs(model: mujoco.MjModel, finger: int) -> tuple[np.ndarray, np.ndarray]:
    """(qpos indices, qvel indices) of every joint not on the ``finger`` body: the state a
    touch's reset of the probe keeps (the free object's; empty for a fixed object)."""
    joints = np.flatnonzero(model.jnt_bodyid != finger)
    sizes = {int(mujoco.mjtJoint.mjJNT_FREE): (7, 6), int(mujoco.mjtJoint.mjJNT_BALL): (4, 3)}
    qpos, qvel = [], []
    for j in joints:
        nq, nv = sizes.get(int(model.jnt_type[j]), (1, 1))
        qpos.extend(range(model.jnt_qposadr[j], model.jnt_qposadr[j] + nq))
        qvel.extend(range(model.jnt_dofadr[j], model.jnt_dofadr[j] + nv))
    return np.array(qpos, dtype=int), np.array(qvel, dtype=int)
