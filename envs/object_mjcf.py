"""The MJCF model of an object asset (``object.xml`` in its directory, Menagerie style).

The model is one static part: its worldbody holds the visual mesh (geom ``visual``, class
``visual``: group 2, no contact) and the convex collision hulls (geoms ``collision_NNN``, class
``collision``: group 3, the contact parameters of the scene). Mesh files are named relative to
the XML file. Attached to a scene with ``dm_control.mjcf`` (``envs.scene``), the attachment frame
becomes the object's body and every name gets the model's prefix ``object/``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

MJCF_FILE = "object.xml"
MODEL_NAME = "object"
#: Contact parameters of every collision geom (tip and hulls): sliding, torsional, rolling
#: friction; MuJoCo's frictional cone with 3 contact dimensions.
FRICTION = (0.3, 0.005, 0.0001)
CONDIM = 3
#: ``solref`` (time constant s, damping ratio) written into the file: 2 timesteps of the default
#: 5 ms step (``envs.scene`` sets 2 timesteps of the scene's own step).
SOLREF = (0.01, 1.0)
HULL_RGBA = (0.5, 0.5, 0.5, 0.5)


def _numbers(values: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def object_mjcf(
    visual_file: str | os.PathLike, collision_files: Sequence[str | os.PathLike]
) -> str:
    """MJCF text of an object with the mesh files ``visual_file`` and ``collision_files`` (paths
    as written: relative to the XML file's directory, or absolute)."""
    if not collision_files:
        raise ValueError("collision_files=[]: expected at least one convex hull")
    meshes = [f'    <mesh name="visual" file={quoteattr(str(visual_file))}/>']
    geoms = ['    <geom name="visual" class="visual" type="mesh" mesh="visual"/>']
    for i, path in enumerate(collision_files):
        meshes.append(f'    <mesh name="collision_{i:03d}" file={quoteattr(str(path))}/>')
        geoms.append(
            f'    <geom name="collision_{i:03d}" class="collision" type="mesh" '
            f'mesh="collision_{i:03d}"/>'
        )
    return "\n".join(
        [
            f'<mujoco model="{MODEL_NAME}">',
            "  <default>",
            '    <default class="visual">',
            '      <geom contype="0" conaffinity="0" group="2" density="0"/>',
            "    </default>",
            '    <default class="collision">',
            f'      <geom contype="1" conaffinity="1" group="3" condim="{CONDIM}" '
            f'friction="{_numbers(FRICTION)}" solref="{_numbers(SOLREF)}" density="0" '
            f'rgba="{_numbers(HULL_RGBA)}"/>',
            "    </default>",
            "  </default>",
            "  <asset>",
            *meshes,
            "  </asset>",
            "  <worldbody>",
            *geoms,
            "  </worldbody>",
            "</mujoco>",
            "",
        ]
    )
