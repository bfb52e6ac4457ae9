"""Asset pipeline (envs.asset_pipeline) and object resolution (envs.objects).

The pipeline runs on a small torus (genus 1: no single convex hull fits it) three times: the
module's build (``torus_dir``), the cache build (compared with it byte for byte: deterministic)
and the CLI's; the 25-second bunny decomposition is not run here, the committed bunny assets are
loaded instead.
"""

from __future__ import annotations

import filecmp
import importlib.util
import json
import pathlib

import mujoco
import numpy as np
import pytest
import trimesh

from assets import ASSETS_DIR
from envs.asset_pipeline import (
    BUNNY_SIZE,
    build_object_assets,
    load_mesh,
    normalize,
    repair_watertight,
)
from envs.objects import ObjectAsset, bundled_objects, load_asset_dir, resolve_object

pytestmark = pytest.mark.slow


def _torus() -> trimesh.Trimesh:
    """Watertight torus, 0.13 m across, 576 faces (non-convex: a hole through the middle)."""
    return trimesh.creation.torus(0.05, 0.015, major_sections=24, minor_sections=12)


@pytest.fixture(scope="module")
def torus_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("src") / "torus.stl"
    _torus().export(path)
    return path


@pytest.fixture(scope="module")
def torus_dir(torus_file, tmp_path_factory):
    return build_object_assets(torus_file, "torus", tmp_path_factory.mktemp("out"), seed=0)


