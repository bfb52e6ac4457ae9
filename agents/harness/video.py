"""Episode videos: the probe driving along each chosen ray, contacts accumulating, pose ghosts, ADD.

:func:`record_episode` plays one episode (:meth:`agents.harness.rollout.EpisodeRunner.run` with
hooks) on a runner whose env renders (``render_mode="rgb_array"``) and writes an H.264 mp4
(imageio-ffmpeg, libx264 preset veryfast, yuv420p). Frames come from the env's frame callback every
1/fps s of *simulated* time while the probe moves along the ray, so the motion is visible; after
each touch the updated scene is held for ``hold_s``. The overlay (``env.unwrapped.set_overlay``)
shows the chosen ray (orange), the contact points the agent uses (black), one numbered mark per
touch (a cyan ring at a hit's true contact, a magenta X where a miss's ray passes closest to the
prior position) and the outlines of the prior (blue) and the current estimate (green) around the
true object (red, paper Fig. 1 colours). A text band added above every frame (:class:`Annotator`:
the video is ``Annotator.band`` rows taller than the scene, and no text covers it) gives the
criterion, the touch number, the hits and misses so far, the current ADD and ADI, and the legend.

Render only in the main process of a program that never forks afterwards, or in children started
with ``spawn`` (EGL + fork hangs); :mod:`agents.harness.batch` does the latter.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from agents.base import TactileAgent, diagnostic
from agents.harness.results_dir import temporary_path
from agents.harness.rollout import EpisodeRunner, EpisodeSpec

MACRO_BLOCK = 16
"""H.264 macro block: frame width and height must be multiples of it."""

LEGEND = (
    "red: truth  green: estimate  blue: prior  orange: ray  cyan ring: hit  magenta x: miss  "
    "black: contacts used"
)


def check_frame_size(width: int, height: int) -> None:
    """Raise ValueError unless ``width`` and ``height`` (pixels) are positive multiples of 16."""
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, int | np.integer) or v <= 0 or v % MACRO_BLOCK:
            raise ValueError(
                f"video {name} must be a positive multiple of {MACRO_BLOCK}, got {v!r}"
            )


class Annotator:
    """Adds a two-line text band (status + colour legend) above (H, W, 3) uint8 frames.

    The band is :attr:`band` rows (a multiple of :data:`MACRO_BLOCK`, so a frame of a valid video
    size stays one) of white text on dark grey, rasterized with PIL once per text and width: the
    text changes once per touch, the frames ~25 times per touch.
    """

    def __init__(self, height: int) -> None:
        from PIL import ImageFont

        self.size = max(10, height // 32)  # font px: 15 at 480 rows
        self.font = ImageFont.load_default(size=self.size)
        self.small = ImageFont.load_default(size=max(9, int(0.8 * self.size)))
        #: rows of the band: two lines of text, rounded up to a multiple of MACRO_BLOCK
        self.band = MACRO_BLOCK * math.ceil(2.6 * self.size / MACRO_BLOCK)
        self.text = ""
        self._cache: tuple | None = None  # (text, width, band (B, W, 3) uint8)

    def _band(self, width: int) -> np.ndarray:
        """The band (B, W, 3) uint8 of the current text for frames ``width`` pixels wide."""
        from PIL import Image, ImageDraw

        if self._cache is not None and self._cache[:2] == (self.text, width):
            return self._cache[2]
        image = Image.new("RGB", (width, self.band), (32, 32, 32))
        draw = ImageDraw.Draw(image)
        top = (self.band - 2.3 * self.size) / 2  # the two lines centred in the band
        draw.text((8, top), self.text, font=self.font, fill=(255, 255, 255))
        draw.text((8, top + 1.3 * self.size), LEGEND, font=self.small, fill=(220, 220, 220))
        band = np.asarray(image, dtype=np.uint8)
        self._cache = (self.text, width, band)
        return band

    def __call__(self, frame: np.ndarray) -> np.ndarray:
        """(H + band, W, 3) uint8: the band, then ``frame`` unchanged."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"frame must be (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
        return np.concatenate([self._band(frame.shape[1]), frame], axis=0)


class _VideoHooks:
    """Episode hooks that keep the overlay and the text band current and write held frames."""

    def __init__(self, runner: EpisodeRunner, writer, spec: EpisodeSpec, hold_s: float) -> None:
        self.env = runner.env.unwrapped
        self.runner = runner
        self.writer = writer
        self.spec = spec
        self.touches = runner.settings.touches
        self.hold = max(1, round(hold_s * runner.settings.fps))  # frames per still
        self.annotate = Annotator(runner.settings.height)
        self.prior = np.eye(4)
        self.ray = ()
        self.marks: list[tuple[np.ndarray, bool]] = []  # (point (3,) m, hit) per touch so far
        self.adi = self.add = float("nan")
        self.frames = 0

    def frame(self, frame: np.ndarray) -> None:
        """The env's frame callback: annotate and write one frame."""
        self.writer.append_data(self.annotate(frame))
        self.frames += 1

    def _status(self, touch: int, note: str = "") -> None:
        hits = sum(hit for _, hit in self.marks)
        self.annotate.text = (
            f"{self.spec.criterion}   run {self.spec.run}   touch {touch}/{self.touches}   "
            f"hits {hits}  misses {len(self.marks) - hits}   "
            f"ADD {1000 * self.add:.1f} mm   ADI {1000 * self.adi:.1f} mm{note}"
        )

    def _show(self, agent: TactileAgent) -> None:
        """The overlay of the agent's current estimate, the ray and the touches so far."""
        self.env.set_overlay(
            estimate=agent.estimate,
            initial=self.prior,
            rays=self.ray,
            points=_points(agent),
            marks=self.marks,
        )

    def _still(self, agent: TactileAgent, n: int) -> None:
        self._show(agent)
        frame = self.annotate(self.env.render())
        for _ in range(n):
            self.writer.append_data(frame)
        self.frames += n

    def on_reset(self, obs: dict, info: dict, agent: TactileAgent) -> None:
        from tiqf.quaternion import pose_to_matrix

        self.prior = pose_to_matrix(np.asarray(obs["prior_pose"], dtype=np.float64))
        T_gt = pose_to_matrix(np.asarray(info["object_pose"], dtype=np.float64))
        _, _, self.add, self.adi = self.runner.errors(T_gt, self.prior)
        self.ray, self.marks = (), []
        self._status(0, "   (prior)")
        self._still(agent, 2 * self.hold)

    def before_touch(self, touch: int, action: np.ndarray, agent: TactileAgent) -> None:
        origin, direction = action[:3], action[3:] / np.linalg.norm(action[3:])
        self.ray = ((origin, direction),)
        self._show(agent)
        self._status(touch, "   probing...")

    def after_touch(
        self, touch: int, obs: dict, info: dict, agent: TactileAgent, row: dict
    ) -> None:
        self.add, self.adi = row["add_m"], row["adi_m"]
        (origin, direction), hit = self.ray[0], bool(row["contact"])
        # a hit at its true contact; a miss where its ray passes closest to the prior position
        # (where the approach ended can lie outside the frame)
        along = max(0.0, float((self.prior[:3, 3] - origin) @ direction))
        point = info["true_point"] if hit else origin + along * direction
        self.marks.append((np.asarray(point, dtype=np.float64), hit))
        self._status(touch, "" if hit else "   (miss)")
        self._still(agent, self.hold if touch < self.touches else 3 * self.hold)


def record_episode(
    runner: EpisodeRunner, spec: EpisodeSpec, path: str | Path, hold_s: float = 0.3
) -> list[dict]:
    """Play ``spec`` on ``runner`` (made with ``render=True``) and write the mp4 to ``path``.

    Args:
        runner: an :class:`EpisodeRunner` whose env has ``render_mode="rgb_array"``.
        spec: the episode (criterion, run, per-run seed).
        path: output ``.mp4`` path (parent folders are created); written under a temporary name
            and renamed, so ``path`` exists only once the video is complete.
        hold_s: seconds each post-touch still is held (the probe motion itself is real time).

    Returns:
        the episode's rows (the same numbers as the headless episode with this spec).
    """
    import imageio.v2 as imageio

    s = runner.settings
    check_frame_size(s.width, s.height)
    if runner.env.unwrapped.render_mode != "rgb_array":
        mode = runner.env.unwrapped.render_mode
        raise ValueError(f"runner env must render with render_mode='rgb_array', got {mode!r}")
    if not (np.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"hold_s must be a duration >= 0 s, got {hold_s!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    part = temporary_path(path)  # renamed to path once complete
    writer = imageio.get_writer(
        part,
        format="FFMPEG",
        mode="I",
        fps=s.fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=MACRO_BLOCK,
        quality=7,
        ffmpeg_log_level="error",
        output_params=["-preset", "veryfast"],  # 4.0 vs 6.4 CPU-s of x264 per 30-touch video
    )
    hooks = _VideoHooks(runner, writer, spec, hold_s)
    env = runner.env.unwrapped
    env.set_frame_callback(hooks.frame, fps=s.fps)
    try:
        rows = runner.run(spec, hooks)
    except BaseException:
        writer.close()
        part.unlink(missing_ok=True)
        raise
    finally:
        env.set_frame_callback(None)
        env.set_overlay()
        writer.close()
    os.replace(part, path)
    return rows


def _points(agent: TactileAgent) -> np.ndarray:
    """(N, 3) contacts the agent uses, for the overlay; none for an agent without ``points``."""
    points = diagnostic(agent, "points", np.empty((0, 3)))
    return np.asarray(points, dtype=np.float64).reshape(-1, 3)
