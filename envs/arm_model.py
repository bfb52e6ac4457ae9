"""MJCF of the arm that carries the probe in ``TactilePoseArm-v0``: dm_control's Kinova JACO.

The arm is dm_control's ``third_party/kinova/jaco_arm.xml`` (six hinge joints; joints 2 and 3
limited, the others continuous; BSD-3-Clause, Kinova Robotics and the dm_control authors),
installed with dm_control, so nothing is downloaded. Its base stands at :data:`ARM_BASE` beside
the table (the table's edge is at x = -0.45 m), at the table's height, on a pedestal.

On the wrist (body ``b_6``, the frame of its site ``wristsite``: +z out of the wrist) the probe is
a tool of two capsules along +z: the *housing* of the finger's linear stage (radius
:data:`HOUSING_RADIUS`, :data:`HOUSING_LENGTH` long) and the probe's shaft (the touch scene's
0.2 m shaft, ``envs.scene``), ending two tip radii behind the *tool point*, the site
``jaco_arm/tool`` :data:`TOOL_LENGTH` m from the wrist: where the probe base and, at travel 0,
the tip centre are. The touch itself runs in the probe's own scene (``envs.probe``) with the base
at that pose; this model is for the arm's kinematics and collision checks only.

The model also holds the table top (``table`` task) and the object's collision hulls (body
``object/``, placed at the true pose by the env), with collision bits such that MuJoCo's collision
detection reports only arm-arm, arm-table and arm-object pairs (never table-object: the object
rests on the table).
"""

from __future__ import annotations

import os

import dm_control
import numpy as np

from envs._mujoco import mjcf, mujoco
from envs.scene import _SHAFT_LENGTH, OBJECT_BODY, _object_model
from envs.table import TABLE_HALF_SIZE, TABLE_HEIGHT, TABLE_RGBA

ARM_BASE = (-0.52, 0.0, TABLE_HEIGHT)  #: m, world position of the JACO's base (beside the table)
HOUSING_LENGTH = 0.06  #: m, the finger stage's housing on the wrist
HOUSING_RADIUS = 0.025  #: m
TOOL_LENGTH = HOUSING_LENGTH + _SHAFT_LENGTH  #: m, wrist site to the tool point (probe base)
TOOL_SITE = "jaco_arm/tool"
ARM_PREFIX = "jaco_arm/"
KINOVA_DIR = os.path.join(os.path.dirname(dm_control.__file__), "third_party", "kinova")
JACO_XML = os.path.join(KINOVA_DIR, "jaco_arm.xml")
# Collision bits: the arm (and its tool) collides with itself, the table and the object; the
# table and the object only with the arm.
_ARM_BITS = (2, 2 | 4)  # contype, conaffinity
_STATIC_BITS = (4, 0)
TOOL_RGBA = (0.55, 0.55, 0.6, 1.0)


def build_arm_scene(asset, table: bool, tip_radius: float) -> mjcf.RootElement:
    """The arm with its tool, the table top when ``table`` and the object's collision hulls.

    Args:
        asset: the object (an ``envs.objects.ObjectAsset``).
        table: whether the scene has the ``table`` task's table top.
        tip_radius: the probe tip's radius (m); the shaft ends two of them behind the tool point.
    Returns:
        the ``mjcf.RootElement``; compile with ``envs.scene.compile_scene``.
    """
    root = mjcf.RootElement(model="tactilepose_arm")
    arm = mjcf.from_path(JACO_XML)
    for geom in arm.find_all("geom"):
        geom.set_attributes(contype=_ARM_BITS[0], conaffinity=_ARM_BITS[1])
    _add_tool(arm, tip_radius)
    frame = root.attach(arm)
    frame.pos = ARM_BASE
    obj = _object_model(asset)
    for geom in obj.find_all("geom"):
        if geom.name != "visual":  # the collision hulls; the visual mesh has no contact
            geom.set_attributes(contype=_STATIC_BITS[0], conaffinity=_STATIC_BITS[1])
    root.attach(obj)
    if table:
        half = TABLE_HALF_SIZE
        root.worldbody.add(
            "geom",
            name="table",
            type="box",
            size=half,
            pos=(0.0, 0.0, TABLE_HEIGHT - half[2]),
            rgba=TABLE_RGBA,
            contype=_STATIC_BITS[0],
            conaffinity=_STATIC_BITS[1],
        )
    return root


def _add_tool(arm: mjcf.RootElement, tip_radius: float) -> None:
    """The probe tool on the wrist: housing and shaft capsules along the wrist site's +z, and
    the tool point site :data:`TOOL_SITE`."""
    wrist = arm.find("site", "wristsite")
    tool = arm.find("body", "b_6").add("body", name="tool", quat=wrist.quat)
    common = {"type": "capsule", "rgba": TOOL_RGBA, "mass": 1e-6}
    common |= {"contype": _ARM_BITS[0], "conaffinity": _ARM_BITS[1]}
    tool.add(
        "geom",
        name="housing",
        fromto=(0.0, 0.0, HOUSING_RADIUS, 0.0, 0.0, HOUSING_LENGTH),
        size=(HOUSING_RADIUS,),
        **common,
    )
    tool.add(
        "geom",
        name="shaft",
        fromto=(0.0, 0.0, HOUSING_LENGTH, 0.0, 0.0, TOOL_LENGTH - 2.0 * tip_radius),
        size=(0.6 * tip_radius,),
        **common,
    )
    tool.add("site", name="tool", pos=(0.0, 0.0, TOOL_LENGTH), size=(0.005,))


class ArmScene:
    """The compiled arm scene and the ids the kinematics needs.

    Attributes:
        model, data: ``MjModel`` / ``MjData`` (the data is a scratch copy for checks).
        qpos_adr: (6,) qpos addresses of the arm's joints; ``limited`` (6,) bool and ``lower``,
            ``upper`` (6,) rad: their limits (continuous joints: -inf, inf).
        tool_site: id of :data:`TOOL_SITE`; ``arm_bodies``: body ids; ``arm_geoms``,
            ``object_geoms``, ``table_geoms``: geom id sets.
    """

    def __init__(self, asset, table: bool, tip_radius: float):
        root = build_arm_scene(asset, table, tip_radius)
        self.model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
        self.model.opt.gravity[:] = 0.0
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = [j for j in range(m.njnt) if m.joint(j).name.startswith(ARM_PREFIX)]
        self.qpos_adr = np.array([m.jnt_qposadr[j] for j in joints])
        self.limited = np.array([bool(m.jnt_limited[j]) for j in joints])
        self.lower = np.where(self.limited, m.jnt_range[joints, 0], -np.inf)
        self.upper = np.where(self.limited, m.jnt_range[joints, 1], np.inf)
        self.tool_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
        self.object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
        root_of = m.body_rootid
        arm_root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ARM_PREFIX)
        self.arm_bodies = np.flatnonzero(root_of == arm_root)  #: body ids of the arm
        bodies = m.geom_bodyid
        self.arm_geoms = {g for g in range(m.ngeom) if root_of[bodies[g]] == arm_root}
        self.object_geoms = {g for g in range(m.ngeom) if bodies[g] == self.object_body}
        self.table_geoms = {g for g in range(m.ngeom) if m.geom(g).name == "table"}

    def set_object_pose(self, position: np.ndarray, quat: np.ndarray) -> None:
        """Fix the object's hulls at ``position`` (3,) m, ``quat`` (4,) (w, x, y, z)."""
        self.model.body_pos[self.object_body] = position
        self.model.body_quat[self.object_body] = quat