def _compile_in_mujoco(asset: ObjectAsset) -> mujoco.MjModel:
    """Compile a static body made of the asset's meshes (as the env does) and step once."""
    meshes = [asset.visual_mesh_path, *asset.collision_mesh_paths]
    xml_assets = "".join(f'<mesh name="m{i}" file="{p}"/>' for i, p in enumerate(meshes))
    geoms = "".join(f'<geom type="mesh" mesh="m{i}"/>' for i in range(len(meshes)))
    model = mujoco.MjModel.from_xml_string(
        f"<mujoco><asset>{xml_assets}</asset><worldbody><body>{geoms}</body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    return model


def test_pipeline_writes_convex_hulls_and_watertight_reference(torus_dir):
    asset = load_asset_dir(torus_dir)
    meta = json.loads((torus_dir / "meta.json").read_text())
    assert asset.meta == meta
    assert asset.visual_mesh_path.is_file()
    assert len(asset.collision_mesh_paths) == meta["hull_count"] >= 3
    assert asset.reference_mesh.is_watertight and asset.reference_mesh.volume > 0
    for path in asset.collision_mesh_paths:
        hull = trimesh.load(path, force="mesh")
        assert hull.is_convex and hull.volume > 0, path
    # object frame: centroid at the origin, the torus' own scale (m) kept
    np.testing.assert_allclose(asset.reference_mesh.center_mass, 0.0, atol=1e-5)
    np.testing.assert_allclose(asset.reference_mesh.extents, _torus().extents, rtol=1e-3)
    assert meta["diameter"] == pytest.approx(0.13, rel=1e-2)
    ring = {"kind": "continuous", "axis": [0.0, 0.0, 1.0], "flip": True}  # 24 facets: close enough
    assert meta["symmetry"] == ring | {"source": "detected", "tol": 0.005}
    assert asset.symmetry == meta["symmetry"]
    model = _compile_in_mujoco(asset)
    assert model.nmesh == 1 + meta["hull_count"]


def test_hull_union_approximates_reference(torus_dir):
    asset = load_asset_dir(torus_dir)
    ref = asset.reference_mesh
    hulls = [trimesh.load(p, force="mesh") for p in asset.collision_mesh_paths]
    tol = 0.03 * asset.diameter  # m
    rng = np.random.default_rng(1)
    # no hull reaches far outside the surface (a single hull would fill the hole: 20+ mm)
    for hull in hulls:
        points = trimesh.sample.sample_surface(hull, 300, seed=rng)[0]
        assert ref.nearest.signed_distance(points).min() > -tol  # > 0 inside
    # every part of the surface is covered by some hull
    points = trimesh.sample.sample_surface(ref, 1000, seed=rng)[0]
    depth = np.max([h.nearest.signed_distance(points) for h in hulls], axis=0)
    assert depth.min() > -tol
    stats = asset.meta["surface_distance"]
    assert stats["contact_to_reference"]["p90"] < tol
    assert stats["miss_fraction"] < 0.01


def test_resolve_builds_once_into_cache_and_deterministically(
    torus_file, torus_dir, tmp_path, monkeypatch
):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = resolve_object(torus_file)  # builds: the pipeline's second run on the torus
    assert first.directory.is_relative_to(tmp_path)
    assert first.meta == json.loads((torus_dir / "meta.json").read_text())
    files = sorted(p.name for p in torus_dir.iterdir())  # deterministic: the same bytes
    assert files == sorted(p.name for p in first.directory.iterdir())
    match, mismatch, errors = filecmp.cmpfiles(torus_dir, first.directory, files, shallow=False)
    assert mismatch == [] and errors == [] and len(match) == len(files)
    stamp = (first.directory / "meta.json").stat().st_mtime_ns
    second = resolve_object(str(torus_file))
    assert second.directory == first.directory
    assert (second.directory / "meta.json").stat().st_mtime_ns == stamp
    assert resolve_object(first.directory).meta == first.meta  # an asset directory path


def test_bundled_bunny_is_upright_and_decomposed():
    assert "bunny" in bundled_objects()
    bunny = resolve_object("bunny")
    assert bunny.directory == (ASSETS_DIR / "bunny").resolve()
    ref = bunny.reference_mesh
    assert ref.is_watertight
    assert ref.extents.max() == pytest.approx(BUNNY_SIZE, abs=1e-4)
    # +z up: the scan stands 0.154 m tall, 0.156 m long (x), 0.121 m deep (y)
    np.testing.assert_allclose(ref.extents, [0.156, 0.121, 0.154], atol=2e-3)
    np.testing.assert_allclose(ref.center_mass, 0.0, atol=1e-4)
    assert bunny.meta["hull_count"] == len(bunny.collision_mesh_paths) > 10
    assert bunny.meta["surface_distance"]["contact_to_reference"]["p90"] < 0.002
    visual = trimesh.load(bunny.visual_mesh_path, force="mesh")
    assert 1000 < len(visual.faces) < len(ref.faces)
    _compile_in_mujoco(bunny)


def test_missing_path_raises_naming_it(tmp_path):
    missing = tmp_path / "nope.obj"
    with pytest.raises(ValueError, match="nope.obj"):
        resolve_object(missing)
    with pytest.raises(ValueError, match="no_such_object"):
        resolve_object("no_such_object")


@pytest.mark.parametrize(
    ("filename", "content"),
    [
        ("broken.stl", b"\x00\x01 not an stl" * 7),
        ("broken.ply", b"ply\nformat nonsense\n"),
        ("empty.obj", b""),
        ("points_only.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        ("mesh.txt", b"v 0 0 0\n"),
    ],
)
def test_broken_or_empty_mesh_raises_naming_it(tmp_path, monkeypatch, filename, content):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    path = tmp_path / filename
    path.write_bytes(content)
    with pytest.raises(ValueError, match=filename):
        resolve_object(path)
    with pytest.raises(ValueError, match=filename):
        build_object_assets(path, "x", tmp_path / "out")
    assert not (tmp_path / "out" / "x").exists()


def test_asset_dir_without_meta_raises(tmp_path):
    (tmp_path / "half_built").mkdir()
    with pytest.raises(ValueError, match="half_built"):
        resolve_object(tmp_path / "half_built")


def test_mesh_outside_workspace_raises(tmp_path):
    path = tmp_path / "torus_mm.obj"
    _torus().apply_scale(1000.0).export(path)  # millimetres: 130 m across
    with pytest.raises(ValueError, match="torus_mm.obj.*workspace"):
        build_object_assets(path, "torus_mm", tmp_path / "out")


def test_normalize_rescales_and_centers():
    box = trimesh.creation.box(extents=[2.0, 1.0, 0.5])
    box.apply_translation([3.0, -1.0, 7.0])
    out, scale = normalize(box, 0.2)
    assert scale == pytest.approx(0.1)
    np.testing.assert_allclose(out.extents, [0.2, 0.1, 0.05], atol=1e-6)
    np.testing.assert_allclose(out.center_mass, 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="target_size"):
        normalize(box, -1.0)


def test_repair_closes_an_open_mesh(tmp_path):
    torus = _torus()
    opened = trimesh.Trimesh(torus.vertices, torus.faces[3:])  # three triangles removed
    assert not opened.is_watertight
    repaired = repair_watertight(opened)
    assert repaired.is_watertight
    assert repaired.volume == pytest.approx(torus.volume, rel=0.02)
    path = tmp_path / "open.obj"
    opened.export(path)
    assert not load_mesh(path).is_watertight  # load_mesh itself does not repair


def _cli():
    spec = importlib.util.spec_from_file_location(
        "build_assets", pathlib.Path(__file__).parents[1] / "scripts" / "build_assets.py"
    )
    cli = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cli)
    return cli


def test_cli_reports_a_bad_mesh_by_path(tmp_path, capsys):
    cli = _cli()
    with pytest.raises(SystemExit) as exit_info:
        cli.main([str(tmp_path / "missing.ply"), "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "missing.ply" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_bad_symmetry_is_refused_before_building(torus_file, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        _cli().main([str(torus_file), "--out", str(tmp_path), "--symmetry", "continuous:q"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "continuous:q" in err[-1] and "expected none, auto" in err[-1]
    assert not any(tmp_path.iterdir())
    with pytest.raises(ValueError, match="kind='round'"):
        build_object_assets(torus_file, "torus", tmp_path, symmetry={"kind": "round"})
    assert not any(tmp_path.iterdir())


def test_cli_writes_into_the_user_cache_by_default(torus_file, tmp_path, monkeypatch, capsys):
    """Without --out the assets go to $XDG_CACHE_HOME/tactilepose/objects/<name>, not assets/."""
    cli = _cli()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    bundled = sorted(p.name for p in ASSETS_DIR.iterdir())
    cli.main([str(torus_file), "--name", "ring", "--seed", "0", "--symmetry", "none"])
    out = tmp_path / "cache" / "tactilepose" / "objects" / "ring"
    assert (out / "meta.json").is_file()
    declared = {"kind": "none", "source": "declared"}  # not the detected continuous one
    assert json.loads((out / "meta.json").read_text())["symmetry"] == declared
    assert sorted(p.name for p in ASSETS_DIR.iterdir()) == bundled  # source tree untouched
    printed = capsys.readouterr().out
    assert f"object={str(out)!r}" in printed
    assert "symmetry none (declared)" in printed  # how to use it: the printed asset directory
    assert resolve_object(out).name == "ring"
