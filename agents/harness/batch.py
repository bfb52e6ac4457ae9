"""Batch rollouts: criteria x runs paired episodes on a backend, streamed to ``results.csv``.

:func:`run_batch` = :func:`prepare_batch` (every check, nothing written) + :func:`execute_batch`.
It builds the job list (:func:`make_jobs`: run-major, so an interrupted batch holds complete pairs
of criteria first; video episodes last), runs it on a backend (:mod:`agents.harness.backends`) and
writes, under the output folder,

- ``config.json``: every setting, the per-run seeds, package versions, git revision, machine
  (written first with ``finished: false``, completed with the wall time at the end);
- ``results.csv``: one row per episode x touch (:data:`agents.harness.rollout.CSV_COLUMNS`),
  appended and flushed as each episode finishes, so an interrupted batch keeps what finished;
  sorted by (criterion, run, touch) at the end;
- ``videos/{criterion}_run{r}.mp4`` for runs 0..K-1 (extra episodes with the same seeds);
- ``summary.md`` and ``plots/`` (:func:`agents.harness.report.write_report`).

A folder that is not empty is refused unless ``existing`` is ``"overwrite"`` or ``"resume"``
(:mod:`agents.harness.results_dir` defines both and what "the same configuration" is); a folder
another batch runs in is refused (:class:`FolderInUse`: :mod:`agents.harness.folder_lock`). On
Ctrl-C (KeyboardInterrupt, and :class:`Terminated` for SIGTERM) the finished rows are kept,
``config.json`` says ``interrupted`` and the summary and plots of what finished are written
before the interrupt goes on; any other error (:class:`agents.harness.backends.WorkerDied`,
:class:`OutputError` for a full disk) keeps the finished rows, whole, and writes no summary.
Several objects: :mod:`agents.harness.objects_batch`.
"""

from __future__ import annotations

import os
import re
import threading
import time
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from agents import AGENT_NAMES
from agents.harness import results_dir as rd
from agents.harness.backends import BACKENDS, RUNNERS, Job, WorkerDied, import_ray
from agents.harness.folder_lock import FolderInUse, FolderLock, lock_folder
from agents.harness.provenance import (
    describe_object_and_defaults,
    git_revision,
    machine,
    package_versions,
)
from agents.harness.rollout import (
    CSV_COLUMNS,
    METRIC_POINTS_SEED,
    EpisodeSpec,
    RolloutSettings,
    run_seed,
)
from agents.registry import check_batch_name

__all__ = [
    "BACKENDS",
    "BatchConfig",
    "BatchPlan",
    "BatchResult",
    "FolderInUse",
    "Job",
    "OutputError",
    "Terminated",
    "WorkerDied",
]

OutputError = rd.OutputError


class Terminated(KeyboardInterrupt):
    """SIGTERM (what a cluster scheduler sends to stop a job), raised by a handler the caller
    installs (scripts/rollouts.py does): handled like Ctrl-C, the finished rows are kept."""


def default_workers() -> int:
    """2 worker processes, fewer on a machine with fewer CPUs."""
    return max(1, min(2, os.cpu_count() or 1))


