"""Object symmetries (envs.symmetry): detection on generated shapes, scans and the bundled
objects, the dict's validation, the command-line form and the metric's arguments."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest
import trimesh

from assets import ASSETS_DIR
from envs import rotation_group as rg
from envs.objects import load_asset_dir, resolve_object
from envs.symmetry import (
    check_symmetry,
    describe_symmetry,
    detect_symmetry,
    symmetry_args,
    symmetry_from_arg,
)
from tiqf.metrics import rotation_error_deg, rotation_error_sym_deg


def _centred(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = mesh.copy()
    mesh.apply_translation(-mesh.center_mass)
    return mesh


def _turn(axis, deg) -> np.ndarray:
    return rg.matrices(rg.about_axis(axis, np.deg2rad(deg)))[0]


def _assert_group_maps_surface_onto_itself(mesh, sym, rtol=1e-6):
    points = trimesh.sample.sample_surface(mesh, 300, seed=np.random.default_rng(5))[0]
    for R in symmetry_args(sym)["rotations"]:
        _, dist, _ = trimesh.proximity.closest_point(mesh, points @ R.T)
        assert dist.max() < rtol * mesh.scale


def test_box_with_distinct_sides_has_the_three_half_turns():
    """The proper rotations of a box: identity + half-turns about x, y, z (order 4; with the
    mirrors it would be 8, but a pose is a proper rotation)."""
    box = trimesh.creation.box([0.10, 0.07, 0.04])
    sym = detect_symmetry(box)
    assert sym["kind"] == "discrete" and sym["source"] == "detected"
    expected = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    np.testing.assert_allclose(sorted(sym["rotations"], reverse=True), expected, atol=1e-6)
    _assert_group_maps_surface_onto_itself(box, sym)


@pytest.mark.slow
@pytest.mark.parametrize("tilted", [False, True])
def test_cube_has_the_24_rotations_also_when_tilted(tilted):
    """A cube's principal axes are arbitrary (equal moments): detection also tries its facets."""
    tilt = trimesh.transformations.random_rotation_matrix(np.random.default_rng(1).random(3))
    cube = trimesh.creation.box([0.08] * 3, transform=tilt if tilted else None)
    sym = detect_symmetry(cube)
    assert sym["kind"] == "discrete" and len(sym["rotations"]) == 23
    _assert_group_maps_surface_onto_itself(cube, sym)


@pytest.mark.slow
def test_near_cube_and_square_prism_keep_only_their_own_turns():
    """5 % taller than wide: the square prism's 8 rotations, not the cube's 24."""
    prism = trimesh.creation.box([0.08, 0.08, 0.084])
    sym = detect_symmetry(prism)
    assert sym["kind"] == "discrete" and len(sym["rotations"]) == 7
    _assert_group_maps_surface_onto_itself(prism, sym)


def _tetrahedron() -> trimesh.Trimesh:
    corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) * 0.03
    return trimesh.Trimesh(corners, [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])


@pytest.mark.parametrize(
    ("name", "mesh", "order"),
    [
        ("hexagonal prism", trimesh.creation.cylinder(0.04, 0.03, sections=6), 12),
        pytest.param(
            "heptagonal prism",
            trimesh.creation.cylinder(0.04, 0.03, sections=7),
            14,
            marks=pytest.mark.slow,
        ),
        ("tetrahedron", _tetrahedron(), 12),
    ],
)
@pytest.mark.slow
def test_prisms_and_tetrahedron_have_their_dihedral_and_tetrahedral_groups(name, mesh, order):
    """n-fold turns about the axis, half-turns ⊥ it (found from vertices and facets: the
    principal axes in the plane are arbitrary), and the tetrahedron's 3-fold axes."""
    sym = detect_symmetry(_centred(mesh))
    assert sym["kind"] == "discrete" and len(sym["rotations"]) + 1 == order, name
    _assert_group_maps_surface_onto_itself(_centred(mesh), sym)


@pytest.mark.parametrize(
    ("name", "mesh", "flip"),
    [
        ("cylinder", trimesh.creation.cylinder(0.03, 0.1, sections=48), True),
        ("cone", _centred(trimesh.creation.cone(0.04, 0.1, sections=48)), False),
        ("capsule", trimesh.creation.capsule(0.08, 0.03, count=[24, 24]), True),
    ],
)
@pytest.mark.slow
def test_solids_of_revolution_are_continuous_about_z(name, mesh, flip):
    sym = detect_symmetry(mesh)
    assert sym == {
        "kind": "continuous",
        "axis": [0.0, 0.0, 1.0],
        "flip": flip,
        "source": "detected",
        "tol": 0.005,
    }, name


