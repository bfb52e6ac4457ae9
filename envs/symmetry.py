"""Object symmetries: the rotations (object frame, about its origin) that map an object's
reference surface onto itself; how ``meta.json`` declares them and how the pipeline detects them.

A symmetry is a JSON-able dict, one of

- ``{"kind": "none"}``;
- ``{"kind": "continuous", "axis": [x, y, z], "flip": bool}``: invariant under every rotation
  about the unit ``axis`` through the origin; ``flip``: also under a 180° turn about an axis
  perpendicular to it (a plain cylinder; a bottle or a cone has no flip);
- ``{"kind": "discrete", "rotations": [[w, x, y, z], ...]}``: the non-identity elements of a
  finite rotation group (unit quaternions, Hamilton convention as MuJoCo, object frame).

plus optionally ``"source"`` (``"detected"`` or ``"declared"``) and ``"tol"`` (the detection
tolerance used). A pose is a proper rotation: mirror symmetries (the block's y -> -y) do not
count. A sphere (continuous about every axis) is reported as continuous about one axis + flip.

Detection (:func:`detect_symmetry`) compares the surface S with itself turned by candidate
rotations R about the origin (the object frame's origin is the volume centroid): with surface
samples q_i, the distances d(R q_i, S) and d(Rᵀ q_i, S) = d(q_i, R S) (both directions, exact
closest points on the triangles), relative to the object's diameter D; R is a symmetry when
their mean is <= ``tol`` and their 99th percentile <= ``MAX_FACTOR * tol`` (a percentile, not
the max: decimation chips a scan's sharp edges; a flat or a key on 1 % of the surface counts).
"""

from __future__ import annotations

import numbers

import numpy as np
import trimesh

from envs import rotation_group as rg
from envs.asset_stats import diameter

KINDS = ("none", "continuous", "discrete")
SOURCES = ("detected", "declared")
#: Detection tolerance: mean surface distance / diameter of a symmetry (1 mm on a 20 cm object).
DEFAULT_TOL = 0.005
#: The QUANTILE-th percentile of the distances / diameter must stay below MAX_FACTOR * tol.
MAX_FACTOR, QUANTILE = 4.0, 99.0
#: Angles (deg) a continuous symmetry must pass: one of them is >= 13.9 deg off the n-fold
#: turns (multiples of 360/n) of every n <= 12, >= 7 deg off those of every n <= 24.
CONTINUOUS_ANGLES_DEG = (106.0, 117.0, 128.0)
#: n-fold turns (360/n) tried about each candidate axis.
FOLDS = (2, 3, 4, 5, 6, 7, 8, 10, 12)
#: Surface samples per direction in a test, and how many of them screen a candidate first.
SAMPLES, SCREEN = 1000, 200
#: Principal moments closer than this (relative to the largest) count as equal.
DEGENERATE = 0.05
#: Extra candidate axes (largest facets' normals, farthest vertices) for degenerate inertia.
FEATURES = 8
#: Decimals of the detected axes and quaternions written to meta.json.
DIGITS = 6
_KEYS = {"none": set(), "continuous": {"axis", "flip"}, "discrete": {"rotations"}}
_NAMED_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def check_symmetry(sym) -> dict:
    """A validated, normalised copy of the symmetry dict ``sym`` (module docstring): unit axis,
    ``flip`` False when missing, unit quaternions with canonical sign (q and -q are one turn).

    Raises ValueError naming the bad field and value: an unknown kind or key, a zero or
    non-finite axis, a non-bool flip, an empty list, the identity, a repeated rotation, a set
    not closed under the product, an unknown source or a non-positive tol.
    """
    if not isinstance(sym, dict):
        raise ValueError(f"symmetry={sym!r}: expected a dict with 'kind' in {KINDS}")
    kind = sym.get("kind")
    if kind not in KINDS:
        raise ValueError(f"symmetry kind={kind!r}: expected one of {KINDS}")
    allowed = {"kind", "source", "tol"} | _KEYS[kind]
    extra = sorted(set(sym) - allowed, key=str)
    if extra:
        raise ValueError(f"symmetry key(s) {extra} with kind {kind!r}: expected {sorted(allowed)}")
    out: dict = {"kind": kind}
    if kind == "continuous":
        out["axis"] = _unit_axis(sym.get("axis"))
        flip = sym.get("flip", False)
        if not isinstance(flip, (bool, np.bool_)):
            raise ValueError(f"symmetry flip={flip!r}: expected true or false")
        out["flip"] = bool(flip)
    elif kind == "discrete":
        out["rotations"] = _check_rotations(sym.get("rotations"))
    if "source" in sym:
        if sym["source"] not in SOURCES:
            raise ValueError(f"symmetry source={sym['source']!r}: expected one of {SOURCES}")
        out["source"] = sym["source"]
    if "tol" in sym:
        out["tol"] = _check_tol(sym["tol"])
    return out


