"""Touch execution: the finger physically drives along a ray until contact, then retracts.

A touch is a guarded move, as a position-controlled robot with a wrist force sensor does it. The
move depends only on what the robot knows: the ray and the *search region*, a ball that surely
holds the object (``set_search_region``; the env passes a ball about the prior position), grown by
the tip radius and ``standoff``. Never on the object's true pose:

1. the base (the mocap body ``probe/``) is placed at the ray origin, its +z along the ray, the
   finger at rest at travel 0;
2. approach: the drive's setpoint advances at ``approach_speed`` outside the search region and at
   ``probe_speed`` inside it (the standoff lets the finger settle to ``probe_speed`` before it can
   reach the object);
3. the approach ends when the summed normal force of the tip's contacts reaches ``force_threshold``
   (contact; a miss when the strongest contact is not on the object: the table blocked it), or
   without contact once the finger reaches ``travel_limit`` or has left the search region
   (nothing can lie beyond it). A ray that misses the search region cannot touch anything: it
   ends at once, travel 0, no step;
4. retract: the setpoint runs back to 0 at ``approach_speed`` and the finger follows (a finger
   held by a hull behind it, its tip past the hull's edge, finishes with collision detection
   off: ``Probe._retract``).

So a touch's travel, duration and step count are a function of the ray, the search region and,
for a contact, the travel at which the contact happened: nothing else about the true pose.

*Blocked start.* The finger reaches its start pose moving along the ray (+direction). If its tip,
at the ray origin, would overlap the object (an origin inside the object or closer to it than the
tip radius: MuJoCo finds a contact there), the finger cannot get there: it comes from the nearest
point behind the origin where the tip is clear (searched backwards in 1 mm steps: ``envs.start``)
and meets the surface on its way. The touch is then the same guarded move with the base placed at
that point (the finger starts there at rest, at travel 0 of the slide); ``TouchResult.travel``
stays measured from the ray origin, so it is negative when the finger stopped before reaching it.
The point, normal and force are MuJoCo's contact on the object, as for any touch. A tip clear at the
origin (every origin farther than the tip radius from the collision hulls) is not affected at all.
A start where the tip would overlap another static geom (the table), at the origin or on the way
back, cannot be reached: a touch without a move (no contact, force 0, travel 0, sim_time 0).

Contacts are MuJoCo's own (``data.contact``, ``mujoco.mj_contactForce``). MuJoCo places a contact
midway between the penetrating surfaces (``dist`` < 0), so the object's surface point is
``pos - dist / 2 * n_out`` with ``n_out`` the object's outward normal; the reported point is that of
the contact with the largest normal force at the step of peak summed normal force.

Speed without shortcuts: the physics is always ``mj_step``; chunking (``mj_step(..., nstep)``, in
C) only decides how many steps run per Python call. A chunk must end at or before the step at which
any decision of the loop could change: the speed switch, the end of a phase, a frame time, or the
first step at which a contact could exist. For the last one the probe uses the true geometry of the
model (``envs.ray_geometry.ConvexReach``): each collision hull bounded by its 26-DOP, pushed out by
the tip radius and the margins, holds every tip centre that touches the hull, so the ray's travel
intervals through those polytopes, each grown by ``_GUARD``, are the *windows* outside which no
contact can exist. The approach runs in chunks until the setpoint (which the finger trails) reaches
the next window and again once the finger is past it, also inside the search region; inside a
window the contacts are read after every step. The retract runs in chunks once the finger is clear
of every window at or below its travel. In the chunks MuJoCo's collision detection is switched off
(``mjDSBL_CONTACT``): it would find nothing there, and it is a third of a step's cost; given a
probe-only ``free_model``, chunks of 8+ steps and the rest of a retract run there (not while frames
are streamed)
(``envs.free_space``: no object geoms to place, 60 % of the step's cost). The
trajectory and every output are bit for bit those of plain single stepping with collisions always
on (tested); the true geometry only changes the batching. (Where a blocked start begins is physics,
not batching: MuJoCo's own collision test of the tip against the hulls, on a scratch ``MjData``.)
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Callable

import numpy as np

from envs._mujoco import mujoco
from envs.free_space import FreeSpace
from envs.object_dynamics import kept_dofs
from envs.physics import ScenePhysics
from envs.probe_bounds import ServoPhysics, check_settings
from envs.ray_geometry import ball_interval, collision_radius, merge, static_reach
from envs.start import StartSearch
from envs.touch_types import ProbeSettings, TouchResult

_SETTLE_TOL = 1e-3  # m: the retract ends once the finger is back within 1 mm of travel 0
# m: slack of the contact ball, for the finger's discrete-time deviation from its setpoint (it lags
# behind it; the critically damped servo does not overshoot) and one step of travel at 1 m/s.
_GUARD = 5e-3
_BEHIND = -0.02  # m: below the slide's lower limit (-0.01 m) minus _GUARD: the finger stays above
_CONTACT_BIT = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
_FREE_MIN = 8  # steps: shorter contact-free chunks stay in the scene (copying costs ~4 steps)
_HELD_STEPS = 200  # steps: a finger that long without retracting is held (Probe._retract)
_HELD_MOVE = 1e-7  # m: less than this back per step counts as not moving


class Probe:
    """Runs touches in a compiled scene (see ``envs.scene``).

    Args:
        model, data: the scene's ``MjModel`` / ``MjData``; ``data`` is reset at each touch but
            for the joints off the finger (a free object's state, ``envs.object_dynamics``).
        settings: guarded-move settings.
        free_model: optional, the probe alone (``envs.scene.build_free_scene``): the contact-free
            chunks then run there (``envs.free_space``; same trajectory, cheaper steps).

    Until ``set_search_region`` is called the search region is all of space: every touch runs at
    ``probe_speed`` until contact or the travel limit.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        settings: ProbeSettings,
        free_model: mujoco.MjModel | None = None,
    ):
        self.model, self.data, self.settings = model, data, settings
        self.physics = ScenePhysics(model, data)
        self._mocap, self._tip = self.physics.base_mocap, self.physics.tip_geom
        self.tip_radius = float(model.geom_size[self._tip, 0])
        actuator = self.physics.drive
        self.travel_limit = float(model.actuator_actrange[actuator, 1])
        max_speed = float(model.actuator_ctrlrange[actuator, 1])
        for name in ("probe_speed", "approach_speed"):
            if getattr(settings, name) > max_speed:
                value = getattr(settings, name)
                raise ValueError(f"{name}={value!r} m/s: expected <= the drive's {max_speed} m/s")
        check_settings(settings, ServoPhysics.of(model, self._tip, actuator))  # envs.probe_bounds
        # Steady-state lag of the finger behind the setpoint at probe_speed (m): kv v / kp.
        kp, kv = model.actuator_gainprm[actuator, 0], -model.actuator_biasprm[actuator, 2]
        self._lag = float(kv / kp * settings.probe_speed)
        self._search_center = np.zeros(3)
        self._search_radius = math.inf
        self._object_body = self.physics.object_body
        #: farthest point (m) of the object's collision geoms (hulls) from its body origin, with
        #: their margins; known from the object model alone (no pose).
        self.hull_radius = collision_radius(model, self._object_body)
        #: radius (m) of the contact ball about the object body's origin (batching only).
        tip_margin = float(model.geom_margin[self._tip])
        self.contact_radius = self.hull_radius + self.tip_radius + tip_margin
        self._start = StartSearch(
            model, self._tip, self._mocap, self._object_body, self.contact_radius, data
        )
        #: the state of a free object (envs.object_dynamics), kept at the probe's reset
        self._kept = kept_dofs(model, self.physics.finger_body)
        self._reach = static_reach(model, self.physics.finger_body, self.tip_radius + tip_margin)
        #: switch collisions off in steps where no contact can exist (tests compare with False);
        #: only where every collision geom but the tip's is static (the windows know them all)
        self.skip_free_collisions = self._reach is not None
        self._free = FreeSpace(model, free_model) if free_model and self._reach else None

    def set_search_region(self, center: np.ndarray, radius: float) -> None:
        """The ball the robot knows holds the object: ``center`` (3,) world m, ``radius`` m.

        The search region is this ball grown by the tip radius and ``standoff``. It must hold the
        object (at its true pose) for every contact to be found; the probe never checks this.
        """
        c = np.asarray(center, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"search region center {center!r}: expected 3 finite numbers (m)")
        if not (isinstance(radius, numbers.Real) and math.isfinite(radius) and radius >= 0.0):
            raise ValueError(f"search region radius={radius!r}: expected a finite number >= 0 (m)")
        self._search_center = c.copy()
        self._search_radius = float(radius)

    @property
    def search_region(self) -> tuple[np.ndarray, float]:
        """(centre (3,) world m, radius m) as last set (radius inf: all of space)."""
        return self._search_center.copy(), self._search_radius

    def _surface_point(self, i: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Object surface point (3,) and outward normal (3,) of contact ``i``; (None, None) for
        a contact with another geom (the table: the move is blocked, the touch a miss)."""
        contact = self.data.contact[i]
        other = contact.geom2 if contact.geom1 == self._tip else contact.geom1
        if self.model.geom_bodyid[other] != self._object_body:
            return None, None
        normal = contact.frame[:3].copy()  # MuJoCo: points from geom1 to geom2
        if contact.geom1 == self._tip:  # the object is geom2: its outward normal faces geom1
            normal = -normal
        point = contact.pos - 0.5 * contact.dist * normal  # undo the mid-penetration placement
        return point, normal / np.linalg.norm(normal)

    def start_offset(self, origin: np.ndarray, direction: np.ndarray) -> float | None:
        """Distance (m) behind ``origin`` at which the finger starts: 0 if the tip is clear at
        the origin, else the nearest multiple of ``envs.start.ARRIVAL_STEP`` at which it is
        (blocked start); None when the table is in the way (``envs.start``: no move)."""
        return self._start.offset(origin, direction)

    def touch(
        self,
        origin: np.ndarray,
        direction: np.ndarray,
        on_frame: Callable[[], None] | None = None,
        frame_dt: float = 1.0 / 30.0,
    ) -> TouchResult:
        """Drive the finger from ``origin`` (3,) (from behind it for a blocked start, see the
        module docstring) along the unit ``direction`` (3,), then retract.

        ``on_frame`` (optional) is called at simulated times 0, frame_dt, 2 frame_dt, ... during the
        touch (the chunks stop there), e.g. to render a video frame; it must not change the physics.
        Raises RuntimeError if MuJoCo raised a warning (unstable or overfull simulation)."""
        model, data, s = self.model, self.data, self.settings
        back = self.start_offset(origin, direction)
        if back is None:  # the tip cannot get to its start (the table): a step without a move
            return TouchResult(False, np.full(3, np.nan), np.full(3, np.nan), 0.0, 0.0, 0.0, 0)
        search, windows = self._place(origin, direction, back)
        dt, limit = float(model.opt.timestep), self.travel_limit
        # Far more steps than any touch needs (approach at probe_speed, retract, settling).
        budget = int(4.0 * limit * (1 / s.probe_speed + 1 / s.approach_speed) / dt) + 1000
        if self._free is not None:
            self._free.reset()  # clears its warnings
        state = {"steps": 0, "budget": budget, "on_frame": on_frame, "frame_dt": frame_dt}
        state["next_frame"] = 0.0 if on_frame is not None else math.inf
        advance = functools.partial(self._advance, state)
        try:
            peak, point, normal = self._approach(advance, search, windows)
            travel = self.physics.travel() - back if back else self.physics.travel()  # from origin
            self._retract(advance, windows)
        finally:
            self._set_collisions(True)
        if on_frame is not None:
            on_frame()
        for d in (data, self._free.data) if self._free is not None else (data,):
            if d.warning.number.any():  # e.g. unstable: MuJoCo reset the data and went on
                raise RuntimeError(f"MuJoCo warning during a touch: {_warnings(d)}")

        contact = peak >= s.force_threshold and point is not None  # not blocked by the table
        point, normal = (point, normal) if contact else (np.full(3, np.nan),) * 2
        return TouchResult(
            contact, point, normal, float(peak), travel, float(data.time), state["steps"]
        )

    def _advance(self, state: dict, n: int, collide: bool, settle: float = 0.0) -> None:
        """Runs ``n`` steps of a touch, fewer to stop at the next frame time (``state``: steps,
        budget, on_frame, frame_dt, next_frame; counts the steps). ``settle`` (setpoint step, m):
        the rest of the retract, in the free scene where it is used."""
        model, data, on_frame = self.model, self.data, state["on_frame"]
        dt = float(model.opt.timestep)
        if on_frame is not None:
            if data.time >= state["next_frame"] - 1e-9:
                on_frame()
                state["next_frame"] += state["frame_dt"]
            n = min(n, max(1, int((state["next_frame"] - data.time) / dt + 1e-6)))
        free = not collide and on_frame is None and self.skip_free_collisions and self._free
        if free and settle:  # the rest of the retract (setpoint step ``settle`` m)
            n = self._free.retract(data, settle, _SETTLE_TOL, state["budget"] - state["steps"])
        elif free and n >= _FREE_MIN:
            self._free.step(data, n)
        else:
            self._set_collisions(collide)
            mujoco.mj_step(model, data, n)
        state["steps"] += n
        if state["steps"] > state["budget"]:
            raise RuntimeError(
                f"touch did not finish in {state['budget']} steps; "
                f"MuJoCo warnings: {_warnings(data)}"
            )

    def _set_collisions(self, on: bool) -> None:
        """MuJoCo's collision detection on or off (``mjDSBL_CONTACT``; off: no contact possible)."""
        flags = self.model.opt.disableflags
        off = flags & _CONTACT_BIT
        if on and off:
            self.model.opt.disableflags = flags & ~_CONTACT_BIT
        elif not on and not off and self.skip_free_collisions:
            self.model.opt.disableflags = flags | _CONTACT_BIT

    def _approach(self, advance, search, windows) -> tuple[float, object, object]:
        """Approach phase of :meth:`touch`: (peak force N, point (3,) | None, normal (3,) | None).

        The decisions (speed, end) depend on the setpoint act[0] only, and a chunk ends at or
        before the step at which the setpoint crosses the next threshold, so every step gets the
        ctrl of single stepping."""
        data, s, limit = self.data, self.settings, self.travel_limit
        dt = float(self.model.opt.timestep)
        ph = self.physics
        (s_in, s_end), qpos, act, ctrl = search, ph.qpos, ph.act, ph.ctrl
        peak, point, normal, k = 0.0, None, None, 0
        while True:
            if data.ncon:  # MuJoCo's contacts: the tip's are read
                force, best = self.physics.touch_force()
                if force > peak:
                    peak = force
                    point, normal = self._surface_point(best)
                if force >= s.force_threshold:
                    break
            if act[0] >= s_end:  # the finger has left the search region: nothing to touch
                break
            if act[0] >= limit:  # the setpoint stops at the travel limit: let the finger arrive
                if qpos[0] >= limit - _SETTLE_TOL:
                    break
                ctrl[0] = 0.0
                advance(1, True)
                continue
            speed = s.probe_speed if act[0] >= s_in else s.approach_speed
            ctrl[0] = speed
            while k < len(windows) and qpos[0] > windows[k][1]:
                k += 1  # the finger (behind its setpoint) is past that window
            if k < len(windows) and windows[k][0] <= act[0]:
                advance(1, True)  # contact possible: read the contacts after every step
                continue
            # No contact can exist before the setpoint reaches the next threshold.
            nxt = windows[k][0] if k < len(windows) else math.inf
            ahead = [b for b in (s_in, nxt, s_end, limit) if b > act[0]]
            advance(max(int((min(ahead) - act[0]) / (speed * dt)), 1), False)
        return peak, point, normal

    def _retract(self, advance, windows) -> None:
        """Retract phase of :meth:`touch`: the setpoint back to 0, the finger within
        ``_SETTLE_TOL`` of it. Collisions stay on until the finger is clear of every window at
        or below its travel (it only moves back), or until it is held: the setpoint at 0 and the
        finger not a ``_HELD_MOVE`` further back in ``_HELD_STEPS`` steps in a row (a tip that
        passed a hull's edge with its momentum, the hull now behind it; the slide cannot go
        around it). A held finger finishes the retract with collision detection off: the touch
        was already measured, and the return path is the one it came along."""
        speed = self.settings.approach_speed
        dt = float(self.model.opt.timestep)
        qpos, act = self.physics.qpos, self.physics.act
        self.physics.ctrl[0] = -speed
        held = 0  # steps in a row with the setpoint at 0 and the finger not moving back
        while act[0] > 0.0 or qpos[0] > _SETTLE_TOL:
            n = max(int(act[0] / (speed * dt)) if act[0] > 0.0 else 1, 1)
            if held < _HELD_STEPS and any(lo <= qpos[0] and hi >= _BEHIND for lo, hi in windows):
                before = float(qpos[0])
                advance(1, True)
                held = held + 1 if act[0] <= 0.0 and qpos[0] > before - _HELD_MOVE else 0
            else:
                if held >= _HELD_STEPS:  # off whatever skip_free_collisions says
                    self.model.opt.disableflags |= _CONTACT_BIT
                advance(n, False, speed * dt)

    def _place(
        self, origin: np.ndarray, direction: np.ndarray, back: float
    ) -> tuple[tuple[float, float], list[tuple[float, float]]]:
        """Reset the data and place the base for a touch along the unit ``direction``: at
        ``origin``, or ``back`` m behind it for a blocked start. Returns, in travel from the
        base (m), the setpoint interval of the search region ``(s_in, s_end)`` and the windows
        of tip-centre travel where a contact is possible (``_GUARD`` included)."""
        if back:  # blocked start: the base goes where the finger can be
            origin = origin - back * direction
        kept = self.data.qpos[self._kept[0]], self.data.qvel[self._kept[1]]  # copies
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._kept[0]], self.data.qvel[self._kept[1]] = kept  # a free object's
        self.physics.place_base(origin, direction)
        # What the robot knows: the search region (setpoint travel where it is slow, and where it
        # ends: once the finger, lagging by _lag, has left the region; 0 if the ray misses it).
        search = ball_interval(
            origin,
            direction,
            self._search_center,
            self._search_radius + self.tip_radius + self.settings.standoff,
        )
        s_in, s_end = (search[0], search[1] + self._lag) if search else (0.0, 0.0)
        # Batching only: where the tip centre can touch a hull (true geometry).
        if self._reach is None:  # a moving body besides the finger: contacts possible anywhere
            return (s_in, s_end), [(-math.inf, math.inf)]
        return (s_in, s_end), merge(self._reach.intervals(origin, direction), _GUARD)


def _warnings(data: mujoco.MjData) -> str:
    """The raised MuJoCo warnings as 'NAME x count' pairs."""
    raised = [f"{mujoco.mjtWarning(i).name} x{n}" for i, n in enumerate(data.warning.number) if n]
    return ", ".join(raised) or "none"
