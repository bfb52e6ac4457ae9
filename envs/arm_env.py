"""The Gymnasium environment ``TactilePoseArm-v0`` (see :class:`TactilePoseArmEnv`)."""

from __future__ import annotations

import numpy as np

from envs.actions import validate_action
from envs.arm_ik import ArmKinematics
from envs.arm_model import ArmScene
from envs.arm_visual import ArmVisual, add_arm_visuals
from envs.scene import _look_at_quat
from envs.tactile_pose_env import TactilePoseEnv

#: The ``overview`` camera of the arm env: position and target (world m, for the object at the
#: origin; it moves with the object as the others do) and field of view (deg): the arm and the
#: table in view.
OVERVIEW = ((0.55, -1.05, 0.75), (-0.2, 0.0, 0.1), 45.0)


class TactilePoseArmEnv(TactilePoseEnv):
    r"""``TactilePose-v0``'s probe finger on an arm: dm_control's Kinova JACO beside the table.

    ## Description
    The scene, the object, the tasks, the action (a ray), the observation and the guarded move
    are those of ``TactilePose-v0`` (``envs.tactile_pose_env``); the default task is ``table``.
    The probe is now a tool on the wrist of a six-joint arm (``envs.arm_model``: base at
    ``envs.arm_model.ARM_BASE``), and a ray is a touch only if the arm can get there:

    1. inverse kinematics (mink, ``envs.arm_ik``) puts the tool point, where the probe's base
       and tip are at travel 0, at the ray origin with the tool's axis along the ray (within
       1 mm and 0.6 deg; the probe itself is placed exactly on the ray);
    2. the joint path from the arm's rest pose to that solution is checked at 8 configurations
       with MuJoCo's collision detection: a link or the tool meeting the arm itself, the table
       or the object stops it;
    3. with both, the arm holds that configuration while the finger moves along the ray on its
       linear stage (the guarded move of ``envs.probe``, unchanged) and retracts; then the arm
       goes back to rest the way it came.

    The arm's moves are kinematic: they take no simulated time (`sim_time` is the touch's, as
    in ``TactilePose-v0``). A ray without an IK solution (out of reach, a joint limit) or with a
    path that meets something is a step without a touch: no contact, force 0, `travel` 0,
    `sim_time` 0 (reward 0), and the step counts (the TimeLimit sees it).

    ## Info
    That of ``TactilePose-v0`` plus `reachable` (bool: the arm got to the ray's start and the
    touch ran) and `arm_contact` (bool: the arm's path met the object, which stopped it; then
    `reachable` is False too). The finger's move cannot bring a link into contact: the arm holds
    still and the object is fixed, so a link meets the object or the table only on the path.
    With ``object_dynamics="free"`` a touch may push the object (``envs.object_dynamics``); the
    path checks of the next touches see it where it came to rest.

    ## Reachability
    ``reachable(rays)`` answers, for (N, 6) rays, what steps 1 and 2 decide from the arm's
    kinematics alone, with the table and the arm's own links but not the object (its true pose
    is unknown to the robot). So ``reachable`` in a step's info equals ``reachable([action])[0]``
    unless `arm_contact`. The answer is a function of the ray alone (IK from a fixed seed
    library, the path from rest; ``envs.arm_ik``): not of the episode, nor of what was asked
    or touched before.

    ## Rendering
    As ``TactilePose-v0``, with the arm drawn (``envs.arm_visual``) at the start of the last
    touch (at rest after a reset); the ``overview`` camera frames the arm and the table
    (:data:`OVERVIEW`), the others the object.

    ## Arguments
    Those of ``TactilePose-v0``, with ``task="table"`` by default.

    ## Version History
    * v0: initial version.
    """

    def __init__(self, object: str = "bunny", task: str = "table", **kwargs):
        super().__init__(object=object, task=task, **kwargs)  # builds self.arm_scene too
        self.arm = ArmKinematics(self.arm_scene)
        self._visual = ArmVisual(self.arm_scene, self.model)
        self._set_overview_camera()
        self._arm_q = self.arm.ready.copy()
        self._place_arm_object()
        self._visual.show(self._arm_q, self.data)

    def _scene_roots(self, config):
        """The touch scenes with the arm's visual copies (``envs.arm_visual``)."""
        scene, free = super()._scene_roots(config)
        self.arm_scene = ArmScene(self.asset, config.table, config.tip_radius)
        add_arm_visuals(scene, self.arm_scene)
        add_arm_visuals(free, self.arm_scene, geoms=False)
        return scene, free

    def _set_overview_camera(self) -> None:
        """Point the ``overview`` camera at the arm and the table (:data:`OVERVIEW`)."""
        cam = self.model.camera("overview").id
        position, target, fovy = (np.asarray(v, dtype=float) for v in OVERVIEW)
        self.model.cam_pos[cam] = position
        self.model.cam_quat[cam] = _look_at_quat(position, target)
        self.model.cam_fovy[cam] = fovy
        self._camera_pos = self.model.cam_pos.copy()

    def _place_arm_object(self) -> None:
        self.arm_scene.set_object_pose(self._pose[:3], self._pose[3:])

    @property
    def arm_configuration(self) -> np.ndarray:
        """(6,) the arm's joint angles (rad) at the start of the last touch (rest after a reset
        and while no touch was made)."""
        return self._arm_q.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        self._place_arm_object()
        self._arm_q = self.arm.ready.copy()
        self._visual.show(self._arm_q, self.data)
        info.update(reachable=True, arm_contact=False)
        return obs, info

    def step(self, action):
        origin, direction = validate_action(action)
        plan = self.arm.plan(origin, direction, objects=True)
        if not plan.reachable:
            self._touches += 1
            self.np_random.normal(0.0, self.noise_std, 3)  # drawn every step: one stream
            zeros = np.zeros(3)
            info = self._info(None, 0.0, 0.0)
            info.update(reachable=False, arm_contact=bool(plan.arm_contact))
            return self._obs(False, zeros, zeros, 0.0), -0.0, False, False, info
        self._arm_q = plan.q
        self._visual.show(plan.q, self.data)  # drawn at the touch (the touch resets to it)
        obs, reward, terminated, truncated, info = super().step(action)
        if self._free is not None:  # the arm's path checks see the object where it now is
            self._place_arm_object()
        info.update(reachable=True, arm_contact=False)
        return obs, reward, terminated, truncated, info

    def reachable(self, rays) -> np.ndarray:
        """(N,) bool: whether the arm can reach the start of each of ``rays`` (N, 6) (origin m,
        direction; as actions), from its kinematics only (IK, joint limits, its own links and
        the table; not the object). ValueError for rays that are not valid actions."""
        r = np.asarray(rays)
        if r.ndim != 2 or r.shape[1] != 6:
            raise ValueError(f"rays of shape {r.shape}: expected (N, 6) (origin, direction)")
        out = np.zeros(len(r), dtype=bool)
        for i, ray in enumerate(r):
            origin, direction = validate_action(ray)
            out[i] = self.arm.plan(origin, direction, objects=False).reachable
        return out

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["arm_q"] = self._arm_q.copy()
        return state

    def __setstate__(self, state: dict) -> None:
        super().__setstate__(state)
        self._arm_q = np.array(state["arm_q"], dtype=np.float64)
        self._place_arm_object()
        self._visual.show(self._arm_q, self.data)
