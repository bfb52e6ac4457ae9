"""2-D drawing on rendered frames: ghost outlines from a depth pass, touch marks and their labels.

All functions draw into or return numpy arrays of a frame's size: ``frame`` is (H, W, 3) uint8,
masks are (H, W) bool, pixel coordinates are (x, y) with x to the right and y down from the
top-left corner (image rows, as :class:`envs.offscreen.OffscreenRenderer` returns them).
"""

from __future__ import annotations

import functools

import numpy as np

#: Depth step, as a fraction of the nearer depth, that counts as an edge inside a ghost's
#: silhouette (an ear in front of the body): a few cm at the object's distance, above the
#: step between neighbouring pixels of a smooth surface seen at a grazing angle.
CREASE_STEP = 0.03


def linear_depth(buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """Eye-space depth (m) of an OpenGL depth ``buffer`` (H, W) in [0, 1]; inf where it is 1.

    ``z = n / (1 - d (1 - n / f))`` (perspective projection with near plane ``n``, far ``f``).
    """
    d = np.asarray(buffer, dtype=np.float64)
    z = near / (1.0 - d * (1.0 - near / far))  # z = n / (1 - d (1 - n/f))
    return np.where(d < 1.0, z, np.inf)


def dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    """``mask`` (H, W) bool grown by ``radius`` steps to the 4 neighbouring pixels (a diamond:
    corners come out rounded)."""
    out = mask.copy()
    for _ in range(radius):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


def outline(depth: np.ndarray, width: int) -> np.ndarray:
    """Pixels (H, W) bool of the outline of the surface in ``depth`` (H, W) m (inf: empty).

    The outline is the ring of ``width`` pixels just outside the silhouette plus the depth
    creases inside it (neighbours whose depths differ by more than :data:`CREASE_STEP` of the
    nearer one), grown by ``width // 2`` pixels.
    """
    mask = np.isfinite(depth)
    ring = dilate(mask, width) & ~mask
    crease = np.zeros_like(mask)
    with np.errstate(invalid="ignore"):  # inf - inf outside the silhouette: no crease
        step_down = np.abs(depth[1:] - depth[:-1]) / np.minimum(depth[1:], depth[:-1])
        step_right = np.abs(depth[:, 1:] - depth[:, :-1]) / np.minimum(depth[:, 1:], depth[:, :-1])
        crease[:-1] |= (step_down > CREASE_STEP) & mask[1:] & mask[:-1]
        crease[:, :-1] |= (step_right > CREASE_STEP) & mask[:, 1:] & mask[:, :-1]
    return ring | dilate(crease, width // 2)


def project(
    points: np.ndarray,
    cam_pos: np.ndarray,
    cam_mat: np.ndarray,
    fovy_deg: float,
    size: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) float (x, y) of world ``points`` (N, 3) m seen by a MuJoCo camera at
    ``cam_pos`` (3,) with orientation ``cam_mat`` (3, 3) (columns: its axes in world; it looks
    along its -z, y up) and vertical field of view ``fovy_deg``; ``size`` = (width, height)
    pixels. Also returns (N,) bool: the point lies in front of the camera."""
    width, height = size
    local = (np.asarray(points, dtype=float).reshape(-1, 3) - cam_pos) @ cam_mat  # R^T (p - c)
    ahead = -local[:, 2]  # distance along the viewing direction
    f = 0.5 * height / np.tan(np.radians(fovy_deg) / 2.0)  # focal length (pixels)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = 0.5 * width + f * local[:, 0] / ahead  # x = W/2 + f x_c / (-z_c)
        y = 0.5 * height - f * local[:, 1] / ahead  # y = H/2 - f y_c / (-z_c)
    return np.stack([x, y], axis=1), ahead > 1e-6


def window(shape: tuple[int, int], xy: np.ndarray, half: float) -> tuple[slice, slice]:
    """Row and column slices of the square of half-size ``half`` pixels about ``xy``, clipped to
    a frame of ``shape`` (H, W) (empty where the square lies outside)."""
    return _span(xy[1], half, shape[0]), _span(xy[0], half, shape[1])


def _span(centre: float, half: float, n: int) -> slice:
    """Indices within ``half`` of ``centre`` (pixels), clipped to ``[0, n)``."""
    lo, hi = int(np.floor(centre - half)), int(np.ceil(centre + half)) + 1
    return slice(min(max(lo, 0), n), min(max(hi, 0), n))


def _offsets(rows: slice, cols: slice, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (x, y) (broadcastable (1, w) and (h, 1)) of the pixel centres of a window from
    ``xy``."""
    dy = np.arange(rows.start, rows.stop)[:, None] + 0.5 - xy[1]
    dx = np.arange(cols.start, cols.stop)[None, :] + 0.5 - xy[0]
    return dx, dy


def ring_mark(rows: slice, cols: slice, xy: np.ndarray, radius: float) -> np.ndarray:
    """Mask of the window ``rows`` x ``cols``: a ring (outer ``radius``, inner 55 % of it)
    about ``xy``, a hit."""
    dx, dy = _offsets(rows, cols, xy)
    r2 = dx**2 + dy**2
    return (r2 <= radius**2) & (r2 > (0.55 * radius) ** 2)


def cross_mark(rows: slice, cols: slice, xy: np.ndarray, radius: float) -> np.ndarray:
    """Mask of the window ``rows`` x ``cols``: an X of half-size ``radius`` about ``xy``
    (strokes radius / 3 wide), a miss."""
    dx, dy = _offsets(rows, cols, xy)
    stroke = max(radius / 3.0, 1.0) / np.sqrt(2.0)
    inside = (np.abs(dx) <= radius) & (np.abs(dy) <= radius)
    return inside & ((np.abs(dx - dy) <= stroke) | (np.abs(dx + dy) <= stroke))


def paint(patch: np.ndarray, mask: np.ndarray, rgb, edge: int = 0) -> None:
    """Set the pixels of ``patch`` (h, w, 3), a view into a frame, in ``mask`` (h, w) to ``rgb``
    (3 ints), after a black border of ``edge`` pixels around the mask (so the mark stands out
    on any background; the window must leave room for it)."""
    if edge:
        patch[dilate(mask, edge)] = 0
    patch[mask] = rgb


@functools.lru_cache(maxsize=8)
def _font(size: int):
    """PIL's default font at ``size`` pixels (loaded once per size)."""
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def label(frame: np.ndarray, xy: np.ndarray, text: str, size: int) -> None:
    """Write ``text`` in white with a black halo, its top-left corner at ``xy`` (pixels), font
    ``size`` pixels; clipped at the frame's edges."""
    from PIL import Image, ImageDraw

    halo = max(1, size // 8)
    rows = slice(max(int(xy[1]) - halo, 0), max(int(xy[1] + 1.4 * size) + halo, 0))
    cols = slice(max(int(xy[0]) - halo, 0), max(int(xy[0] + 0.7 * size * len(text)) + halo, 0))
    patch = frame[rows, cols]
    if patch.size == 0:
        return
    image = Image.fromarray(np.ascontiguousarray(patch))
    ImageDraw.Draw(image).text(
        (xy[0] - cols.start, xy[1] - rows.start),
        text,
        font=_font(size),
        fill=(255, 255, 255),
        stroke_width=halo,
        stroke_fill=(0, 0, 0),
    )
    patch[:] = np.asarray(image)
