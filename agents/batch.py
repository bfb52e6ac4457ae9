"""Batch rollouts: criteria x runs paired episodes on a process pool, streamed to ``results.csv``.

:func:`run_batch` builds the job list (:func:`make_jobs`: run-major, so an interrupted batch holds
complete pairs of criteria first; video episodes last), runs it on a backend and writes, under the
output folder,

- ``config.json``: every setting, the per-run seeds, package versions, git revision, machine
  (written first, completed with the wall time at the end);
- ``results.csv``: one row per episode x touch (:data:`agents.rollout.CSV_COLUMNS`), appended and
  flushed as each episode finishes, so an interrupted batch keeps what finished; sorted by
  (criterion, run, touch) once every episode is in;
- ``videos/{criterion}_run{r}.mp4`` for runs 0..K-1 (extra episodes with the same seeds);
- ``summary.md`` and ``plots/`` (:func:`agents.report.write_report`).

Backends: ``"process"`` (default) is a ``concurrent.futures.ProcessPoolExecutor`` whose workers are
started with ``spawn`` (a forked child of a process that rendered through EGL hangs); each worker
builds its env once and reuses it. ``"ray"`` runs the same jobs on Ray actors (optional extra
``tactilepose[ray]``, imported only when chosen). ``"serial"`` runs in this process (debugging,
tests).
"""

from __future__ import annotations

import csv
import json
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import closing
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from agents.provenance import describe_object_and_defaults, git_revision, machine, package_versions
from agents.rollout import (
    CRITERIA,
    CSV_COLUMNS,
    METRIC_POINTS_SEED,
    EpisodeRunner,
    EpisodeSpec,
    RolloutSettings,
    run_seed,
)

BACKENDS = ("process", "ray", "serial")


def default_workers() -> int:
    """2 worker processes, fewer on a machine with fewer CPUs."""
    return max(1, min(2, os.cpu_count() or 1))


@dataclass(frozen=True)
class BatchConfig:
    """A batch: ``criteria`` x ``runs`` episodes plus ``videos`` video episodes per criterion of
    ``video_criteria`` (None: every criterion)."""

    criteria: tuple[str, ...] = CRITERIA
    runs: int = 6
    seed: int = 0
    workers: int = field(default_factory=default_workers)
    backend: str = "process"
    videos: int = 1
    settings: RolloutSettings = field(default_factory=RolloutSettings)
    video_criteria: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        crits = tuple(self.criteria)
        object.__setattr__(self, "criteria", crits)
        bad = [c for c in crits if c not in CRITERIA]
        if not crits or bad or len(set(crits)) != len(crits):
            raise ValueError(f"criteria must be distinct names from {CRITERIA}, got {crits}")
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

    def to_dict(self) -> dict:
        return {
            "criteria": list(self.criteria),
            "runs": self.runs,
            "seed": self.seed,
            "workers": self.workers,
            "backend": self.backend,
            "videos": self.videos,
            "video_criteria": list(self.video_criteria or self.criteria),
            "settings": self.settings.to_dict(),
        }


@dataclass(frozen=True)
class Job:
    """One episode to run; ``video`` is the mp4 path for a video episode, else None (numbers)."""

    spec: EpisodeSpec
    video: str | None = None


@dataclass
class BatchResult:
    """What :func:`run_batch` wrote: paths, the episode count and the wall time (s)."""

    out_dir: Path
    csv_path: Path
    config_path: Path
    videos: list[Path]
    episodes: int
    wall_s: float


def make_jobs(config: BatchConfig, out_dir: str | Path) -> list[Job]:
    """Run-major number episodes, then ``config.videos`` video episodes per criterion."""
    video_dir = Path(out_dir) / "videos"
    seeds = [run_seed(config.seed, r) for r in range(config.runs)]
    jobs = [Job(EpisodeSpec(c, r, seeds[r])) for r in range(config.runs) for c in config.criteria]
    jobs += [
        Job(EpisodeSpec(c, r, seeds[r]), str(video_dir / f"{c}_run{r}.mp4"))
        for r in range(config.videos)
        for c in (config.video_criteria or config.criteria)
    ]
    return jobs


