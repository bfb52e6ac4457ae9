"""MJCF composition of the TactilePose scene with ``dm_control.mjcf`` from MJCF files.

``models/scene.xml`` (options, lights, skybox, the ``visual`` class) gets, all named:

- ``object/``: the object's model (``object.xml`` of its asset directory, ``envs.object_mjcf``)
  attached to the world; its attachment frame is the object's static body (no joint), holding the
  visual mesh (geom ``object/visual``, class ``visual``: group 2, no contact, drawn red-ish as the
  ground truth in the paper's Fig. 1) and the convex collision hulls (geoms
  ``object/collision_NNN``, class ``collision``: group 3). The env places it at each episode's
  true pose by writing ``model.body_pos`` / ``model.body_quat`` (``envs.physics``).
- ``ghost_estimate`` / ``ghost_initial``: mocap bodies with visual-only copies of the object mesh
  for the overlays (green / blue outlines, drawn from their own depth passes: geom groups 4 and 5,
  which MuJoCo hides by default), each inflated a little along its normals so that the outline of
  a ghost at the true pose lies just outside the red surface (:func:`_add_ghosts`).
- ``probe/``: ``models/probe.xml`` attached on a mocap frame, the base, placed at the ray origin
  with its local +z along the ray (parked 0.22 m above the origin, pointing down, after a reset).
  The finger ``probe/finger`` slides on ``probe/slide`` (axis +z, travel in m), driven by the
  integrated-velocity servo ``probe/drive`` (ctrl = setpoint speed, m/s; activation = setpoint
  travel, m, clamped to [0, travel_limit]). Its only collision geom is the spherical tip
  ``probe/tip``; the capsule shaft ``probe/shaft`` trails along the ray inside the tip's swept
  volume, so it is visual only (it cannot touch first on an approach).
- ``table`` (the ``table`` task only, ``SceneConfig.table``): a static box whose top face is the
  table's plane (``envs.table``), one geom that collides with the tip and is drawn;
- cameras ``overview`` (default), ``front``, ``side``, ``top`` (tilted 15 deg off vertical), all
  aimed at the object and zoomed to the object's size, whatever it is (:func:`camera_poses`);
  the env moves them with the object's true position.

:class:`SceneConfig` sets the timestep (and with it the contacts' ``solref``), the tip radius,
travel, drive and frame size on the parsed files. Gravity is off: the object is fixed and the
probe is driven, so weight plays no role (``object_dynamics="free"``: ``envs.object_dynamics``).
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from envs._mujoco import mjcf, mujoco
from envs.object_dynamics import DEFAULT_DENSITY, add_free_joint, compensate_finger
from envs.object_mjcf import CONDIM, FRICTION, object_mjcf
from envs.table import TABLE_HALF_SIZE, TABLE_HEIGHT, TABLE_RGBA

OBJECT_RGBA = (0.85, 0.32, 0.28, 1.0)  # ground truth: red-ish (paper Fig. 1)
ESTIMATE_RGBA = (0.10, 0.80, 0.20, 1.0)  # estimate ghost: green outline (envs.render)
INITIAL_RGBA = (0.20, 0.35, 0.95, 1.0)  # initial (prior) ghost: blue outline
CAMERAS = ("overview", "front", "side", "top")
#: Offset (m) of each camera from the centre of the object's bounding cylinder.
CAMERA_OFFSETS = {
    "overview": (0.36, -0.36, 0.24),
    "front": (0.0, -0.55, 0.06),
    "side": (0.55, 0.0, 0.06),
    "top": (0.0, -0.15, 0.58),  # tilted: not straight down the parked probe
}
FRAME_FILL = 0.6  # mean fraction of the frame width the object spans (over its yaw)
FRAME_LIMIT = 0.9  # the object stays within this fraction of the frame about its centre
_FRAMING_YAWS = 24
#: Outward offset of each ghost's surface, as a fraction of the object's bounding-box diagonal.
GHOST_OFFSETS = {"estimate": 0.004, "initial": 0.008}
GHOSTS = ("estimate", "initial")
#: Geom group of each ghost: groups MuJoCo hides by default (it shows 0-2), so a ghost is drawn
#: only in its own depth pass, whose silhouette ``envs.render`` outlines.
GHOST_GROUPS = {"estimate": 4, "initial": 5}

_SHAFT_LENGTH = 0.2  # m, visual shaft behind the tip
MODELS_DIR = pathlib.Path(__file__).resolve().parent / "models"
#: Names of the parts the env and the probe use (dm_control prefixes attached models' names).
OBJECT_BODY = "object/"
PROBE_BASE = "probe/"
PROBE_FINGER = "probe/finger"
PROBE_TIP = "probe/tip"
PROBE_SLIDE = "probe/slide"
PROBE_DRIVE = "probe/drive"
TABLE_GEOM = "table"


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Physical parameters of the scene.

    Attributes:
        tip_radius: radius of the spherical fingertip (m).
        travel_limit: longest travel of the finger along the ray (m).
        max_speed: largest setpoint speed the drive accepts (m/s).
        finger_mass: moving mass of the finger (kg).
        drive_stiffness: stiffness ``kp`` of the finger's position servo (N/m), critically
            damped; with the finger mass, omega = sqrt(kp / m) = 100 rad/s, omega * timestep = 0.5
            (explicit stiffness, stable), and the finger lags 2 / omega * speed behind its setpoint.
        timestep: physics timestep (s); contacts get MuJoCo's stiffest stable time constant,
            ``solref[0]`` = 2 timesteps.
        width, height: largest offscreen frame size the model must support (pixels).
        multisamples: offscreen anti-aliasing samples; 0 by default, as with Mesa's CPU renderer
            (llvmpipe) 4 samples cut the frame rate from ~70 to ~30 frames per CPU-second.
        framing: the orientations the cameras frame the object in: ``"upright"`` (any yaw) or
            ``"uniform"`` (any rotation), as the task's ``truth_orientation``.
        table: whether the scene has the ``table`` task's table top (``envs.table``).
        free_object: the object on a free joint, gravity on (``envs.object_dynamics``; needs
            ``table``); else static, no gravity.
        object_density: the free object's density (kg/m^3; ``envs.object_dynamics``).
    """

    tip_radius: float = 0.004
    travel_limit: float = 1.0
    max_speed: float = 1.0
    finger_mass: float = 0.01
    drive_stiffness: float = 100.0
    timestep: float = 0.005
    width: int = 640
    height: int = 480
    multisamples: int = 0
    framing: str = "upright"
    table: bool = False
    free_object: bool = False
    object_density: float = DEFAULT_DENSITY


