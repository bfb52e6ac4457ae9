"""The arm drawn in the touch scene of ``TactilePoseArm-v0``: visual copies on mocap bodies.

The touches run in the probe's scene (``envs.scene``); the arm's kinematics in its own model
(``envs.arm_model``). For the frames and videos the touch scene gets, per body of the arm that
has geoms, a mocap body ``arm_visual_<i>`` holding visual-only copies of that body's geoms (class
``visual``: group 2, no contact; the meshes from the compiled arm model), which
:meth:`ArmVisual.show` puts at the arm's poses for a configuration. They cannot touch anything,
and the probe's contact windows (``envs.ray_geometry.static_reach``) count only geoms that can,
so the touches are those of the scene without them. The probe-only scene (``envs.free_space``)
gets the same mocap bodies without geoms, so both models have the same mocap poses to copy.
"""

from __future__ import annotations

import numpy as np

from envs._mujoco import mjcf, mujoco
from envs.arm_model import ArmScene

PREFIX = "arm_visual_"
_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
}
_SIZES = {"capsule": 2, "cylinder": 2, "sphere": 1, "box": 3}


def drawn_bodies(arm: ArmScene) -> list[int]:
    """Body ids of the arm (links and tool) that have geoms, in id order."""
    m = arm.model
    return [int(b) for b in arm.arm_bodies if m.body_geomnum[b] > 0]


def add_arm_visuals(root: mjcf.RootElement, arm: ArmScene, geoms: bool = True) -> None:
    """Add the mocap bodies ``arm_visual_<i>`` to ``root`` (a scene of ``envs.scene``), one per
    body of :func:`drawn_bodies`, with visual copies of its geoms if ``geoms``."""
    m = arm.model
    visual = root.find("default", "visual")
    for i, body in enumerate(drawn_bodies(arm)):
        mocap = root.worldbody.add("body", name=f"{PREFIX}{i}", mocap=True)
        if not geoms:
            continue
        first = m.body_geomadr[body]
        for g in range(first, first + m.body_geomnum[body]):
            _copy_geom(root, mocap, visual, m, g, f"{PREFIX}{i}_{g - first}")


def _copy_geom(root, body, visual, m: mujoco.MjModel, g: int, name: str) -> None:
    """A visual copy of the compiled geom ``g`` of ``m`` on ``body``."""
    kind = _TYPES.get(int(m.geom_type[g]))
    if kind is None:
        return  # no such geoms on the arm (planes, ellipsoids, ...)
    matid = m.geom_matid[g]
    rgba = m.mat_rgba[matid] if matid >= 0 else m.geom_rgba[g]
    spec = {"name": name, "dclass": visual, "type": kind, "rgba": rgba}
    spec |= {"pos": m.geom_pos[g], "quat": m.geom_quat[g]}
    if kind == "mesh":
        mesh = m.geom_dataid[g]
        v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
        root.asset.add(
            "mesh",
            name=f"{name}_mesh",
            vertex=m.mesh_vert[v0 : v0 + nv].ravel(),
            face=m.mesh_face[f0 : f0 + nf].ravel(),
        )
        spec["mesh"] = f"{name}_mesh"
    else:
        spec["size"] = m.geom_size[g, : _SIZES[kind]]
    body.add("geom", **spec)


class ArmVisual:
    """Puts the arm's visual copies in a compiled touch scene at the poses of a configuration.

    Args:
        arm: the arm's kinematics model.
        model: the compiled touch scene with :func:`add_arm_visuals`' bodies.
    """

    def __init__(self, arm: ArmScene, model: mujoco.MjModel):
        self.arm, self.model = arm, model
        self._bodies = drawn_bodies(arm)
        name2id = mujoco.mj_name2id
        ids = [
            name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{PREFIX}{i}")
            for i in range(len(self._bodies))
        ]
        self._ids = np.array(ids)
        self._mocap = model.body_mocapid[self._ids]

    def show(self, q: np.ndarray, data: mujoco.MjData) -> None:
        """Draw the arm at joint angles ``q`` (6,) rad: the mocap poses in ``data`` and the
        model's defaults for them (a touch resets its data to those)."""
        arm = self.arm
        arm.data.qpos[arm.qpos_adr] = q
        mujoco.mj_kinematics(arm.model, arm.data)
        pos, quat = arm.data.xpos[self._bodies], arm.data.xquat[self._bodies]
        self.model.body_pos[self._ids] = pos
        self.model.body_quat[self._ids] = quat
        data.mocap_pos[self._mocap] = pos
        data.mocap_quat[self._mocap] = quat
