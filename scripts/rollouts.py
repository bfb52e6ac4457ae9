"""Batch rollouts of the paper's experiment (§III): criteria x runs paired episodes, report, videos.

    MUJOCO_GL=egl python scripts/rollouts.py --out runs/demo          # = make demo
    python scripts/rollouts.py --criteria kl,random --runs 2 --touches 6 --candidates 100 \\
        --workers 1 --videos 0 --out /tmp/tiny

Writes DIR/results.csv, DIR/config.json, DIR/summary.md, DIR/plots/*.png and DIR/videos/*.mp4 (see
agents/harness/batch.py) and prints the summary. A DIR that is not empty is refused unless --resume
(finish the missing episodes of the same configuration, keeping the finished ones) or
--overwrite (delete the previous batch's outputs first). Ctrl-C keeps the finished episodes and
writes their summary; --resume finishes the batch later. --report-only runs nothing and writes
the summaries and plots of a finished batch again from its results.csv and config.json (a report
whose format is newer than the batch).
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # outputs default under the repository

# Ctrl-C (and SIGTERM) before the first episode is acted on once the imports and checks are done:
# raised inside trimesh's imports, a KeyboardInterrupt is swallowed there (it catches BaseException
# around its optional imports), and the batch then ran to its end and failed in its report.
_EARLY_SIGNALS: list[int] = []
_DEFERRING = __name__ == "__main__" and (
    signal.getsignal(signal.SIGINT) is signal.default_int_handler
)
if _DEFERRING:
    signal.signal(signal.SIGINT, lambda *_: _EARLY_SIGNALS.append(signal.SIGINT))
    if not {"-h", "--help"} & set(sys.argv[1:]):  # readiness: from now on Ctrl-C is handled
        print(f"rollouts.py: started (pid {os.getpid()}); Ctrl-C stops it", flush=True)
if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: _EARLY_SIGNALS.append(signal.SIGTERM))

os.environ.setdefault("MUJOCO_GL", "egl")

from tqdm import tqdm  # noqa: E402

from agents import AGENT_NAMES  # noqa: E402
from agents.harness.backends import WorkerDied  # noqa: E402
from agents.harness.batch import (  # noqa: E402
    BatchConfig,
    OutputError,
    Terminated,
    default_workers,
    execute_batch,
    prepare_batch,
)
from agents.harness.cli import Parser  # noqa: E402
from agents.harness.objects_batch import execute_objects, folder_names, prepare_objects  # noqa: E402
from agents.harness.rereport import rewrite_objects, rewrite_report  # noqa: E402
from agents.harness.rollout import ENV_IDS, RolloutSettings  # noqa: E402
from agents.presets import PRESETS  # noqa: E402
from envs.tasks import DEFAULT_TASK, TASKS  # noqa: E402
from envs.ycb import OBJECT_SETS, expand_object_sets  # noqa: E402


def _parser() -> Parser:
    p = Parser(prog="rollouts.py", description=__doc__)
    p.add_argument(
        "--criteria",
        default=",".join(AGENT_NAMES),
        help=f"comma-separated, from {', '.join(AGENT_NAMES)}; or your own agent: an installed "
        "entry point (group tactilepose.agents) or package.module:Factory, called as "
        "Factory(mesh, rng, task=task)",
    )
    p.add_argument("--runs", type=int, default=6, help="paired runs per criterion")
    p.add_argument("--touches", type=int, default=30, help="touches per episode")
    p.add_argument("--candidates", type=int, default=500, help="candidate rays per decision")
    p.add_argument(
        "--workers",
        type=int,
        default=default_workers(),
        help="worker processes (ray: actors, and num_cpus of a new local Ray)",
    )
    p.add_argument(
        "--backend",
        choices=("process", "ray"),
        default="process",
        help="where episodes run: spawned processes, or Ray (the 'ray' extra)",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the Ray cluster to connect to, e.g. auto or "
        "HOST:6379 (None: start a local one)",
    )
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "demo", help="output folder")
    again = p.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        action="store_true",
        help="finish the missing episodes of the batch in --out (same configuration)",
    )
    again.add_argument(
        "--overwrite", action="store_true", help="delete the outputs of the batch in --out first"
    )
    again.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: write the summaries and plots of the finished batch in --out again "
        "from its results.csv and config.json (--object names a several-object run's objects)",
    )
    p.add_argument("--videos", type=int, default=1, help="videos per criterion (runs 0..K-1)")
    p.add_argument(
        "--video-criteria", default=None, help="comma-separated criteria with videos (None: all)"
    )
    p.add_argument("--seed", type=int, default=0, help="base seed of the paired runs")
    p.add_argument(
        "--object",
        default="bunny",
        help="bundled object name, ycb:<name> (the 'ycb' extra) or mesh path; several, "
        "comma-separated, run one batch each into OUT/<name>/ and write OUT/summary.md with the "
        f"answer table of every object; a set name ({', '.join(OBJECT_SETS)}) stands for its "
        "objects",
    )
    p.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="default",
        help="the paper agents' settings (agents/config.py)",
    )
    _add_task_arguments(p)
    return p


def _add_task_arguments(p: Parser) -> None:
    """The env, the task and the settings that override it (env kwargs)."""
    p.add_argument(
        "--env",
        choices=ENV_IDS,
        default=ENV_IDS[0],
        help="TactilePose-v0 = the floating probe; TactilePoseArm-v0 = the probe on a Kinova "
        "JACO arm beside the table (the 'arm' extra; use with --task table): results.csv's "
        "reachable and arm_contact columns",
    )
    p.add_argument(
        "--task",
        choices=sorted(TASKS),
        default=DEFAULT_TASK,
        help="where the true pose is drawn and the prior's ranges (envs/tasks.py): paper = the "
        "seed's protocol (upright at the origin), standard = anywhere, any rotation, +-50 mm / "
        "+-30 deg prior; wide = +-100 mm / +-90 deg; global = +-100 mm / any rotation",
    )
    noise = RolloutSettings.noise_std
    p.add_argument("--noise-std", type=float, default=noise, help="contact noise std per axis (m)")
    p.add_argument(
        "--prior-translation-range",
        type=float,
        default=None,
        help="prior position offset, +- per axis (m; None: the task's)",
    )
    p.add_argument(
        "--prior-rotation-range-deg",
        type=float,
        default=None,
        help="prior rotation offset, +- per xyz Euler axis (deg; None: the task's)",
    )
    tip = RolloutSettings.tip_radius
    p.add_argument("--tip-radius", type=float, default=tip, help="probe tip radius (m)")
    p.add_argument(
        "--object-dynamics",
        choices=("fixed", "free"),
        default=RolloutSettings.object_dynamics,
        help="free (with --task table): touches may push the object (envs/object_dynamics.py); "
        "results.csv's object_moved_m / object_moved_deg columns say how far",
    )


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    return _parser().parse_args(argv)


def _names(text: str | None) -> tuple[str, ...] | None:
    return None if text is None else tuple(c.strip() for c in text.split(",") if c.strip())


def _plan(args: argparse.Namespace):
    """The checked plan (nothing written yet): ValueError or ImportError for bad input."""
    objects = expand_object_sets(_names(args.object))
    if not objects:
        raise ValueError(f"--object {args.object!r}: expected one or more object names")
    settings = RolloutSettings(
        env=args.env,
        object=objects[0],
        task=args.task,
        noise_std=args.noise_std,
        prior_translation_range=args.prior_translation_range,
        prior_rotation_range_deg=args.prior_rotation_range_deg,
        tip_radius=args.tip_radius,
        object_dynamics=args.object_dynamics,
        preset=args.preset,
        touches=args.touches,
        candidates=args.candidates,
    )
    config = BatchConfig(
        criteria=_names(args.criteria),
        runs=args.runs,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        videos=args.videos,
        settings=settings,
        video_criteria=_names(args.video_criteria),
        ray_address=args.address,
    )
    existing = "resume" if args.resume else "overwrite" if args.overwrite else "refuse"
    if len(objects) == 1:
        return prepare_batch(config, args.out, existing)
    return prepare_objects(config, objects, args.out, existing)


def _raise_terminated(*_) -> None:
    """SIGTERM (a scheduler stopping the job) handled like Ctrl-C; a second one is ignored while
    the finished episodes' summary is written."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated


def _start_batch(plan) -> None:
    """From here on Ctrl-C and SIGTERM interrupt the batch (keeping what finished); one that
    came during the start-up stops it now, with nothing written."""
    if _DEFERRING:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if __name__ == "__main__":
        signal.signal(signal.SIGTERM, _raise_terminated)
    if _EARLY_SIGNALS:
        plan.release()
        term = signal.SIGTERM in _EARLY_SIGNALS
        what = "terminated (SIGTERM)" if term else "interrupted"
        print(f"rollouts.py: {what} before the first episode; nothing was written", file=sys.stderr)
        raise SystemExit(143 if term else 130)
    for p in getattr(plan, "plans", [plan]):
        dropped = p.cfg.get("resume_dropped_rows")
        if dropped:
            where = p.out / "results.csv"
            note = f"{dropped} incomplete row(s) of {where} dropped; their episodes run again"
            print(f"rollouts.py: {note}", file=sys.stderr)


def _run(plan, n: int, done: list[int]) -> list:
    """Run the plan with a progress bar; ``done[0]`` counts the finished episodes."""
    with tqdm(total=n, unit="episode", desc="rollouts") as bar:

        def progress(_done: int, _total: int, job) -> None:
            done[0] += 1
            bar.set_postfix_str(
                f"{job.spec.criterion} run {job.spec.run}" + (" video" * bool(job.video))
            )
            bar.update(1)

        if hasattr(plan, "plans"):
            return execute_objects(plan, progress=progress)
        return [execute_batch(plan, progress=progress)]


