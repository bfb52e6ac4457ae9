"""Touch execution: the finger physically drives along a ray until contact, then retracts.

A touch is a guarded move, as a position-controlled robot with a wrist force sensor does it:

1. the base (mocap body ``probe_base``) is placed at the ray origin, its +z along the ray, the
   finger at rest at travel 0;
2. approach: the drive's setpoint advances at ``approach_speed`` while it is outside the *standoff
   sphere* (the object's bounding sphere grown by the tip radius and ``standoff``; the object cannot
   be touched there) and at ``probe_speed`` inside it. The standoff lets the finger settle to
   ``probe_speed`` before it can reach the object; the sphere only depends on the object's position
   and size, which the robot is given (never on its orientation);
3. the approach ends when the summed normal force of the tip's contacts reaches ``force_threshold``
   (contact), or without contact once the finger reaches ``travel_limit`` or has passed through the
   standoff sphere (nothing lies beyond it; a ray that misses the sphere ends at once, travel 0);
4. retract: the setpoint runs back to 0 at ``approach_speed`` and the finger follows.

Contacts are MuJoCo's own (``data.contact``, ``mujoco.mj_contactForce``). MuJoCo places a contact
midway between the penetrating surfaces (``dist`` < 0), so the object's surface point is
``pos - dist / 2 * n_out`` with ``n_out`` the object's outward normal; the reported point is that of
the contact with the largest normal force at the step of peak summed normal force.

Speed without shortcuts: outside the standoff sphere (approach) and on the way back (retract) no
contact can begin, so those stretches are stepped in C in chunks (``mj_step(..., nstep)``) that end
at or before the step at which the speed changes or the phase ends; inside the sphere the force is
monitored after every step. The trajectory is bit for bit that of plain single stepping (tested).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable

import mujoco
import numpy as np

_SETTLE_TOL = 1e-3  # m: the retract ends once the finger is back within 1 mm of travel 0


@dataclasses.dataclass(frozen=True)
class ProbeSettings:
    """Guarded-move settings (SI units).

    Attributes:
        probe_speed: setpoint speed inside the standoff sphere (m/s), i.e. the contact speed.
        approach_speed: setpoint speed in free space and for the retract (m/s).
        force_threshold: summed normal force that ends the approach (N).
        standoff: distance outside the object's bounding sphere (plus tip radius) at which the
            finger slows from ``approach_speed`` to ``probe_speed`` (m).
    """

    probe_speed: float = 0.25
    approach_speed: float = 1.0
    force_threshold: float = 1.0
    standoff: float = 0.02

    def __post_init__(self) -> None:
        for name in ("probe_speed", "approach_speed", "force_threshold", "standoff"):
            value = getattr(self, name)
            ok = isinstance(value, numbers.Real) and math.isfinite(value)
            if not (ok and (value >= 0.0 if name == "standoff" else value > 0.0)):
                bound = ">= 0" if name == "standoff" else "> 0"
                raise ValueError(f"{name}={value!r}: expected a finite number {bound}")


@dataclasses.dataclass(frozen=True)
class TouchResult:
    """Outcome of one touch.

    Attributes:
        contact: whether the force threshold was reached.
        point: (3,) noise-free contact point on the object surface, world m (NaN if no contact).
        normal: (3,) unit outward surface normal, world (NaN if no contact).
        force: peak summed normal force during the approach (N).
        travel: finger travel along the ray at the end of the approach (m).
        sim_time: simulated duration of approach plus retract (s).
        steps: number of physics steps.
    """

    contact: bool
    point: np.ndarray
    normal: np.ndarray
    force: float
    travel: float
    sim_time: float
    steps: int


class Probe:
    """Runs touches in a compiled scene (see ``envs.scene``).

    Args:
        model, data: the scene's ``MjModel`` / ``MjData``; ``data`` is reset at each touch.
        settings: guarded-move settings.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, settings: ProbeSettings):
        self.model, self.data, self.settings = model, data, settings
        name2id = mujoco.mj_name2id
        self._mocap = model.body_mocapid[name2id(model, mujoco.mjtObj.mjOBJ_BODY, "probe_base")]
        self._tip = name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "probe_tip")
        self.tip_radius = float(model.geom_size[self._tip, 0])
        actuator = name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "probe_drive")
        self.travel_limit = float(model.actuator_actrange[actuator, 1])
        max_speed = float(model.actuator_ctrlrange[actuator, 1])
        for name in ("probe_speed", "approach_speed"):
            if getattr(settings, name) > max_speed:
                value = getattr(settings, name)
                raise ValueError(f"{name}={value!r} m/s: expected <= the drive's {max_speed} m/s")
        # Steady-state lag of the finger behind the setpoint at probe_speed (m): kv v / kp.
        kp, kv = model.actuator_gainprm[actuator, 0], -model.actuator_biasprm[actuator, 2]
        self._lag = float(kv / kp * settings.probe_speed)
        self._force6 = np.zeros(6)
        self._sphere_center = np.zeros(3)
        self._sphere_radius = 0.0

    def set_object_sphere(self, center: np.ndarray, radius: float) -> None:
        """Bounding sphere of the object: ``center`` (3,) world m, ``radius`` m."""
        self._sphere_center = np.asarray(center, dtype=float).copy()
        self._sphere_radius = float(radius)

    def _slow_interval(self, origin: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
        """Travel interval [s_in, s_out] (m) where the tip centre is inside the standoff sphere."""
        radius = self._sphere_radius + self.tip_radius + self.settings.standoff
        rel = origin - self._sphere_center
        b = float(direction @ rel)
        disc = b * b - (float(rel @ rel) - radius * radius)
        if disc <= 0.0:  # the ray misses the sphere: nothing to approach
            return 0.0, 0.0
        root = math.sqrt(disc)
        return max(-b - root, 0.0), max(-b + root, 0.0)

    def _contact_force(self) -> tuple[float, int]:
        """Summed normal force (N) of the tip's contacts and the index of the largest one."""
        total, best, best_force = 0.0, -1, -1.0
        for i in range(self.data.ncon):
            mujoco.mj_contactForce(self.model, self.data, i, self._force6)
            force = self._force6[0]
            total += force
            if force > best_force:
                best, best_force = i, force
        return total, best

    def _surface_point(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Object surface point (3,) and outward normal (3,) of contact ``i``."""
        contact = self.data.contact[i]
        normal = contact.frame[:3].copy()  # MuJoCo: points from geom1 to geom2
        if contact.geom1 == self._tip:  # the object is geom2: its outward normal faces geom1
            normal = -normal
        point = contact.pos - 0.5 * contact.dist * normal  # undo the mid-penetration placement
        return point, normal / np.linalg.norm(normal)

    def touch(
        self,
        origin: np.ndarray,
        direction: np.ndarray,
        on_frame: Callable[[], None] | None = None,
        frame_dt: float = 1.0 / 30.0,
    ) -> TouchResult:
        """Drive the finger from ``origin`` (3,) along the unit ``direction`` (3,), then retract.

        ``on_frame`` (optional) is called at simulated times 0, frame_dt, 2 frame_dt, ... during the
        touch (the chunks stop there), e.g. to render a video frame; it must not change the physics.
        Raises RuntimeError if MuJoCo raised a warning (unstable or overfull simulation).
        """
        model, data, s = self.model, self.data, self.settings
        mujoco.mj_resetData(model, data)
        data.mocap_pos[self._mocap] = origin
        mujoco.mju_quatZ2Vec(data.mocap_quat[self._mocap], direction)
        s_in, s_out = self._slow_interval(origin, direction)
        dt, limit = float(model.opt.timestep), self.travel_limit
        # Far more steps than any touch needs (approach at probe_speed, retract, settling).
        budget = int(4.0 * limit * (1 / s.probe_speed + 1 / s.approach_speed) / dt) + 1000
        next_frame = 0.0 if on_frame is not None else math.inf
        steps, peak, point, normal = 0, 0.0, None, None
        qpos, act, ctrl = data.qpos, data.act, data.ctrl

        def advance(n: int) -> None:
            nonlocal next_frame, steps
            if on_frame is not None:
                if data.time >= next_frame - 1e-9:
                    on_frame()
                    next_frame += frame_dt
                n = min(n, max(1, int((next_frame - data.time) / dt + 1e-6)))
            mujoco.mj_step(model, data, n)
            steps += n
            if steps > budget:
                raise RuntimeError(
                    f"touch did not finish in {budget} steps; MuJoCo warnings: {_warnings(data)}"
                )

        # Approach. Chunks end at or before the step at which the setpoint crosses s_in or the
        # travel limit, so the speed switch and the end come at the same step as single stepping.
        s_out = s_out + self._lag if s_out > 0.0 else 0.0  # until the finger has left the sphere
        while True:
            if data.ncon:  # MuJoCo's contacts of the tip with the hulls
                force, best = self._contact_force()
                if force > peak:
                    peak = force
                    point, normal = self._surface_point(best)
                if force >= s.force_threshold:
                    break
            if act[0] >= s_out:  # the finger has passed the sphere: nothing more to touch
                break
            if act[0] >= limit:  # the setpoint stops at the travel limit: let the finger arrive
                if qpos[0] >= limit - _SETTLE_TOL:
                    break
                ctrl[0] = 0.0
                advance(1)
                continue
            if act[0] >= s_in:  # inside the standoff sphere: slow, watch every step
                ctrl[0] = s.probe_speed
                advance(1)
            else:  # free space: run the setpoint to the sphere (the finger lags behind it)
                ctrl[0] = s.approach_speed
                advance(max(int((min(s_in, limit) - act[0]) / (s.approach_speed * dt)), 1))
        travel = float(qpos[0])

        # Retract.
        ctrl[0] = -s.approach_speed
        while act[0] > 0.0 or qpos[0] > _SETTLE_TOL:
            n = int(act[0] / (s.approach_speed * dt)) if act[0] > 0.0 else 1
            advance(max(n, 1))
        if on_frame is not None:
            on_frame()
        if data.warning.number.any():  # e.g. unstable: MuJoCo reset the data and went on
            raise RuntimeError(f"MuJoCo warning during a touch: {_warnings(data)}")

        contact = peak >= s.force_threshold
        nan3 = np.full(3, np.nan)
        return TouchResult(
            contact=contact,
            point=point if contact else nan3,
            normal=normal if contact else nan3,
            force=float(peak),
            travel=travel,
            sim_time=float(data.time),
            steps=steps,
        )


def _warnings(data: mujoco.MjData) -> str:
    """The raised MuJoCo warnings as 'NAME x count' pairs."""
    raised = [f"{mujoco.mjtWarning(i).name} x{n}" for i, n in enumerate(data.warning.number) if n]
    return ", ".join(raised) or "none"