@pytest.mark.slow
def test_random_convex_blob_has_none_and_detection_is_deterministic():
    rng = np.random.default_rng(3)
    blob = _centred(trimesh.convex.convex_hull(rng.normal(size=(40, 3)) * 0.03))
    assert detect_symmetry(blob) == {"kind": "none", "source": "detected", "tol": 0.005}
    box = trimesh.creation.box([0.10, 0.07, 0.04])
    assert detect_symmetry(box) == detect_symmetry(box.copy())


def _scanned(mesh: trimesh.Trimesh, noise: float, faces: int) -> trimesh.Trimesh:
    """A scan-like copy: subdivided, vertices jittered by ``noise`` x the diagonal (Gaussian,
    seed 0), decimated to about ``faces`` faces."""
    fine = mesh.subdivide_to_size(mesh.scale / 60)
    jitter = np.random.default_rng(0).normal(scale=noise * mesh.scale, size=fine.vertices.shape)
    fine = trimesh.Trimesh(fine.vertices + jitter, fine.faces, process=True)
    out = fine.simplify_quadric_decimation(face_count=faces, aggression=3)
    out = trimesh.Trimesh(out.vertices, out.faces, process=True)
    assert out.is_watertight
    return _centred(out)


@pytest.mark.slow
def test_scanned_symmetric_shapes_pass_and_the_bunny_does_not():
    """Jitter of 0.2 % of the size and decimation leave the symmetry (distances ~0.1 % mean)."""
    cylinder = _scanned(trimesh.creation.cylinder(0.03, 0.1, sections=128), 0.002, 2000)
    sym = detect_symmetry(cylinder)
    assert sym["kind"] == "continuous" and sym["flip"]
    np.testing.assert_allclose(sym["axis"], [0.0, 0.0, 1.0], atol=1e-2)
    box = _scanned(trimesh.creation.box([0.10, 0.07, 0.04]), 0.002, 2000)
    assert len(detect_symmetry(box)["rotations"]) == 3
    bunny = _scanned(resolve_object("bunny").reference_mesh, 0.002, 3000)
    assert detect_symmetry(bunny)["kind"] == "none"


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("bunny", {"kind": "none"}),
        ("block", {"kind": "none"}),  # the step leaves only a mirror
        ("bracket", {"kind": "none"}),  # unequal legs
        ("bottle", {"kind": "continuous", "axis": [0.0, 0.0, 1.0], "flip": False}),
    ],
)
@pytest.mark.slow
def test_bundled_objects_declare_what_detection_finds(name, expected):
    asset = resolve_object(name)
    assert asset.meta["symmetry"] == expected | {"source": "detected", "tol": 0.005}
    assert asset.symmetry == asset.meta["symmetry"]
    assert detect_symmetry(asset.reference_mesh) == asset.meta["symmetry"]


def test_old_meta_without_symmetry_is_detected_and_bad_symmetry_is_refused(tmp_path):
    directory = shutil.copytree(ASSETS_DIR / "block", tmp_path / "block")
    meta = json.loads((directory / "meta.json").read_text())
    del meta["symmetry"]
    (directory / "meta.json").write_text(json.dumps(meta))
    asset = load_asset_dir(directory)
    assert asset.symmetry == {"kind": "none", "source": "detected", "tol": 0.005}
    asset.symmetry["kind"] = "changed"  # a copy each time
    assert asset.symmetry["kind"] == "none"
    meta["symmetry"] = {"kind": "continuous", "axis": [0, 0, 0]}
    (directory / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"block.*meta\.json.*axis"):
        load_asset_dir(directory)


def test_check_symmetry_normalises():
    sym = check_symmetry({"kind": "continuous", "axis": [0, 0, 2]})
    assert sym == {"kind": "continuous", "axis": [0.0, 0.0, 1.0], "flip": False}
    half_z = [0.0, 0.0, 0.0, -2.0]  # -q of a half-turn about z, not unit
    sym = check_symmetry({"kind": "discrete", "rotations": [half_z], "source": "declared"})
    assert sym == {"kind": "discrete", "rotations": [[0.0, 0.0, 0.0, 1.0]], "source": "declared"}
    assert check_symmetry({"kind": "none", "tol": 0.01}) == {"kind": "none", "tol": 0.01}


