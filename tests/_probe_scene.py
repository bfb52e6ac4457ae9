"""The probe tests' scene: a cube asset with exact geometry and a probe over it."""

from __future__ import annotations

import pathlib

import mujoco
import numpy as np
import trimesh

from envs.objects import ObjectAsset
from envs.probe import Probe, ProbeSettings
from envs.scene import SceneConfig, build_free_scene, build_scene, compile_scene


def cube_asset(directory: pathlib.Path, half: float) -> ObjectAsset:
    """A cube of half side ``half`` (m) as an ObjectAsset in ``directory``: the reference,
    visual and single collision hull."""
    mesh = trimesh.creation.box(extents=(2 * half,) * 3)
    mesh.export(directory / "cube.obj")
    return ObjectAsset(
        name="cube",
        directory=directory,
        reference_mesh=mesh,
        visual_mesh_path=directory / "cube.obj",
        collision_mesh_paths=(directory / "cube.obj",),
        meta={"diameter": float(np.linalg.norm(mesh.extents))},
    )


def make_probe(asset, settings=None, center=(0.0, 0.0, 0.0), slack=0.0, **config):
    """(probe, model, data, config) for ``asset`` fixed at the world origin; the search region is
    its bounding sphere grown by ``slack`` (m) about ``center`` (what a prior would give)."""
    settings = ProbeSettings() if settings is None else settings
    cfg = SceneConfig(**config)
    model = compile_scene(build_scene(asset, cfg))
    data = mujoco.MjData(model)
    probe = Probe(model, data, settings, compile_scene(build_free_scene(cfg)))
    radius = np.linalg.norm(asset.reference_mesh.vertices, axis=1).max()
    probe.set_search_region(np.asarray(center, float), float(radius + slack))
    return probe, model, data, cfg
