"""Bundled object assets of TactilePose (shipped as package data).

Each object lives in ``assets/<name>/`` and is written by ``scripts/build_assets.py``
(logic in :mod:`envs.asset_pipeline`):

- ``meta.json``: scale, frame, extents, diameter, hull count, pipeline parameters and
  the measured hull-to-reference surface distances.
- ``reference.obj``: the watertight reference ("true") surface in the object frame (m).
- ``visual.obj``: decimated mesh for rendering.
- ``collision_NNN.obj``: convex hulls (CoACD parts) that MuJoCo collides.
- ``object.xml``: the object's MJCF model (visual and collision geoms, ``envs.object_mjcf``).

Load them with :func:`envs.objects.resolve_object`.
"""

from __future__ import annotations

import pathlib

#: Directory of this package; bundled objects are its subdirectories holding a ``meta.json``.
ASSETS_DIR: pathlib.Path = pathlib.Path(__file__).resolve().parent

__all__ = ["ASSETS_DIR"]