@pytest.mark.parametrize(
    ("sym", "text"),
    [
        ("none", "expected a dict"),
        ({"kind": "sphere"}, "kind='sphere'"),
        ({"kind": "none", "axis": [0, 0, 1]}, "['axis']"),
        ({"kind": "continuous"}, "axis=None"),
        ({"kind": "continuous", "axis": [0, 0, 0]}, "nonzero"),
        ({"kind": "continuous", "axis": [0, np.nan, 1]}, "finite"),
        ({"kind": "continuous", "axis": [0, 1]}, "shape (3)"),
        ({"kind": "continuous", "axis": "z"}, "axis='z'"),
        ({"kind": "continuous", "axis": [0, 0, 1], "flip": 1}, "flip=1"),
        ({"kind": "discrete", "rotations": []}, "rotations=[]"),
        ({"kind": "discrete", "rotations": [[1, 0, 0]]}, "shape (N, 4)"),
        ({"kind": "discrete", "rotations": [[0, 0, 0, 0]]}, "zero quaternion"),
        ({"kind": "discrete", "rotations": [[-1, 0, 0, 0]]}, "identity"),
        ({"kind": "discrete", "rotations": [[0, 0, 0, 1], [0, 0, 0, -1]]}, "repeats"),
        ({"kind": "discrete", "rotations": [[0.7071068, 0, 0, 0.7071068]]}, "not closed"),
        ({"kind": "none", "source": "guessed"}, "source='guessed'"),
        ({"kind": "none", "tol": 0.0}, "tol=0.0"),
        ({"kind": "none", "tol": True}, "tol=True"),
    ],
)
def test_check_symmetry_names_the_bad_field(sym, text):
    with pytest.raises(ValueError, match=re.escape(text)):
        check_symmetry(sym)


def test_symmetry_from_arg_forms():
    assert symmetry_from_arg("auto") is None
    assert symmetry_from_arg(" None ") == {"kind": "none", "source": "declared"}
    assert symmetry_from_arg("continuous:z+flip") == {
        "kind": "continuous",
        "axis": [0.0, 0.0, 1.0],
        "flip": True,
        "source": "declared",
    }
    assert symmetry_from_arg("continuous:-x")["axis"] == [-1.0, 0.0, 0.0]
    np.testing.assert_allclose(symmetry_from_arg("continuous:1,1,0")["axis"], [0.5**0.5] * 2 + [0])
    box = symmetry_from_arg("discrete:x@180;y@180")
    assert box["source"] == "declared"
    detected = detect_symmetry(trimesh.creation.box([0.3, 0.2, 0.1]))
    np.testing.assert_allclose(box["rotations"], detected["rotations"], atol=1e-6)
    square = symmetry_from_arg("discrete:z@90")
    assert len(square["rotations"]) == 3 and describe_symmetry(square) == "discrete, order 4"
    same = symmetry_from_arg("discrete:0.7071068,0,0,0.7071068")
    np.testing.assert_allclose(same["rotations"], square["rotations"], atol=1e-6)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("cylinder", "unknown form"),
        ("continuous:", "unknown form"),
        ("continuous:w", "axis 'w'"),
        ("continuous:z+flop", "'+flop'"),
        ("continuous:0,0,0", "nonzero"),
        ("discrete:z@1", "more than 120"),
        ("discrete:z@360", "identity"),
        ("discrete:z@ninety", "angle 'ninety'"),
        ("discrete:1,2", "quaternion '1,2'"),
    ],
)
def test_symmetry_from_arg_refuses_bad_text(text, fragment):
    with pytest.raises(ValueError, match=re.escape(fragment)):
        symmetry_from_arg(text)


@pytest.mark.slow
def test_symmetry_args_feed_the_metric():
    assert symmetry_args({"kind": "none"}) == {}
    args = symmetry_args({"kind": "continuous", "axis": [0, 0, 3], "flip": True})
    np.testing.assert_array_equal(args["axis"], [0.0, 0.0, 1.0])
    assert args["flip"] is True
    cube = detect_symmetry(trimesh.creation.box([0.08] * 3))
    rotations = symmetry_args(cube)["rotations"]
    assert rotations.shape == (23, 3, 3)
    T_gt = np.eye(4)
    T_gt[:3, :3] = _turn([1.0, 2.0, 3.0], 40.0)
    for g in rotations:  # every pose the cube's group makes of the truth is the truth
        T_est = T_gt.copy()
        T_est[:3, :3] = T_gt[:3, :3] @ g.T
        assert rotation_error_deg(T_gt, T_est) > 89.0
        assert rotation_error_sym_deg(T_gt, T_est, **symmetry_args(cube)) < 1e-5