class JobRunner:
    """Runs jobs in one process; builds the headless and (lazily) the rendering env once each."""

    def __init__(self, settings: RolloutSettings) -> None:
        self.settings = settings
        self._runners: dict[bool, EpisodeRunner] = {}

    def runner(self, render: bool) -> EpisodeRunner:
        if render not in self._runners:
            self._runners[render] = EpisodeRunner(self.settings, render=render)
        return self._runners[render]

    def run(self, job: Job) -> tuple[Job, list[dict]]:
        """Numbers job -> its rows; video job -> writes the mp4 and returns no rows."""
        if job.video is None:
            return job, self.runner(False).run(job.spec)
        from agents.video import record_episode

        record_episode(self.runner(True), job.spec, job.video)
        return job, []

    def close(self) -> None:
        for r in self._runners.values():
            r.close()
        self._runners.clear()


_WORKER: JobRunner | None = None


def _single_threaded_gl() -> None:
    """One rasterizer thread per worker: the workers already use the cores.

    Mesa's software rasterizer (llvmpipe, what EGL gives on a machine without a GPU) otherwise
    starts a thread per core in every worker; on 2 cores two rendering workers then ran 20 %
    slower than with one thread each. Ignored by GPU drivers; an explicit setting wins.
    """
    os.environ.setdefault("LP_NUM_THREADS", "1")


def _init_worker(settings: RolloutSettings) -> None:
    global _WORKER
    _single_threaded_gl()
    _WORKER = JobRunner(settings)


class _RayJobRunner(JobRunner):
    def __init__(self, settings: RolloutSettings) -> None:
        _single_threaded_gl()
        super().__init__(settings)


def _run_in_worker(job: Job) -> tuple[Job, list[dict]]:
    assert _WORKER is not None, "worker not initialised"
    return _WORKER.run(job)


def _serial(jobs: list[Job], config: BatchConfig) -> Iterator[tuple[Job, list[dict]]]:
    runner = JobRunner(config.settings)
    try:
        for job in jobs:
            yield runner.run(job)
    finally:
        runner.close()


def _process(jobs: list[Job], config: BatchConfig) -> Iterator[tuple[Job, list[dict]]]:
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=min(config.workers, len(jobs)),
        mp_context=ctx,
        initializer=_init_worker,
        initargs=(config.settings,),
    )
    finished, pending = False, set()
    try:
        pending = {pool.submit(_run_in_worker, job) for job in jobs}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
        finished = True
    finally:
        if not finished:  # interrupted or failed: drop the queue, stop the running episodes now
            for fut in pending:
                fut.cancel()
            for proc in list((pool._processes or {}).values()):  # no public API before 3.14
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def _ray(jobs: list[Job], config: BatchConfig) -> Iterator[tuple[Job, list[dict]]]:
    try:
        import ray
        from ray.util import ActorPool
    except ImportError as err:
        raise ImportError(
            "backend='ray' needs Ray, an optional dependency: pip install 'tactilepose[ray]' "
            "(or use backend='process')"
        ) from err
    if not ray.is_initialized():
        ray.init(num_cpus=config.workers, include_dashboard=False, log_to_driver=False)
    actor = ray.remote(num_cpus=1)(_RayJobRunner)
    actors = [actor.remote(config.settings) for _ in range(min(config.workers, len(jobs)))]
    yield from ActorPool(actors).map_unordered(lambda a, job: a.run.remote(job), jobs)


