"""Episode videos: an mp4 of a few touches, read back, shows the probe moving."""

import re
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from _gl import require_gl

from agents.harness.rollout import EpisodeRunner, EpisodeSpec, RolloutSettings, run_seed
from agents.harness.video import Annotator, check_frame_size
from envs.render import HIT_RGB, MISS_RGB

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


def read_frames(path) -> np.ndarray:
    """(N, H, W, 3) uint8 frames of an mp4, decoded by imageio-ffmpeg."""
    frames = []
    with imageio.get_reader(path, format="FFMPEG") as reader:
        for frame in reader:  # not list(reader): its len() is inf, list() then fails
            frames.append(frame)
    return np.stack(frames)


@pytest.fixture(scope="module")
def gl():
    require_gl()


def test_render_episode_writes_moving_frames(gl, tmp_path):
    out = tmp_path / "ep.mp4"
    touches = 4
    cmd = [sys.executable, str(ROOT / "scripts" / "render_episode.py"), "--criterion", "kl"]
    cmd += ["--touches", str(touches), "--candidates", "60", "--seed", "0", "--out", str(out)]
    cmd += ["--width", "320", "--height", "240", "--fps", "20"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # the video shows the same episode as the headless run with these seeds (rendering is passive)
    runner = EpisodeRunner(RolloutSettings(touches=touches, candidates=60))
    rows = runner.run(EpisodeSpec("kl", 0, run_seed(0, 0)))
    runner.close()
    printed = re.search(r"ADI (\d+\.\d) mm", proc.stdout)  # rounded to 0.1 mm
    assert printed, proc.stdout  # another process: compared within the rounding, not as text
    assert abs(float(printed.group(1)) - 1000 * rows[-1]["adi_m"]) <= 0.05 + 1e-6, proc.stdout

    frames = read_frames(out)
    n, h, w, c = frames.shape
    band = Annotator(240).band  # the text band above the scene
    assert (h, w, c) == (240 + band, 320, 3) and h % 16 == 0 and w % 16 == 0
    # stills: 2 holds at reset + 1 per touch + 3 at the end; motion frames come on top of those
    hold = round(0.3 * 20)  # frames per still: hold_s x fps
    assert n > (2 + touches + 2) * hold
    diffs = np.abs(np.diff(frames.astype(np.int16), axis=0)).reshape(n - 1, -1).max(axis=1)
    moving = np.count_nonzero(diffs > 40)  # beyond H.264 noise on a held still
    assert moving >= 2 * touches, f"only {moving} of {n} frames change"
    # the text band is drawn above the scene: dark, with light text
    assert frames[:, :band].mean() < 80 < frames[:, band:].mean()
    # the last still shows a mark per touch: cyan rings (hits) or magenta Xs (misses)
    last = frames[-1, band:].astype(int)
    marks = [np.abs(last - rgb).max(axis=-1) < 40 for rgb in (HIT_RGB, MISS_RGB)]
    assert (marks[0] | marks[1]).sum() > 8 * touches  # ~40 px a mark at 240 rows, H.264 blurs


def test_annotator_draws_text_and_checks_frames():
    ann = Annotator(480)
    ann.text = "kl   touch 3/10   ADI 12.3 mm"
    frame = np.full((480, 640, 3), 255, np.uint8)
    out = ann(frame)
    assert ann.band % 16 == 0 and ann.band >= 2.3 * ann.size  # two lines, a macro block multiple
    assert out.shape == (480 + ann.band, 640, 3) and out.dtype == np.uint8
    assert out[: ann.band].mean() < 100 and out[: ann.band].max() > 200  # text on a dark band
    assert np.array_equal(out[ann.band :], frame)  # the scene is not covered
    with pytest.raises(ValueError, match="uint8"):
        ann(np.zeros((4, 4, 3)))


def test_frame_size_must_be_multiple_of_16():
    check_frame_size(640, 480)
    with pytest.raises(ValueError, match="height"):
        check_frame_size(640, 470)
    with pytest.raises(ValueError, match="width"):
        check_frame_size(0, 480)