def _report_only(args: argparse.Namespace) -> None:
    """--report-only: the reports of the finished batch in --out, written again."""
    objects = expand_object_sets(_names(args.object))
    if len(objects) == 1:
        rewrite_report(args.out)
    else:
        rewrite_objects(args.out, folder_names(objects))
    print((args.out / "summary.md").read_text())


def main(argv: list[str] | None = None) -> None:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.report_only:
        try:
            return _report_only(args)
        except ValueError as err:
            parser.error(str(err))
    try:
        plan = _plan(args)
    except (ValueError, ImportError) as err:
        parser.error(str(err))
    n = sum(len(p.jobs) for p in getattr(plan, "plans", [plan]))
    out = plan.out
    done = [0]
    try:
        _start_batch(plan)  # inside the try: no window where Ctrl-C or SIGTERM escapes it
        print(f"rollouts.py: running {n} episodes -> {out}; Ctrl-C keeps the finished ones")
        sys.stdout.flush()  # the readiness line: Ctrl-C is handled from here on
        results = _run(plan, n, done)
    except KeyboardInterrupt as err:
        plan.release()  # an interrupt before the batch began: free the folder (no-op after it)
        term = isinstance(err, Terminated)
        print(
            f"rollouts.py: {'terminated (SIGTERM)' if term else 'interrupted'} after {done[0]} "
            f"of {n} episodes; the finished ones are kept in {out} (with their summary): "
            "--resume finishes the batch",
            file=sys.stderr,
        )
        raise SystemExit(143 if term else 130) from None
    except (WorkerDied, OutputError) as err:
        print(
            f"rollouts.py: error: {err}; the finished episodes are kept in {out} (whole rows): "
            "--resume runs the rest"
            + (" once there is space" * (getattr(err, "errno", None) == errno.ENOSPC)),
            file=sys.stderr,
        )
        raise SystemExit(1) from None
    print((out / "summary.md").read_text())
    episodes = sum(r.episodes for r in results)
    wall = sum(r.wall_s for r in results)
    print(f"{episodes} episodes in {wall:.1f} s -> {out}")


if __name__ == "__main__":
    main()