@dataclass(frozen=True)
class BatchConfig:
    """A batch: ``criteria`` x ``runs`` episodes plus ``videos`` video episodes per criterion of
    ``video_criteria`` (None: every criterion). ``ray_address``: the Ray cluster to connect to
    (backend ``"ray"`` only; None: an initialised Ray or a new local one)."""

    criteria: tuple[str, ...] = AGENT_NAMES
    runs: int = 6
    seed: int = 0
    workers: int = field(default_factory=default_workers)
    backend: str = "process"
    videos: int = 1
    settings: RolloutSettings = field(default_factory=RolloutSettings)
    video_criteria: tuple[str, ...] | None = None
    ray_address: str | None = None

    def __post_init__(self) -> None:
        crits = tuple(self.criteria)
        object.__setattr__(self, "criteria", crits)
        if not crits or len(set(crits)) != len(crits):
            raise ValueError(f"criteria must be distinct agent names, got {crits}")
        for c in crits:
            check_batch_name(c, AGENT_NAMES)  # bundled, entry point or module:Factory
        for name, low in (("runs", 1), ("workers", 1), ("videos", 0), ("seed", 0)):
            v = getattr(self, name)
            if not isinstance(v, int) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
        if self.videos > self.runs:
            raise ValueError(
                f"videos ({self.videos}) must be <= runs ({self.runs}): they replay runs"
            )
        if self.video_criteria is not None:
            vids = tuple(self.video_criteria)
            object.__setattr__(self, "video_criteria", vids)
            if not set(vids) <= set(crits):
                raise ValueError(f"video_criteria {vids} must be among the criteria {crits}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.ray_address is not None and self.backend != "ray":
            raise ValueError(
                f"ray_address {self.ray_address!r} needs backend 'ray', got {self.backend!r}"
            )

    def to_dict(self) -> dict:
        return {
            "criteria": list(self.criteria),
            "runs": self.runs,
            "seed": self.seed,
            "workers": self.workers,
            "backend": self.backend,
            "ray_address": self.ray_address,
            "videos": self.videos,
            "video_criteria": list(self.video_criteria or self.criteria),
            "settings": self.settings.to_dict(),
        }


@dataclass
class BatchResult:
    """What :func:`run_batch` wrote: paths, the episodes in the folder (``ran`` of them by this
    call, the others kept from before on resume) and this call's wall time (s)."""

    out_dir: Path
    csv_path: Path
    config_path: Path
    videos: list[Path]
    episodes: int
    wall_s: float
    ran: int = 0


@dataclass
class BatchPlan:
    """A checked batch, ready for :func:`execute_batch`: ``jobs`` still to run of ``total``,
    ``kept`` rows of the finished episodes (resume), the ``cfg`` to write as config.json."""

    config: BatchConfig
    out: Path
    existing: str
    jobs: list[Job]
    total: int
    kept: list[dict]
    cfg: dict
    diameter: float
    lock: FolderLock | None = None

    def release(self) -> None:
        """Free the output folder (:mod:`agents.harness.folder_lock`) without running the batch
        (:func:`execute_batch` frees it when it ends); a folder created for it goes too if
        empty."""
        if self.lock is not None:
            self.lock.release()


def make_jobs(config: BatchConfig, out_dir: str | Path) -> list[Job]:
    """Run-major number episodes, then ``config.videos`` video episodes per criterion."""
    video_dir = Path(out_dir) / "videos"
    seeds = [run_seed(config.seed, r) for r in range(config.runs)]
    jobs = [Job(EpisodeSpec(c, r, seeds[r])) for r in range(config.runs) for c in config.criteria]
    jobs += [
        Job(EpisodeSpec(c, r, seeds[r]), str(video_dir / f"{_file_name(c)}_run{r}.mp4"))
        for r in range(config.videos)
        for c in (config.video_criteria or config.criteria)
    ]
    return jobs


def _file_name(criterion: str) -> str:
    """``criterion`` as a file name: a ``module:Factory`` agent's ``.`` and ``:`` become ``_``."""
    return re.sub(r"[^A-Za-z0-9_\-]", "_", criterion)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _config_json(config: BatchConfig, out: Path, described: dict) -> dict:
    return {
        **config.to_dict(),
        "out": str(out),
        "run_seeds": [run_seed(config.seed, r) for r in range(config.runs)],
        "metric_points_seed": METRIC_POINTS_SEED,
        **described,
        "csv_columns": list(CSV_COLUMNS),
        "packages": package_versions(),
        "git": git_revision(),
        "machine": machine(),
        "started_utc": _now(),
        "finished": False,
    }


def prepare_batch(config: BatchConfig, out_dir: str | Path, existing: str = "refuse") -> BatchPlan:
    """Check everything about a batch and lock its folder (:mod:`agents.harness.folder_lock`:
    created if missing, nothing else written); ValueError (bad folder, object, different
    configuration on resume, :class:`FolderInUse`: another batch runs there) or ImportError
    (backend ``ray`` without Ray). :func:`execute_batch` or :meth:`BatchPlan.release` frees it.

    Args:
        config: the batch.
        out_dir: output folder.
        existing: ``"refuse"``, ``"overwrite"`` or ``"resume"`` a folder that is not empty
            (:mod:`agents.harness.results_dir`).
    """
    rd.check_existing(existing)
    out = Path(out_dir).resolve()
    rd.check_writable(out)
    if config.backend == "ray":
        import_ray()
    lock = lock_folder(out)  # FolderInUse first: another batch there is the news
    try:
        return _plan_locked(config, out, existing, lock)
    except BaseException:
        lock.release()
        raise


def _plan_locked(config: BatchConfig, out: Path, existing: str, lock: FolderLock) -> BatchPlan:
    """:func:`prepare_batch`'s checks made while holding the folder's lock."""
    if existing == "refuse":
        rd.refuse_non_empty(out)
    described = describe_object_and_defaults(config.settings, config.criteria)  # ValueError: a
    # bad object, or a user's agent that does not build
    cfg = _config_json(config, out, described)
    jobs = make_jobs(config, out)
    kept: list[dict] = []
    if existing == "resume" and not rd.is_empty(out):
        old = rd.read_config(out)
        rd.check_same_configuration(out, old, cfg)
        kept = rd.complete_episodes(out / "results.csv", config.settings.touches)
        cfg["resume_dropped_rows"] = rd.read_complete_rows(out / "results.csv")[1]
        cfg["started_utc"] = old.get("started_utc", cfg["started_utc"])
        cfg["resumed_utc"] = [*old.get("resumed_utc", []), _now()]
        done = {(r["criterion"], int(r["run"])) for r in kept}
    else:
        done = set()
    resuming = existing == "resume"  # only a resume keeps videos already there (overwrite: none)
    todo = [
        j
        for j in jobs
        if not (
            resuming and Path(j.video).is_file()
            if j.video
            else (j.spec.criterion, j.spec.run) in done
        )
    ]
    diameter = cfg["object_diameter_m"]
    return BatchPlan(config, out, existing, todo, len(jobs), kept, cfg, diameter, lock)


def _finish(plan: BatchPlan, stream: rd.CsvStream, ran: int, wall: float, report: bool) -> int:
    """Sort the CSV, complete config.json, write the report; returns the episodes now done."""
    n_rows = stream.sort(plan.config.criteria)
    episodes = _episodes_on_disk(plan) if ran < len(plan.jobs) else plan.total
    cfg = plan.cfg | {"episodes": episodes, "wall_s": round(wall, 2)}
    interrupted = episodes < plan.total
    cfg.update(finished=not interrupted, **({"interrupted": True} if interrupted else {}))
    rd.write_json_atomic(plan.out / "config.json", cfg)
    if report and n_rows:
        from agents.harness.report import write_report

        note = f"Interrupted: {episodes} of {plan.total} episodes finished." if interrupted else ""
        s, cfg = plan.config.settings, plan.cfg
        metric, task = cfg["success_metric"], cfg["task"]
        write_report(plan.out, plan.diameter, s.n_random_touches, s.preset, note, metric, task)
    return episodes


def _episodes_on_disk(plan: BatchPlan) -> int:
    """Episodes of the batch whose outputs are whole on disk (what a resume would skip): a
    numbers episode with every touch in ``results.csv``, a video episode with its mp4. Counted
    from the files, not from the loop, so that an interrupt landing between an episode's write
    and its count cannot make ``config.json`` disagree with ``results.csv``."""
    csv_path = plan.out / "results.csv"
    complete = rd.complete_episodes(csv_path, plan.config.settings.touches)
    done = {(r["criterion"], int(r["run"])) for r in complete}
    jobs = make_jobs(plan.config, plan.out)
    return sum(
        Path(j.video).is_file() if j.video else (j.spec.criterion, j.spec.run) in done for j in jobs
    )


def _prefetch_report_modules() -> None:
    """Import the report's libraries (scipy.stats, matplotlib: ~1 s) in a daemon thread while
    the workers run the episodes, so that the report at the end does not wait for them."""

    def load() -> None:
        try:
            import matplotlib.pyplot  # noqa: F401

            import agents.harness.report  # noqa: F401
        except Exception:  # noqa: BLE001, S110  (the report imports them again and raises there)
            pass

    threading.Thread(target=load, name="report-imports", daemon=True).start()


def execute_batch(
    plan: BatchPlan, progress: Callable[[int, int, Job], None] | None = None, report: bool = True
) -> BatchResult:
    """Run a :func:`prepare_batch` plan: write config.json, stream the rows, then the report;
    the folder's lock is released at the end, however it ends.

    Args:
        plan: the checked batch.
        progress: called in this process as ``progress(done, total, job)`` after each episode
            (``total``: the episodes this call runs). An exception it raises stops the batch;
            ``results.csv`` keeps the finished episodes.
        report: also write ``summary.md`` and the plots at the end.

    Raises :class:`OutputError` when an output cannot be written (a full disk): the rows written
    before are kept, whole.
    """
    try:
        return _execute(plan, progress, report)
    finally:
        plan.release()


def _execute(plan: BatchPlan, progress, report: bool) -> BatchResult:
    start = time.perf_counter()
    out, config = plan.out, plan.config
    if plan.existing == "overwrite":
        rd.remove_outputs(out)
    out.mkdir(parents=True, exist_ok=True)
    if config.videos:
        (out / "videos").mkdir(exist_ok=True)
    rd.write_json_atomic(out / "config.json", plan.cfg)
    stream = rd.CsvStream(out / "results.csv", plan.kept)
    ran = 0
    if report and plan.jobs and config.backend != "serial":
        _prefetch_report_modules()
    try:
        if plan.jobs:  # closing(): an exception here cancels the episodes not yet started
            with closing(RUNNERS[config.backend](plan.jobs, config)) as results:
                for job, rows in results:
                    stream.write(rows)
                    ran += 1
                    if progress is not None:
                        progress(ran, len(plan.jobs), job)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM as Terminated
        stream.close()
        _finish(plan, stream, ran, time.perf_counter() - start, report)
        raise
    finally:
        stream.close()
    wall = time.perf_counter() - start
    episodes = _finish(plan, stream, ran, wall, report)
    videos = [Path(j.video) for j in make_jobs(config, out) if j.video is not None]
    return BatchResult(out, out / "results.csv", out / "config.json", videos, episodes, wall, ran)


def run_batch(
    config: BatchConfig,
    out_dir: str | Path,
    progress: Callable[[int, int, Job], None] | None = None,
    report: bool = True,
    existing: str = "refuse",
) -> BatchResult:
    """Run the batch of ``config`` into ``out_dir``: :func:`prepare_batch` (``existing``) then
    :func:`execute_batch` (``progress``, ``report``); see the module docstring."""
    return execute_batch(prepare_batch(config, out_dir, existing), progress, report)
