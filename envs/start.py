"""Where the finger starts a touch: at the ray origin, behind it (a blocked start), or nowhere.

The finger reaches its start pose moving along the ray (+direction). If its tip, at the ray
origin, would overlap the object (MuJoCo finds a contact there), it comes from the nearest point
behind the origin where the tip is clear, searched backwards in :data:`ARRIVAL_STEP` steps
(``envs.probe``, *blocked start*). With another static collision geom in the scene (the ``table``
task's table), a start where the tip would overlap *it*, at the origin or on the way back, cannot
be reached at all: the touch is a step without a move (``None``). The tests are MuJoCo's own
collision test of the tip, on a scratch ``MjData`` (the scene's data is not touched).
"""

from __future__ import annotations

import numpy as np

from envs._mujoco import mujoco

ARRIVAL_STEP = 1e-3  #: m, step of the backward search for the clear start of a blocked start
CLEAR, OBJECT, OTHER = 0, 1, 2  #: what the tip overlaps at a start: nothing, the object, other


class StartSearch:
    """The start of the finger's guarded move (module docstring).

    Args:
        model: the compiled scene.
        tip, mocap: the tip geom's id and the probe base's mocap index.
        object_body: the object body's id.
        contact_radius: radius (m) of the ball about the object body's origin outside which the
            tip cannot touch the object.
        data: the scene's data, where a free object's pose is read (``envs.object_dynamics``;
            a fixed object's is the model's ``body_pos``).
    """

    def __init__(
        self, model, tip: int, mocap: int, object_body: int, contact_radius: float, data=None
    ):
        self.model, self._tip, self._mocap = model, tip, mocap
        self._object_body, self.contact_radius = object_body, contact_radius
        self._scratch = mujoco.MjData(model)
        free = model.body_jntnum[object_body] > 0 and data is not None
        #: the live data and the qpos address of a free object's joint (None: fixed)
        self._live = (
            (data, int(model.jnt_qposadr[model.body_jntadr[object_body]])) if free else None
        )
        bodies = model.geom_bodyid[(model.geom_contype != 0) | (model.geom_conaffinity != 0)]
        finger = model.geom_bodyid[tip]
        #: whether a collision geom other than the object's and the finger's exists (the table)
        self.others = bool(np.any((bodies != object_body) & (bodies != finger)))

    def overlap(self, position: np.ndarray, direction: np.ndarray) -> int:
        """What the tip overlaps at slide travel 0 with the base at ``position`` (3,) and +z
        along ``direction``: :data:`CLEAR`, :data:`OBJECT` or :data:`OTHER` (anything else,
        whether or not it also overlaps the object)."""
        m, d = self.model, self._scratch
        d.qpos[:] = 0.0
        if self._live is not None:  # the free object where it is now
            live, a = self._live
            d.qpos[a : a + 7] = live.qpos[a : a + 7]
        d.mocap_pos[self._mocap] = position
        mujoco.mju_quatZ2Vec(d.mocap_quat[self._mocap], direction)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        c = d.contact
        mine = (c.geom1 == self._tip) | (c.geom2 == self._tip)
        if not d.ncon or not np.any(mine):
            return CLEAR
        others = np.where(c.geom1[mine] == self._tip, c.geom2[mine], c.geom1[mine])
        return OTHER if np.any(m.geom_bodyid[others] != self._object_body) else OBJECT

    def offset(self, origin: np.ndarray, direction: np.ndarray) -> float | None:
        """Distance (m) behind ``origin`` at which the finger starts: 0 if the tip is clear at
        the origin, else the nearest multiple of :data:`ARRIVAL_STEP` at which it is; None if
        the tip would overlap another geom than the object there or on the way (no move)."""
        center = self.model.body_pos[self._object_body]
        if self._live is not None:
            live, a = self._live
            center = live.qpos[a : a + 3]
        far = float(np.linalg.norm(origin - center)) > self.contact_radius
        if far and not self.others:
            return 0.0  # the tip cannot reach any hull from here
        at_origin = self.overlap(origin, direction)
        if at_origin != OBJECT:
            return None if at_origin == OTHER else 0.0
        # Beyond the chord of the contact ball (at most 2 contact_radius long) the tip is clear.
        n_max = int(2.0 * self.contact_radius / ARRIVAL_STEP) + 2
        for k in range(1, n_max + 1):
            back = k * ARRIVAL_STEP
            found = self.overlap(origin - back * direction, direction)
            if found != OBJECT:
                return None if found == OTHER else back
        return n_max * ARRIVAL_STEP  # not reached: clear there by the contact ball