class CsvStream:
    """``results.csv`` written row by row: header first, each episode's rows flushed at once."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file = path.open("w", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=CSV_COLUMNS)
        self._writer.writeheader()
        self._file.flush()

    def write(self, rows: Iterable[dict]) -> None:
        self._writer.writerows(rows)
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def sort(self, criteria: tuple[str, ...]) -> None:
        """Rewrite the file sorted by (criterion in ``criteria`` order, run, touch), atomically."""
        with self.path.open(newline="") as f:
            rows = list(csv.DictReader(f))
        order = {c: i for i, c in enumerate(criteria)}
        rows.sort(key=lambda r: (order[r["criterion"]], int(r["run"]), int(r["touch"])))
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.path)


def run_batch(
    config: BatchConfig,
    out_dir: str | Path,
    progress: Callable[[int, int, Job], None] | None = None,
    report: bool = True,
) -> BatchResult:
    """Run the batch of ``config`` and write its outputs under ``out_dir`` (see module docstring).

    Args:
        config: the batch.
        out_dir: output folder (created; existing results.csv / config.json are overwritten).
        progress: called in this process as ``progress(done, total, job)`` after each episode.
            An exception it raises stops the batch; ``results.csv`` keeps the finished episodes.
        report: also write ``summary.md`` and the plots at the end.
    """
    start = time.perf_counter()
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    jobs = make_jobs(config, out)
    if config.videos:
        (out / "videos").mkdir(exist_ok=True)
    described = describe_object_and_defaults(config.settings)
    diameter = described["object_diameter_m"]
    cfg = {
        **config.to_dict(),
        "out": str(out),
        "run_seeds": [run_seed(config.seed, r) for r in range(config.runs)],
        "metric_points_seed": METRIC_POINTS_SEED,
        **described,
        "csv_columns": list(CSV_COLUMNS),
        "packages": package_versions(),
        "git": git_revision(),
        "machine": machine(),
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "finished": False,
    }
    config_path = out / "config.json"
    config_path.write_text(json.dumps(cfg, indent=2, default=repr) + "\n")

    backend = {"process": _process, "ray": _ray, "serial": _serial}[config.backend]
    stream = CsvStream(out / "results.csv")
    done = 0
    try:
        # closing(): an exception here (e.g. from progress) cancels the episodes not yet started
        with closing(backend(jobs, config)) as results:
            for job, rows in results:
                stream.write(rows)
                done += 1
                if progress is not None:
                    progress(done, len(jobs), job)
    finally:
        stream.close()
    stream.sort(config.criteria)

    wall = time.perf_counter() - start
    cfg.update(finished=True, episodes=done, wall_s=round(wall, 2))
    config_path.write_text(json.dumps(cfg, indent=2, default=repr) + "\n")
    if report:
        from agents.report import write_report

        write_report(out, diameter, config.settings.n_random_touches, config.settings.preset)
    videos = [Path(j.video) for j in jobs if j.video is not None]
    return BatchResult(out, out / "results.csv", config_path, videos, done, wall)


def run_objects(
    config: BatchConfig,
    objects: list[str],
    out_dir: str | Path,
    progress: Callable[[int, int, Job], None] | None = None,
) -> list[BatchResult]:
    """:func:`run_batch` of ``config`` once per object (the same seeds), into ``out_dir/<name>/``,
    then ``out_dir/summary.md``: the answer table of every object
    (:func:`agents.comparison.objects_markdown`).

    Args:
        config: the batch; its ``settings.object`` is replaced by each of ``objects``.
        objects: bundled names or mesh paths (distinct); a path's folder is named by its stem.
        out_dir, progress: as for :func:`run_batch`.
    """
    from dataclasses import replace

    from agents.comparison import objects_markdown
    from agents.report import LABELS, load_results

    names = [Path(o).stem if ("/" in o or "." in o) else o for o in objects]
    if not objects or len(set(names)) != len(names):
        raise ValueError(f"objects must be distinct names or paths, got {objects}")
    configs = [replace(config, settings=replace(config.settings, object=o)) for o in objects]
    out = Path(out_dir).resolve()
    results = [run_batch(c, out / n, progress) for c, n in zip(configs, names, strict=True)]
    tables = {n: load_results(r.csv_path) for n, r in zip(names, results, strict=True)}
    (out / "summary.md").write_text(objects_markdown(tables, LABELS))
    return results
