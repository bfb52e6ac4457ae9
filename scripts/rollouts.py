"""Batch rollouts of the paper's experiment (§III): criteria x runs paired episodes, report, videos.

    MUJOCO_GL=egl python scripts/rollouts.py --out runs/demo          # = make demo
    python scripts/rollouts.py --criteria kl,random --runs 2 --touches 6 --candidates 100 \\
        --workers 1 --videos 0 --out /tmp/tiny

Writes DIR/results.csv, DIR/config.json, DIR/summary.md, DIR/plots/*.png and DIR/videos/*.mp4 (see
agents/batch.py) and prints the summary.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # outputs default under the repository

os.environ.setdefault("MUJOCO_GL", "egl")

from tqdm import tqdm  # noqa: E402

from agents.batch import BatchConfig, default_workers, run_batch, run_objects  # noqa: E402
from agents.config import PRESETS  # noqa: E402
from agents.rollout import CRITERIA, RolloutSettings  # noqa: E402


class _Formatter(argparse.RawTextHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The docstring as written, and every option's default."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=_Formatter)
    p.add_argument(
        "--criteria",
        default=",".join(CRITERIA),
        help=f"comma-separated, from {', '.join(CRITERIA)}",
    )
    p.add_argument("--runs", type=int, default=6, help="paired runs per criterion")
    p.add_argument("--touches", type=int, default=30, help="touches per episode")
    p.add_argument("--candidates", type=int, default=500, help="candidate rays per decision")
    p.add_argument("--workers", type=int, default=default_workers(), help="worker processes")
    p.add_argument("--backend", choices=("process", "ray"), default="process")
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "demo", help="output folder")
    p.add_argument("--videos", type=int, default=1, help="videos per criterion (runs 0..K-1)")
    p.add_argument(
        "--video-criteria", default=None, help="comma-separated criteria with videos (None: all)"
    )
    p.add_argument("--seed", type=int, default=0, help="base seed of the paired runs")
    p.add_argument(
        "--object",
        default="bunny",
        help="bundled object name or mesh path; several, comma-separated, run one batch each "
        "into OUT/<name>/ and write OUT/summary.md with the answer table of every object",
    )
    p.add_argument("--preset", choices=sorted(PRESETS), default="default",
                   help="the paper agents' settings (agents/config.py)")  # fmt: skip
    p.add_argument("--noise-std", type=float, default=0.005, help="contact noise std per axis (m)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    objects = [o.strip() for o in args.object.split(",") if o.strip()]
    try:
        if not objects:
            raise ValueError(f"--object {args.object!r}: expected one or more object names")
        settings = RolloutSettings(
            object=objects[0],
            noise_std=args.noise_std,
            preset=args.preset,
            touches=args.touches,
            candidates=args.candidates,
        )
        config = BatchConfig(
            criteria=tuple(c.strip() for c in args.criteria.split(",") if c.strip()),
            runs=args.runs,
            seed=args.seed,
            workers=args.workers,
            backend=args.backend,
            videos=args.videos,
            settings=settings,
            video_criteria=None
            if args.video_criteria is None
            else tuple(c.strip() for c in args.video_criteria.split(",") if c.strip()),
        )
    except ValueError as err:
        raise SystemExit(f"rollouts.py: error: {err}") from None

    n_videos = len(config.video_criteria or config.criteria) * config.videos
    n = len(objects) * (len(config.criteria) * config.runs + n_videos)
    with tqdm(total=n, unit="episode", desc="rollouts") as bar:

        def progress(done: int, total: int, job) -> None:
            bar.set_postfix_str(
                f"{job.spec.criterion} run {job.spec.run}" + (" video" * bool(job.video))
            )
            bar.update(1)

        if len(objects) == 1:
            result = run_batch(config, args.out, progress=progress)
            out, episodes, wall = result.out_dir, result.episodes, result.wall_s
        else:
            results = run_objects(config, objects, args.out, progress=progress)
            out = Path(args.out).resolve()
            episodes = sum(r.episodes for r in results)
            wall = sum(r.wall_s for r in results)
    print((out / "summary.md").read_text())
    print(f"{episodes} episodes in {wall:.1f} s -> {out}")


if __name__ == "__main__":
    main()
