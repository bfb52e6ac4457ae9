"""The rendering methods of :class:`envs.tactile_pose_env.TactilePoseEnv` (a mixin): the frame,
the paper's Fig. 1 overlays and the frame stream of videos."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from envs.env_args import is_real


class EnvRendering:
    """``render``, ``set_overlay`` and ``set_frame_callback`` on the env's ``_renderer``
    (``envs.render.SceneRenderer``), ``data``, ``render_mode``, ``_frame_callback`` and
    ``_frame_dt``."""

    def render(self):
        """uint8 (height, width, 3) frame with ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array":
            return None
        return self._renderer.render(self.data)

    def set_overlay(self, estimate=None, initial=None, rays=(), points=(), marks=()) -> None:
        """Set what later ``render()`` calls draw over the scene (paper Fig. 1 colours).

        Args:
            estimate: 4x4 T_world_object of the estimate, a green outline; None hides it.
            initial: 4x4 T_world_object of the initial estimate, a blue outline; None hides it.
            rays: iterable of (origin (3,), direction (3,)) pairs or (6,) arrays (m), orange
                segments.
            points: (N, 3) world points (m), e.g. the measured contacts, small black spheres.
            marks: one (point (3,) m, hit bool) per touch, in order: a cyan ring at a hit's
                contact, a magenta X at a miss's point, labelled with the touch number 1, 2, ...
        """
        self._renderer.set_overlay(
            estimate=estimate, initial=initial, rays=rays, points=points, marks=marks
        )

    def set_frame_callback(
        self, callback: Callable[[np.ndarray], None] | None, fps: float = 30.0
    ) -> None:
        """Call ``callback(frame)`` (uint8 (H, W, 3)) every 1/fps s of simulated time during each
        touch (approach and retract) while set; None stops it. Needs ``render_mode="rgb_array"``."""
        if callback is not None:
            if not callable(callback):
                raise ValueError(f"callback={callback!r}: expected a callable or None")
            if self.render_mode != "rgb_array":
                raise ValueError(
                    f"frame callback needs render_mode='rgb_array', env has {self.render_mode!r}"
                )
            if not (is_real(fps) and math.isfinite(fps) and fps > 0):
                raise ValueError(f"fps={fps!r}: expected a finite frame rate > 0 (1/s)")
            self._frame_dt = 1.0 / float(fps)
        self._frame_callback = callback