def _look_at_quat(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a MuJoCo camera at ``position`` (3,) looking at ``target`` (3,),
    world z up (a camera looks along its local -z with local +y up)."""
    back = position - target
    back = back / np.linalg.norm(back)  # camera +z points away from the target
    right = np.cross([0.0, 0.0, 1.0], back)
    if np.linalg.norm(right) < 1e-9:  # looking straight down: pick world x as "right"
        right = np.array([1.0, 0.0, 0.0])
    right = right / np.linalg.norm(right)
    up = np.cross(back, right)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([right, up, back]).ravel())
    return quat


def camera_poses(
    vertices: np.ndarray, aspect: float, framing: str = "upright"
) -> dict[str, tuple[np.ndarray, ...]]:
    """Position (3,), orientation quaternion (4,) and vertical field of view (deg, a float) of
    each camera in :data:`CAMERAS`, in the world frame, for the object at the world origin (the
    env moves the cameras with the object's true position).

    Each camera sits at its offset :data:`CAMERA_OFFSETS` from a target, looks at it and zooms so
    that the object, projected through the pinhole camera in the framing's orientations, spans on
    average :data:`FRAME_FILL` of the frame width, unless that would put part of it outside
    :data:`FRAME_LIMIT` of the frame in some orientation (a tall object, e.g. the bottle, then
    fills the height instead). ``"upright"``: :data:`_FRAMING_YAWS` yaws about world z, the
    target the centre of the object's bounding cylinder (axis world z through the object frame's
    origin); ``"uniform"``: the 24 rotations of the cube's group, each at 4 yaws, the target the
    object frame's origin. Zooming (a narrow ``fovy``) rather than moving closer keeps the
    cameras out of the probe's reach: ray origins lie ~0.2 m out and the shaft trails 0.2 m
    behind them.

    Args:
        vertices: (N, 3) object vertices in the object frame (m); its convex hull is enough.
        aspect: frame width / height.
        framing: ``"upright"`` or ``"uniform"`` (:class:`SceneConfig`).
    """
    v = np.asarray(vertices, dtype=float)
    turned = _framing_rotations(framing) @ v.T  # (orientation, xyz, vertex)
    turned = np.swapaxes(turned, 1, 2)  # (orientation, vertex, xyz)
    target = np.zeros(3)
    if framing == "upright":
        target[2] = 0.5 * (v[:, 2].min() + v[:, 2].max())
    poses = {}
    for name, offset in CAMERA_OFFSETS.items():
        pos = target + np.asarray(offset, dtype=float)
        quat = _look_at_quat(pos, target)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, quat)
        local = (turned - pos) @ mat.reshape(3, 3)  # (yaw, vertex, camera xyz); depth is -z
        tan_x, tan_y = local[..., 0] / -local[..., 2], local[..., 1] / -local[..., 2]
        mean_width = float(np.mean(tan_x.max(axis=1) - tan_x.min(axis=1)))
        tan_half_w = max(mean_width / (2.0 * FRAME_FILL), np.abs(tan_x).max() / FRAME_LIMIT)
        tan_half = max(tan_half_w / aspect, np.abs(tan_y).max() / FRAME_LIMIT)
        poses[name] = (pos, quat, float(np.degrees(2.0 * np.arctan(tan_half))))
    return poses


def _framing_rotations(framing: str) -> np.ndarray:
    """(n, 3, 3) orientations the cameras frame the object in (see :func:`camera_poses`)."""
    yaws = Rotation.from_rotvec(
        np.outer(np.linspace(0.0, 2.0 * np.pi, _FRAMING_YAWS, endpoint=False), [0.0, 0.0, 1.0])
    )
    if framing == "upright":
        return yaws.as_matrix()
    if framing != "uniform":
        raise ValueError(f"framing={framing!r}: expected 'upright' or 'uniform'")
    cube = Rotation.create_group("O")
    return np.concatenate([(yaws[::6] * cube[i]).as_matrix() for i in range(len(cube))])


def _add_cameras(world, vertices: np.ndarray, aspect: float, framing: str) -> None:
    """The cameras of :func:`camera_poses`, each aimed at the object."""
    for name, (pos, quat, fovy) in camera_poses(vertices, aspect, framing).items():
        world.add("camera", name=name, pos=pos, quat=quat, fovy=fovy)


def ghost_mesh(path, offset: float) -> trimesh.Trimesh:
    """The visual mesh at ``path`` with every vertex moved ``offset`` (m) along its normal."""
    mesh = trimesh.load(path, force="mesh", process=True)
    return trimesh.Trimesh(mesh.vertices + offset * mesh.vertex_normals, mesh.faces, process=False)


def _add_ghosts(root, visual, visual_mesh_path) -> None:
    """Mocap bodies ``ghost_<name>`` with copies of the object mesh in the hidden group
    :data:`GHOST_GROUPS` (``envs.render`` outlines their silhouettes).

    Each ghost is the visual mesh inflated along its normals (:data:`GHOST_OFFSETS`, a fraction of
    the object's size): the outline of a ghost at the true pose lies just outside the red
    silhouette, and the estimate's and the prior's outlines are apart too.
    """
    bounds = trimesh.load(visual_mesh_path, force="mesh").bounds
    size = float(np.linalg.norm(bounds[1] - bounds[0]))
    for ghost, rgba in zip(GHOSTS, (ESTIMATE_RGBA, INITIAL_RGBA), strict=True):
        mesh = ghost_mesh(visual_mesh_path, GHOST_OFFSETS[ghost] * size)
        root.asset.add(
            "mesh",
            name=f"ghost_{ghost}_mesh",
            file=mjcf.Asset(mesh.export(file_type="obj").encode(), ".obj"),
        )
        body = root.worldbody.add("body", name=f"ghost_{ghost}", mocap=True)
        body.add(
            "geom",
            name=f"ghost_{ghost}_visual",
            dclass=visual,
            type="mesh",
            mesh=f"ghost_{ghost}_mesh",
            group=GHOST_GROUPS[ghost],
            rgba=rgba,
        )


def _object_model(asset) -> mjcf.RootElement:
    """The object's MJCF model: its ``object.xml``, else the same model written from its mesh
    paths (an asset made by hand or by an older pipeline)."""
    if asset.mjcf_path is not None:
        return mjcf.from_path(str(asset.mjcf_path))
    paths = [pathlib.Path(p).resolve() for p in asset.collision_mesh_paths]
    return mjcf.from_xml_string(object_mjcf(pathlib.Path(asset.visual_mesh_path).resolve(), paths))


def _probe_model(config: SceneConfig) -> mjcf.RootElement:
    """``models/probe.xml`` with the sizes, travel and drive of ``config``."""
    probe = mjcf.from_path(str(MODELS_DIR / "probe.xml"))
    r = config.tip_radius
    probe.find("default", "collision").geom.solref = (2.0 * config.timestep, 1.0)
    probe.find("geom", "base_visual").set_attributes(
        size=(2.5 * r, 0.5 * r), pos=(0.0, 0.0, -_SHAFT_LENGTH - r)
    )
    probe.find("body", "finger").inertial.mass = config.finger_mass
    probe.find("joint", "slide").range = (-0.01, config.travel_limit + 0.01)
    probe.find("geom", "tip").size = (r,)
    probe.find("geom", "tip_visual").size = (r,)
    shaft = probe.find("geom", "shaft")
    shaft.set_attributes(fromto=(0.0, 0.0, -_SHAFT_LENGTH, 0.0, 0.0, -r), size=(0.6 * r,))
    probe.find("actuator", "drive").set_attributes(
        kp=config.drive_stiffness,
        ctrlrange=(-config.max_speed, config.max_speed),
        actrange=(0.0, config.travel_limit),
    )
    return probe


def build_scene(asset, config: SceneConfig) -> mjcf.RootElement:
    """Compose the MJCF model of ``asset`` (an ``envs.objects.ObjectAsset``) with the probe:
    ``models/scene.xml``, the object attached (its frame is the object body ``object/``), the
    ghosts, the cameras, and ``models/probe.xml`` attached on the mocap frame ``probe/``.

    Args:
        asset: the object; uses ``mjcf_path`` (or ``visual_mesh_path`` and
            ``collision_mesh_paths``) and its reference mesh (camera framing).
        config: physical parameters.
    Returns:
        the ``mjcf.RootElement``; compile with :func:`compile_scene`.
    """
    root = _scene_root(config)
    hull = asset.reference_mesh.convex_hull.vertices
    _add_cameras(root.worldbody, hull, config.width / config.height, config.framing)

    obj = _object_model(asset)
    obj.find("default", "collision").geom.solref = (2.0 * config.timestep, 1.0)
    obj.find("geom", "visual").rgba = OBJECT_RGBA
    frame = root.attach(obj)
    if config.free_object:  # touches may push it (envs.object_dynamics)
        mesh, contact = asset.reference_mesh, _contact_attributes(config)
        add_free_joint(root, frame, mesh, config.object_density, contact)
    _add_ghosts(root, root.find("default", "visual"), asset.visual_mesh_path)
    if config.table:
        _add_table(root, config)
    _attach_probe(root, config)
    return root


def _contact_attributes(config: SceneConfig) -> dict:
    """The table's contact parameters: those of the object's hulls (``envs.object_mjcf``)."""
    return {
        "contype": 1,
        "conaffinity": 1,
        "condim": CONDIM,
        "friction": FRICTION,
        "solref": (2.0 * config.timestep, 1.0),
        "density": 0,
    }


def _add_table(root: mjcf.RootElement, config: SceneConfig) -> None:
    """The table top: a static box, its top face the plane z = ``TABLE_HEIGHT``, with the
    contact parameters of the object's hulls (``envs.object_mjcf``)."""
    half = TABLE_HALF_SIZE
    body = root.worldbody.add("body", name="table", pos=(0.0, 0.0, TABLE_HEIGHT - half[2]))
    body.add(
        "geom",
        name=TABLE_GEOM,
        type="box",
        size=half,
        rgba=TABLE_RGBA,
        group=2,
        **_contact_attributes(config),
    )


def build_free_scene(config: SceneConfig) -> mjcf.RootElement:
    """The scene of :func:`build_scene` without the object, the ghosts' meshes and the cameras:
    the probe alone, with the same mocap bodies, for the contact-free steps
    (``envs.free_space``)."""
    root = _scene_root(config)
    for ghost in GHOSTS:
        root.worldbody.add("body", name=f"ghost_{ghost}", mocap=True)
    _attach_probe(root, config)
    return root


def _scene_root(config: SceneConfig) -> mjcf.RootElement:
    """``models/scene.xml`` with the timestep and frame size of ``config``."""
    root = mjcf.from_path(str(MODELS_DIR / "scene.xml"))
    root.option.timestep = config.timestep
    getattr(root.visual, "global").offwidth = max(640, int(config.width))
    getattr(root.visual, "global").offheight = max(480, int(config.height))
    root.visual.quality.offsamples = int(config.multisamples)
    return root


def _attach_probe(root: mjcf.RootElement, config: SceneConfig) -> None:
    """Attach the probe on its mocap frame, parked above the object, pointing down, until the
    first touch places it."""
    probe = _probe_model(config)
    if config.free_object:  # gravity is on: the finger's servo sees no weight
        compensate_finger(probe)
    base = root.attach(probe)
    base.set_attributes(mocap=True, pos=(0.0, 0.0, 0.22), quat=(0, 1, 0, 0))


def compile_scene(root: mjcf.RootElement) -> mujoco.MjModel:
    """Compile the composed scene into a raw ``mujoco.MjModel`` (meshes passed as assets)."""
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