def _check_tol(tol) -> float:
    ok = isinstance(tol, numbers.Real) and not isinstance(tol, bool)
    if not (ok and np.isfinite(tol) and 0.0 < tol < 1.0):
        raise ValueError(f"symmetry tol={tol!r}: expected a number in (0, 1) (of the diameter)")
    return float(tol)


def _floats(value, shape: tuple, name: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None: any length >= 1), else ValueError."""
    arr = None
    if not isinstance(value, (str, bytes, dict)) and value is not None:
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None
    fits = arr is not None and arr.ndim == len(shape) and arr.size > 0
    if fits:
        fits = all(w is None or g == w for g, w in zip(arr.shape, shape, strict=True))
    if not fits or not np.all(np.isfinite(arr)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"symmetry {name}={value!r}: expected finite numbers of shape {want}")
    return arr


def _unit_axis(value) -> list[float]:
    a = _floats(value, (3,), "axis")
    norm = float(np.linalg.norm(a))
    if norm < 1e-9:
        raise ValueError(f"symmetry axis={value!r}: expected a nonzero direction")
    return (a / norm + 0.0).tolist()


def _check_rotations(value) -> list[list[float]]:
    q = _floats(value, (None, 4), "rotations")
    if np.any(np.linalg.norm(q, axis=1) < 1e-9):
        raise ValueError(f"symmetry rotations={value!r}: a zero quaternion is no rotation")
    q = rg.canonical(q) + 0.0
    for i in range(len(q)):
        if rg.contains(rg.IDENTITY, q[i])[0]:
            raise ValueError(f"symmetry rotations[{i}]={value[i]!r} is the identity (implied)")
        if i and rg.contains(q[:i], q[i])[0]:
            raise ValueError(f"symmetry rotations[{i}]={value[i]!r} repeats an earlier rotation")
    if not rg.is_closed(np.vstack([rg.IDENTITY, q])):
        raise ValueError(
            f"symmetry rotations (G={len(q)}) are not closed under the product: expected the "
            "non-identity elements of a group (symmetry_from_arg('discrete:...') closes them)"
        )
    return q.tolist()


def symmetry_args(sym) -> dict:
    """Keyword arguments of ``tiqf.metrics.rotation_error_sym_deg`` for a symmetry dict:
    ``{}`` (none), ``{"axis": (3,), "flip": bool}`` or ``{"rotations": (G, 3, 3)}``."""
    sym = check_symmetry(sym)
    if sym["kind"] == "continuous":
        return {"axis": np.array(sym["axis"]), "flip": sym["flip"]}
    if sym["kind"] == "discrete":
        return {"rotations": rg.matrices(np.array(sym["rotations"]))}
    return {}


def describe_symmetry(sym) -> str:
    """One line for people: 'none', 'continuous about [0, 0, 1] + flip', 'discrete, order 4'."""
    sym = check_symmetry(sym)
    if sym["kind"] == "continuous":
        axis = [round(c, 3) + 0.0 for c in sym["axis"]]
        return f"continuous about {axis}" + (" + flip" if sym["flip"] else "")
    if sym["kind"] == "discrete":
        return f"discrete, order {len(sym['rotations']) + 1}"
    return "none"


def symmetry_from_arg(text: str) -> dict | None:
    """The symmetry of a command-line ``--symmetry`` value, ``"source": "declared"``.

    ``none``; ``auto`` (returns None: detect from the mesh); ``continuous:AXIS`` or
    ``continuous:AXIS+flip`` with AXIS = ``x``, ``y``, ``z`` (a leading ``-`` allowed) or
    ``ax,ay,az``; ``discrete:GEN;GEN;...`` with each generator GEN = ``AXIS@DEG`` (a turn by
    DEG degrees, e.g. ``z@90``) or a quaternion ``w,x,y,z``: the group they generate (e.g.
    ``discrete:x@180;y@180`` is a box's). Raises ValueError on anything else.
    """
    if not isinstance(text, str):
        raise ValueError(f"symmetry={text!r}: expected text such as 'none' or 'continuous:z'")
    spec = text.strip().lower()
    kind, _, rest = spec.partition(":")
    try:
        if spec in ("none", "auto"):
            return None if spec == "auto" else {"kind": "none", "source": "declared"}
        if kind == "continuous" and rest:
            axis_text, plus, flip = rest.partition("+")
            if plus and flip != "flip":
                raise ValueError(f"'+{flip}' (expected '+flip')")
            sym = {"kind": "continuous", "axis": _parse_axis(axis_text), "flip": bool(plus)}
        elif kind == "discrete" and rest:
            sym = {"kind": "discrete", "rotations": _parse_group(rest)}
        else:
            raise ValueError("unknown form")
        return check_symmetry(sym | {"source": "declared"})
    except ValueError as err:
        raise ValueError(
            f"symmetry {text!r}: {err}; expected none, auto, continuous:AXIS[+flip] or "
            "discrete:GEN[;GEN...] (AXIS = x|y|z|ax,ay,az; GEN = AXIS@DEG or w,x,y,z)"
        ) from None


def _numbers(text: str, count: int, what: str) -> list[float]:
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not np.all(np.isfinite(values)):
        raise ValueError(f"{what} {text!r} (expected {count} comma-separated numbers)")
    return values


def _parse_axis(text: str) -> list[float]:
    text = text.strip()
    sign, name = (-1.0, text[1:]) if text.startswith("-") else (1.0, text)
    if name in _NAMED_AXES:
        return [sign * c + 0.0 for c in _NAMED_AXES[name]]
    return _numbers(text, 3, "axis")


def _parse_group(text: str) -> list[list[float]]:
    gens = []
    for item in text.split(";"):
        axis_text, at, deg = item.partition("@")
        if at:
            angle = _numbers(deg, 1, "angle")[0]
            gens.append(rg.about_axis(_unit_axis(_parse_axis(axis_text)), np.deg2rad(angle)))
        else:
            gens.append(np.array(_numbers(item, 4, "quaternion")))
            if np.linalg.norm(gens[-1]) < 1e-9:
                raise ValueError(f"quaternion {item!r} is zero")
    group = rg.closure(np.array(gens))
    if group is None:
        raise ValueError(f"the generators make more than {rg.MAX_ORDER} rotations (DEG = 360/n)")
    if len(group) == 1:
        raise ValueError("the generators are all the identity (use 'none')")
    return np.round(group[1:], DIGITS).tolist()


class _SurfaceTest:
    """Whether rotations R map a mesh's surface onto itself (module docstring); ``trials``
    lists (quaternion (4,), mean, percentile, max) of each full test (distances / diameter)."""

    def __init__(self, mesh: trimesh.Trimesh, tol: float, rng: np.random.Generator) -> None:
        self.mesh, self.tol, self.size = mesh, tol, diameter(mesh)
        self.samples = trimesh.sample.sample_surface(mesh, SAMPLES, seed=rng)[0]  # q_i (n, 3)
        self.trials: list[tuple[np.ndarray, float, float, float]] = []
        self._known: dict[tuple, bool] = {}

    def distances(self, q: np.ndarray, samples: np.ndarray) -> np.ndarray:
        R = rg.matrices(q)[0]
        moved = np.vstack([samples @ R.T, samples @ R])  # R q_i and Rᵀ q_i
        return trimesh.proximity.closest_point(self.mesh, moved)[1] / self.size  # d(·, S) / D

    def invariant(self, q: np.ndarray) -> bool:
        """Mean <= tol and QUANTILE-th percentile <= MAX_FACTOR tol; screened first: more than
        (100 - QUANTILE) % of all the distances above the limit among SCREEN samples fails."""
        key = tuple(np.round(rg.canonical(q)[0], 9))
        if key not in self._known:
            self._known[key] = self._test(q)
        return self._known[key]

    def _test(self, q: np.ndarray) -> bool:
        limit = MAX_FACTOR * self.tol
        allowed = (100.0 - QUANTILE) / 100.0 * 2 * len(self.samples)
        if np.count_nonzero(self.distances(q, self.samples[:SCREEN]) > limit) > allowed:
            return False
        d = self.distances(q, self.samples)
        mean, high = float(d.mean()), float(np.percentile(d, QUANTILE))
        self.trials.append((np.asarray(q), mean, high, float(d.max())))
        return mean <= self.tol and high <= limit


def detect_symmetry(
    mesh: trimesh.Trimesh, tol: float = DEFAULT_TOL, *, rng: np.random.Generator | None = None
) -> dict:
    """The rotation symmetry of ``mesh`` (object frame, m) about the origin, ``"source":
    "detected"`` and ``"tol"``.

    Candidate axes are the principal axes of inertia (plus, when two or three principal moments
    are equal, the largest facets' normals and the farthest vertices' directions): continuous
    about an axis if turns by CONTINUOUS_ANGLES_DEG leave the surface in place (then + flip if
    a 180° turn about a perpendicular principal axis does); otherwise the group generated by the
    passing n-fold turns (FOLDS), kept only where every new element passes too.

    Args:
        mesh: watertight surface in its object frame (origin at the volume centroid).
        tol: mean surface distance / diameter below which a rotation counts as a symmetry.
        rng: samples the surface (default ``np.random.default_rng(0)``: a function of the mesh).
    """
    tol = _check_tol(tol)
    test = _SurfaceTest(mesh, tol, np.random.default_rng(0) if rng is None else rng)
    sym = _continuous(test) or _discrete(test)
    return check_symmetry(sym | {"source": "detected", "tol": tol})


def _principal(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """(axes (3, 3) rows, gap (3,)): principal axes and, per axis, how unequal the other two
    moments are relative to the largest (0 for the axis of a solid of revolution)."""
    moments = np.asarray(mesh.principal_inertia_components, dtype=np.float64)
    axes = np.asarray(mesh.principal_inertia_vectors, dtype=np.float64)
    gap = np.array([abs(moments[(i + 1) % 3] - moments[(i + 2) % 3]) for i in range(3)])
    return axes, gap / moments.max()


def _continuous(test: _SurfaceTest) -> dict | None:
    axes, gap = _principal(test.mesh)
    for i in np.argsort(gap, kind="stable"):
        if gap[i] > DEGENERATE:  # a solid of revolution has equal perpendicular moments
            break
        turns = (rg.about_axis(axes[i], np.deg2rad(d)) for d in CONTINUOUS_ANGLES_DEG)
        if all(test.invariant(q) for q in turns):
            flip = test.invariant(rg.about_axis(axes[(i + 1) % 3], np.pi))
            return {"kind": "continuous", "axis": _rounded_axis(axes[i]), "flip": flip}
    return None


def _rounded_axis(a: np.ndarray) -> list[float]:
    """``a`` rounded to DIGITS, its largest component positive, normalised."""
    a = np.round(a, DIGITS)
    a = a * np.sign(a[np.argmax(np.abs(a))])
    return (a / np.linalg.norm(a) + 0.0).tolist()


def _candidates(test: _SurfaceTest) -> list[tuple[np.ndarray, int]]:
    """(axis, n) pairs to try: 2-fold about every principal axis, n-fold about one whose
    perpendicular moments are equal, and all folds about feature axes if inertia is degenerate."""
    axes, gap = _principal(test.mesh)
    pairs = [(axes[i], n) for i in range(3) for n in FOLDS if n == 2 or gap[i] <= DEGENERATE]
    if np.all(gap > DEGENERATE):
        return pairs
    mesh, found = test.mesh, [a for a, _ in pairs]
    features = list(mesh.vertices[np.argsort(-np.linalg.norm(mesh.vertices, axis=1))[:FEATURES]])
    if len(mesh.facets):
        features += list(mesh.facets_normal[np.argsort(-mesh.facets_area)[:FEATURES]])
    unique = np.flatnonzero(gap <= DEGENERATE)
    if len(unique) == 1:  # the 2-fold axes of a prism lie in the plane ⊥ its n-fold axis
        c = axes[unique[0]]
        features += [f - (f @ c) * c for f in features]
    for f in features:
        norm = np.linalg.norm(f)
        if norm > 1e-9 and all(abs(f @ a) / norm < np.cos(np.deg2rad(1.0)) for a in found):
            found.append(f / norm)
            pairs += [(f / norm, n) for n in FOLDS]
    return pairs


def _discrete(test: _SurfaceTest) -> dict:
    group = rg.IDENTITY[None, :]
    for axis, n in _candidates(test):
        q = rg.about_axis(axis, 2.0 * np.pi / n)
        if rg.contains(group, q)[0] or not test.invariant(q):
            continue
        grown = rg.closure(np.vstack([group[1:], q]))
        if grown is not None and all(test.invariant(r) for r in grown[~rg.contains(group, grown)]):
            group = grown
    if len(group) == 1:
        return {"kind": "none"}
    return {"kind": "discrete", "rotations": np.round(group[1:], DIGITS).tolist()}
