"""The Gymnasium environment ``TactilePose-v0`` (see :class:`TactilePoseEnv`)."""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable

import gymnasium
import numpy as np
from gymnasium import utils

from envs._mujoco import mujoco
from envs.actions import validate_action
from envs.env_args import check_geometry, check_rendering, check_scalars
from envs.env_copies import episode_state, restore_episode
from envs.env_rendering import EnvRendering
from envs.object_dynamics import (
    DEFAULT_DENSITY,
    RESET_STEPS,
    FreeObject,
    check_dynamics,
    moved,
)
from envs.objects import resolve_object
from envs.probe import Probe, ProbeSettings
from envs.render import SceneRenderer
from envs.scene import SceneConfig, build_free_scene, build_scene, compile_scene
from envs.spaces import env_spaces
from envs.table import search_spread, table_setup
from envs.tasks import DEFAULT_TASK, draw_poses, resolve_task, task_info


class TactilePoseEnv(EnvRendering, gymnasium.Env, utils.EzPickle):
    r"""Active tactile pose estimation: a probe finger touches an object fixed at an unknown pose.

    ## Description
    A MuJoCo scene holds an object (the Stanford bunny by default) fixed in space at an unknown
    true pose and a probe finger: a capsule with a spherical tip on a slide joint, driven by a
    servo.
    Each step the agent chooses a ray; the probe's base is placed at the ray origin, the finger
    physically drives along the ray, then retracts. The env returns the contact read from MuJoCo's
    contacts (noisy point, normal, peak force). This is the setting of Murali & Kaboli,
    "Comparison of Information-Gain Criteria for Action Selection" (§III).

    The guarded move uses only what the robot knows, the ray and the prior: the *search region* is
    the ball about the prior position `prior_pose[:3]` of radius
    r_obj + sqrt(3) `prior_translation_range` + `tip_radius` + `standoff`, with r_obj the
    object's bounding radius (of its reference mesh and its collision hulls) about its frame
    origin, its volume centroid. The true position lies
    within sqrt(3) `prior_translation_range` of the prior's, so the object lies inside the region.
    The finger moves at `approach_speed` outside the region and at `probe_speed` inside it; the
    approach ends when the summed contact normal force reaches `force_threshold` (a contact), at
    `travel_limit`, or once the finger has left the region (nothing can lie beyond it). A ray
    that misses the search region cannot touch anything, so it ends at once: travel 0,
    `sim_time` 0. Hence `travel`, `sim_time` and the reward depend on the true pose only through
    the contact itself (where along the ray it happened); a miss through the region costs the
    full slow crossing of it.

    ## Action Space
    `Box(low, high, (6,), float32)`: a ray. The direction need not be normalized. Actions of any
    real dtype are accepted and used in float64: float32 (as sampled from the space), float64 (as
    the agents produce them; Gymnasium's `Box.contains` says False for them, as for any dtype
    that does not cast safely to float32), integers. Other dtypes (complex, str, bool, object)
    raise `ValueError`.

    | Num | Action                 | Min  | Max | Unit |
    |-----|------------------------|------|-----|------|
    | 0-2 | ray origin x, y, z     | -0.5 | 0.5 | m (world) |
    | 3-5 | ray direction x, y, z  | -1   | 1   | any nonzero length (normalized) |

    Every action in the space is a touch. `ValueError` (naming the value) only for input outside
    it: a wrong shape, a non-finite value, a zero direction, or an origin outside the workspace
    cube.

    *Blocked start*: the finger reaches its start pose moving along the ray. An origin inside the
    object, or closer to it than `tip_radius` (MuJoCo would find the tip in contact at the start),
    is a pose the finger cannot reach: it comes along the ray from the nearest point behind the
    origin where the tip is clear (searched in 1 mm steps) and meets the object's surface on the
    way. The step is that guarded move, the same as any touch: a contact on the true surface (or,
    rarely, a graze below the force threshold, after which the finger goes on along the ray),
    `travel` measured from the origin and so negative, `sim_time` from that start point (approach
    + retract), reward `-sim_time`, the same obs and info keys. A robot commanded there would
    observe exactly this; an error would instead reveal the true pose. An origin whose tip is clear
    of the object runs unchanged.

    ## Observation Space
    `Dict` of `Discrete(2)` and float64 `Box`es:

    | Key          | Shape | Min | Max | Meaning                                            | Unit |
    |--------------|-------|-----|-----|----------------------------------------------------|------|
    | `contact`    | ()    | 0   | 1   | `Discrete(2)`: 1 if the force threshold was met    | -    |
    | `point`      | (3,)  | -b  | b   | contact point + noise (`noise_std` per axis); or 0 | m    |
    | `normal`     | (3,)  | -1  | 1   | unit outward surface normal at the contact; or 0   | -    |
    | `force`      | (1,)  | 0   | 1e6 | peak summed contact normal force of the touch      | N    |
    | `prior_pose` | (7,)  | -p  | p   | prior [x, y, z, qw, qx, qy, qz], fixed per episode | m, - |

    Points are in the world frame. b = 0.5 + 50 `noise_std` (exceeded with probability < 1e-500),
    p = 1 + `prior_translation_range` (positions stay inside the 0.5 m workspace).

    ## Info
    `object_pose` (7,) true pose [x, y, z, qw, qx, qy, qz]; `true_point` (3,) noise-free contact
    point on the object surface (m), present only when `contact` is 1 (Gymnasium's convention for
    a value that does not exist: the key is left out; vector envs mask it as `_true_point`);
    `travel` finger position along the ray at the end of the approach, from the ray origin (m;
    negative after a blocked start); `sim_time` simulated duration of the touch, approach +
    retract (s; with a free object + its settling); `touches` steps so far; `object_moved` (2,)
    [m, deg]: translation and rotation of the true pose since reset ([0, 0] for a fixed object).

    ## Rewards
    `-sim_time` of the touch: touches cost time, which is why they should be chosen well (a miss
    through the search region costs more than most contacts; see Description).

    ## Starting State
    `reset(seed=...)` draws, from `self.np_random` only (`envs.tasks.draw_poses`), the true pose
    from the task (`task`, below): its position uniform in +-`truth_position_range` per world
    axis, its orientation uniform on SO(3) (`truth_orientation="uniform"`) or upright with a
    uniform yaw (`"upright"`, the `paper` task, whose truth is always at the origin); then the
    prior = truth composed with an offset: translation uniform in +-`prior_translation_range` per
    world axis, rotation `R_offset @ R_true` with `R_offset` from xyz Euler angles uniform in
    +-`prior_rotation_range_deg`. The reset `info` also holds `task`: what an agent may know of
    the task (`envs.tasks.task_info`: its name, `noise_std`, `tip_radius`, the prior's ranges,
    the truth's region and orientation rule), to build and check agents with.
    The cameras move with the true position (they keep the same view of the object). The `table`
    task adds a table top and draws the truth resting on it in a stable pose (`envs.table`).

    ## Episode End
    `terminated` is always False; the TimeLimit wrapper truncates after 30 touches (registration).

    ## Arguments
    | Argument | Default | Bounds | Meaning |
    |----------|---------|--------|---------|
    | `object` | `"bunny"` | | bundled name, or path to a mesh file / asset dir (`envs.objects`) |
    | `task` | `"standard"` | | `paper`, `standard`, `wide`, `global`, `table` (`envs.tasks`) |
    | `noise_std` | 0.005 | [0, 0.1] | std. dev. of the noise on `point`, per axis (m) |
    | `prior_translation_range` | task's | >= 0, see below | prior offset, +- per axis (m) |
    | `prior_rotation_range_deg` | task's | [0, 180] | prior offset, +- per Euler axis (deg) |
    | `truth_position_range` | task's | >= 0, see below | true position, +- per axis (m) |
    | `truth_orientation` | task's | | `"uniform"` (SO(3)) or `"upright"` (yaw only) |
    | `render_mode` | None | | None or `"rgb_array"` |
    | `width`, `height` | 640, 480 | 1..8192 | frame size (pixels) |
    | `camera` | `"overview"` | | default camera: `overview`, `front`, `side`, `top` |
    | `probe_speed` | 0.25 | [0.002, 0.4]* | finger speed near the object, the contact speed (m/s) |
    | `approach_speed` | 1.0 | [0.002, 1.25]* | finger speed in free space, the retract (m/s) |
    | `force_threshold` | 1.0 | (0, 1.25]* | summed normal force that ends the approach (N) |
    | `travel_limit` | 1.0 | (0, sqrt(3)] | longest travel along the ray (m; workspace diagonal) |
    | `tip_radius` | 0.004 | (0, min(r_obj/2, 0.05)] | radius of the spherical fingertip (m) |
    | `standoff` | 0.02 | >= 0 | search region's margin beyond the ball holding the object (m) |
    | `object_dynamics` | `"fixed"` | | `"free"` (task `table` only): touches may push the object |
    | `object_density` | 1000 | > 0 | the free object's density (kg/m^3; `envs.object_dynamics`) |

    All finite; a value out of bounds raises `ValueError` naming the keyword, before MuJoCo sees it
    (`envs.env_args`; *from the probe's physics, `envs.probe_bounds`, shown for the defaults).
    The search region must fit in the workspace cube: `truth_position_range` +
    `prior_translation_range` (1 + sqrt(3)) + r_obj + `tip_radius` + `standoff` <= 0.5 m (the
    bunny in the `wide` and `global` tasks: 0.077 m for the truth's region). The task's keywords
    given as None (the default) take the task's values (`envs.tasks.TASKS`: `standard` = +-100 mm
    truth region, uniform orientation, +-50 mm / +-30 deg prior).

    Physics: timestep 5 ms, implicitfast integrator, no gravity (with `object_dynamics="free"`:
    gravity, a free joint on the object, its truth moving with it: `envs.object_dynamics`); see
    `envs.probe` for the guarded move, how the contact point is corrected onto the surface and
    how steps are batched (using the true geometry to batch steps where no contact can exist,
    which never changes the trajectory), `envs.scene` for the model.

    ## Rendering
    `render()` returns uint8 (height, width, 3) through an offscreen renderer
    (`envs.offscreen`) created on first use and freed by `close()`, in the GL backend `MUJOCO_GL`
    names then (EGL when unset); no GL library is loaded before that (not at import, `make`,
    `reset` or `step`: `envs._gl`). `set_overlay` adds the paper's Fig. 1
    overlays; `set_frame_callback` streams frames while the probe moves (videos).

    ## Copies
    `copy.deepcopy(env)` and a pickle round trip (of the env or of the `gymnasium.make` wrappers)
    continue the episode bit for bit: truth, prior, `np_random` and the spaces' RNGs, the MuJoCo
    state, the touch count, the search region and the overlay. Not copied: the GL context (the
    copy makes its own at its first `render()`) and the frame callback (None in the copy).

    ## Version History
    * v0: initial version. Revisions within v0 (same id, no change to ordinary touches):
      the true pose is drawn by a named `task` (default `standard`: anywhere in a +-100 mm cube,
      any orientation; the truth upright at the origin is the `paper` task, the only protocol
      before), and the reset info holds `task`.
      an origin inside the object or within `tip_radius` of it is a blocked-start touch, no longer
      a `ValueError` (inside) or a `RuntimeError` (near the surface, the retract never settled).
      `info["true_point"]` is left out without a contact (it was NaN, which Gymnasium's checker
      cannot compare). The action space is float32 (it was float64; SB3 warns about float64),
      float64 actions stay accepted, bit for bit as before. No GL library is loaded before the
      first `render()`. Deepcopy and pickle continue the episode (they used to rebuild a fresh
      env from the constructor arguments). Directions of any finite nonzero magnitude (1e-320
      to 1e308) normalize correctly (|d| >= ~1e155 used to overflow to [0, 0, 0]). Constructor
      arguments are bounded by the geometry and the workspace (Arguments; `noise_std` <= 0.1 m,
      `tip_radius` <= min(r_obj / 2, 0.05 m), the search region inside the workspace, ...), each
      error naming the keyword; the defaults and ordinary touches are unchanged.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        object: str = "bunny",
        noise_std: float = 0.005,
        prior_translation_range: float | None = None,
        prior_rotation_range_deg: float | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
        probe_speed: float = 0.25,
        approach_speed: float = 1.0,
        force_threshold: float = 1.0,
        travel_limit: float = 1.0,
        tip_radius: float = 0.004,
        standoff: float = 0.02,
        task: str = DEFAULT_TASK,
        truth_position_range: float | None = None,
        truth_orientation: str | None = None,
        object_dynamics: str = "fixed",
        object_density: float = DEFAULT_DENSITY,
    ):
        utils.EzPickle.__init__(self, **{k: v for k, v in locals().items() if k != "self"})
        self.task = resolve_task(
            task,
            prior_translation_range=prior_translation_range,
            prior_rotation_range_deg=prior_rotation_range_deg,
            truth_position_range=truth_position_range,
            truth_orientation=truth_orientation,
        )
        check_scalars(
            noise_std=noise_std,
            prior_translation_range=self.task.prior_translation_range,
            prior_rotation_range_deg=self.task.prior_rotation_range_deg,
            tip_radius=tip_radius,
            travel_limit=travel_limit,
            probe_speed=probe_speed,
            approach_speed=approach_speed,
            force_threshold=force_threshold,
            standoff=standoff,
        )
        check_rendering(render_mode, width, height, camera)
        settings = ProbeSettings(probe_speed, approach_speed, force_threshold, standoff)

        self.asset = resolve_object(object)
        self.object_mesh = self.asset.reference_mesh
        self.noise_std = float(noise_std)
        self.prior_translation_range = float(self.task.prior_translation_range)
        self.prior_rotation_range = math.radians(self.task.prior_rotation_range_deg)
        self.stable, table = table_setup(self.task, self.object_mesh)  # the table task only
        check_dynamics(object_dynamics, object_density, self.stable is not None)
        self.task_info = task_info(self.task, self.noise_std, float(tip_radius), table)
        self.render_mode = render_mode
        config = SceneConfig(
            tip_radius=float(tip_radius),
            travel_limit=float(travel_limit),
            max_speed=max(settings.probe_speed, settings.approach_speed),
            width=int(width),
            height=int(height),
            framing="uniform" if self.stable else self.task.truth_orientation,
            table=self.stable is not None,
            free_object=object_dynamics == "free",
            object_density=float(object_density),
        )
        self._build(config, settings)
        self._check_geometry(float(tip_radius), float(standoff))
        self._renderer = SceneRenderer(self.model, int(width), int(height), camera)
        self._camera_pos = self.model.cam_pos.copy()  # (ncam, 3) framed on the world origin
        self._frame_callback: Callable[[np.ndarray], None] | None = None
        self._frame_dt = 1.0 / 30.0

        self.action_space, self.observation_space = env_spaces(
            self.noise_std, 1.0 + self.prior_translation_range
        )
        self._pose = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        self._prior = self._pose.copy()
        self._start_pose = self._pose.copy()  # the true pose after reset (object_moved)
        self._touches = 0

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._pose, self._prior = draw_poses(self.task, self.np_random, self.stable)
        self._place_object()
        # The ball the robot knows holds the object (reference surface and collision hulls):
        # |p_true - p_prior| <= sqrt(3) range (on the table: envs.table.prior_spread).
        reach = self._object_radius + search_spread(self.stable, self.prior_translation_range)
        self.probe.set_search_region(self._prior[:3], reach)
        self._renderer.search_region = (self._prior[:3].copy(), reach)
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        if self._free is not None:  # the drawn stable pose, settled: the episode's truth
            self._free.settle(RESET_STEPS)
            self._pose = self._free.pose()
        self._start_pose = self._pose.copy()
        self._touches = 0
        zeros = np.zeros(3)
        info = self._info(None, 0.0, 0.0)
        info["task"] = copy.deepcopy(self.task_info)  # new nested dicts (the table's) each time
        return self._obs(False, zeros, zeros, 0.0), info

    def _build(self, config: SceneConfig, settings: ProbeSettings) -> None:
        """The compiled scene, its data, the probe and, for a free object, its joint."""
        scene, free_scene = self._scene_roots(config)
        self.model = compile_scene(scene)
        self.data = mujoco.MjData(self.model)
        free = compile_scene(free_scene)  # the probe alone: contact-free steps
        self.probe = Probe(self.model, self.data, settings, free)
        self._object_body = self.probe.physics.object_body
        self._free = None  # touches may push a free object (envs.object_dynamics)
        if config.free_object:
            self._free = FreeObject(self.model, self.data, self._object_body)

    def _scene_roots(self, config: SceneConfig) -> tuple:
        """The MJCF roots of the scene and of the probe-only scene (``envs.scene``); a subclass
        may add to both (the same mocap bodies in each: ``envs.free_space``)."""
        return build_scene(self.asset, config), build_free_scene(config)

    def _check_geometry(self, tip_radius: float, standoff: float) -> None:
        """The bounds from the object's size: ``envs.env_args.check_geometry`` with r_obj, the
        bounding radius of the object (its reference mesh and its collision hulls) about its
        frame origin, its volume centroid (m)."""
        mesh_radius = float(np.linalg.norm(self.object_mesh.vertices, axis=1).max())
        self._object_radius = max(mesh_radius, self.probe.hull_radius)  # r_obj (m)
        position = float(self.task.truth_position_range)
        check_geometry(
            self._object_radius, tip_radius, standoff, self.prior_translation_range, position
        )

    def _place_object(self) -> None:
        """Fix the object at the true pose (a free one: put it there at rest); the cameras keep
        their view of it (they move with its position)."""
        if self._free is not None:
            self._free.set_pose(self._pose[:3], self._pose[3:])
        else:
            self.probe.physics.set_object_pose(self._pose[:3], self._pose[3:])
        self.model.cam_pos[:] = self._camera_pos + self._pose[:3]
        self._renderer.focus = self._pose[:3].copy()

    def step(self, action):
        origin, direction = validate_action(action)
        on_frame = None
        if self._frame_callback is not None:
            callback, renderer, data = self._frame_callback, self._renderer, self.data

            def on_frame() -> None:
                callback(renderer.render(data))

        touch = self.probe.touch(origin, direction, on_frame, self._frame_dt)
        if self._free is not None:  # the object settles where the touch left it: the new truth
            settled = self._free.settle() * float(self.model.opt.timestep)
            touch = dataclasses.replace(touch, sim_time=touch.sim_time + settled)
            self._pose = self._free.pose()
        self._touches += 1
        noise = self.np_random.normal(0.0, self.noise_std, 3)  # drawn every step: one stream
        if touch.contact:
            obs = self._obs(True, touch.point + noise, touch.normal, touch.force)
        else:
            obs = self._obs(False, np.zeros(3), np.zeros(3), touch.force)
        true_point = touch.point.copy() if touch.contact else None
        info = self._info(true_point, touch.travel, touch.sim_time)
        return obs, -touch.sim_time, False, False, info

    def _obs(self, contact: bool, point, normal, force: float) -> dict:
        return {
            "contact": int(contact),
            "point": np.asarray(point, dtype=np.float64),
            "normal": np.asarray(normal, dtype=np.float64),
            "force": np.array([force], dtype=np.float64),
            "prior_pose": self._prior.copy(),
        }

    def _info(self, true_point: np.ndarray | None, travel: float, sim_time: float) -> dict:
        """The step's info; ``true_point`` only with a contact (None: the key is left out)."""
        info = {"object_pose": self._pose.copy()}
        info["object_moved"] = moved(self._start_pose, self._pose) if self._free else np.zeros(2)
        if true_point is not None:
            info["true_point"] = true_point
        info.update(travel=float(travel), sim_time=float(sim_time), touches=self._touches)
        return info

    # ------------------------------------------------------------------- copies
    def __getstate__(self) -> dict:
        """Constructor arguments plus the episode, so that ``copy.deepcopy`` and pickle continue
        it bit for bit (:mod:`envs.env_copies`)."""
        return {"ezpickle": utils.EzPickle.__getstate__(self), "episode": episode_state(self)}

    def __setstate__(self, state: dict) -> None:
        utils.EzPickle.__setstate__(self, state["ezpickle"])  # a fresh env from the arguments
        restore_episode(self, state["episode"])

    def close(self) -> None:
        self._renderer.close()
