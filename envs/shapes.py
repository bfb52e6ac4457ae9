"""Generated test objects of different character (built into ``assets/<name>/``).

Each function is pure (no randomness, no files) and returns a watertight, outward-facing
``trimesh.Trimesh`` in metres, +z up, with its volume centroid at the origin (the object
frame of :mod:`envs.asset_pipeline`). ``scripts/make_shapes.py`` builds the bundled assets:

- :func:`bottle`: a solid of revolution about z (body, shoulder, neck): rotational symmetry.
- :func:`block`: a rectangular block with a step cut along one end of its top: box-like,
  flat faces, no rotational symmetry.
- :func:`bracket`: a small L-bracket (6 cm longest side, 12-14 mm thick legs): small, no
  rotational symmetry.
"""

from __future__ import annotations

import numpy as np
import trimesh

#: Generated objects by asset name.
SHAPE_NAMES = ("bottle", "block", "bracket")


def bottle(sections: int = 64) -> trimesh.Trimesh:
    """Bottle-shaped solid of revolution about z: 0.180 m tall, 0.070 m diameter.

    Profile (radius r over height z from the base): a 4 mm rounded bottom edge, a cylindrical
    body r = 35 mm up to z = 105 mm, a cosine shoulder (tangent to body and neck) up to
    z = 145 mm, a neck r = 13.5 mm (27 mm diameter) up to the top at z = 180 mm with a 3 mm
    rounded rim. ``sections`` facets around z (64: at most 0.04 mm from the true circle).
    Extents 0.070 x 0.070 x 0.180 m (within the facets' 0.04 mm).
    """
    radius, neck, height = 0.035, 0.0135, 0.180
    body_top, shoulder_top, base_fillet, rim_fillet = 0.105, 0.145, 0.004, 0.003
    quarter = np.linspace(0.0, np.pi / 2.0, 7)
    base = np.c_[
        radius - base_fillet + base_fillet * np.sin(quarter),
        base_fillet - base_fillet * np.cos(quarter),
    ]  # (r, z) from the flat bottom round to the body's side
    t = np.linspace(0.0, 1.0, 17)
    shoulder = np.c_[
        neck + (radius - neck) * (1.0 + np.cos(np.pi * t)) / 2.0,
        body_top + (shoulder_top - body_top) * t,
    ]
    rim = np.c_[
        neck - rim_fillet + rim_fillet * np.cos(quarter),
        height - rim_fillet + rim_fillet * np.sin(quarter),
    ]
    profile = np.vstack([[0.0, 0.0], base, shoulder, rim, [0.0, height]])
    mesh = trimesh.creation.revolve(profile, sections=sections)
    if mesh.volume < 0.0:
        mesh.invert()
    return _centred(mesh)


def block() -> trimesh.Trimesh:
    """Rectangular block 0.140 (x) x 0.090 (y) x 0.060 (z) m with a step cut out of one end.

    The step removes 35 mm (x) x 25 mm (z) from the top of the +x end, across the full
    0.090 m width: the profile in the x-z plane is an L, so no rotation maps the block onto
    itself (only the mirror y -> -y does) and a touched pose is identifiable.
    """
    length, width, height, step_x, step_z = 0.140, 0.090, 0.060, 0.035, 0.025
    outline = [
        (0.0, 0.0),
        (length, 0.0),
        (length, height - step_z),
        (length - step_x, height - step_z),
        (length - step_x, height),
        (0.0, height),
    ]
    return _centred(_prism_xz(outline, width))


def bracket() -> trimesh.Trimesh:
    """Small L-bracket: 0.060 (x) x 0.030 (y) x 0.040 (z) m, legs 12 mm and 14 mm thick.

    A 60 mm long horizontal leg, 12 mm thick, and a 40 mm tall upright leg, 14 mm thick, at
    its -x end, both 30 mm wide (y). The thinnest wall (12 mm) is well above the probe tip's
    4 mm radius; unequal legs leave no rotation mapping it onto itself.
    """
    length, width, height, base_t, upright_t = 0.060, 0.030, 0.040, 0.012, 0.014
    outline = [
        (0.0, 0.0),
        (length, 0.0),
        (length, base_t),
        (upright_t, base_t),
        (upright_t, height),
        (0.0, height),
    ]
    return _centred(_prism_xz(outline, width))


def _prism_xz(outline: list[tuple[float, float]], width: float) -> trimesh.Trimesh:
    """Watertight prism: a simple counter-clockwise polygon (x, z) extruded over y in
    [-width / 2, width / 2]."""
    points = np.asarray(outline, dtype=np.float64)
    prism = trimesh.creation.extrude_triangulation(points, _ear_clip(points), width)
    # 2D (u, v) extruded along w -> x = u, y = -w, z = v (a rotation about x by +90 deg)
    prism.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2.0, [1, 0, 0]))
    prism.apply_translation([0.0, width / 2.0, 0.0])
    if prism.volume < 0.0:
        prism.invert()
    return prism


def _ear_clip(points: np.ndarray) -> np.ndarray:
    """Triangles (m, 3) of a simple counter-clockwise polygon (n, 2) by ear clipping."""

    def cross(o, a, b) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    remaining, triangles = list(range(len(points))), []
    while len(remaining) > 3:
        for k, i in enumerate(remaining):
            prev, nxt = remaining[k - 1], remaining[(k + 1) % len(remaining)]
            a, b, c = points[prev], points[i], points[nxt]
            if cross(a, b, c) <= 0.0:  # reflex or collinear corner: not an ear
                continue
            others = [j for j in remaining if j not in (prev, i, nxt)]
            if any(
                cross(a, b, points[j]) >= 0.0
                and cross(b, c, points[j]) >= 0.0
                and cross(c, a, points[j]) >= 0.0
                for j in others
            ):
                continue  # another vertex lies in the triangle
            triangles.append((prev, i, nxt))
            remaining.pop(k)
            break
        else:
            raise ValueError("polygon is not simple and counter-clockwise")
    triangles.append(tuple(remaining))
    return np.asarray(triangles, dtype=np.int64)


def _centred(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """``mesh`` translated so its volume centroid is the origin (checked watertight)."""
    mesh = trimesh.Trimesh(mesh.vertices - mesh.center_mass, mesh.faces, process=True)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0.0):
        raise RuntimeError("generated mesh is not a closed, outward-facing surface")
    return mesh
