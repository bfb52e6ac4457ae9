"""Where a batch's episodes run: ``serial`` (this process), ``process`` (spawned worker processes)
or ``ray`` (Ray actors on a local or an existing cluster).

Each backend is a generator ``backend(jobs, config) -> (job, rows), ...`` that yields episodes as
they finish, in any order; closing it early (an exception in the consumer, Ctrl-C) stops the
running episodes and the workers. An episode's rows never depend on the backend, the worker or the
order (:class:`agents.harness.rollout.EpisodeRunner`), so every backend gives the same rows.

- ``process``: ``workers`` processes started with ``spawn`` (a forked child of a process that
  rendered through EGL hangs), one job at a time each over a pipe, so the job each worker runs is
  known: a worker that dies raises :class:`WorkerDied` naming its episode. Workers ignore SIGINT;
  Ctrl-C reaches the main process only, which then terminates them; a worker whose main process
  is gone ends quietly at its next send.
- ``ray``: one actor per worker (``num_cpus=1``), each building its env once; one call per
  episode, :data:`RAY_IN_FLIGHT` queued per actor, so every episode streams back as it finishes
  (Ctrl-C keeps them all) and a dead actor loses only the episodes queued on it.
  Connects to ``config.ray_address`` if given, reuses an initialised Ray, or starts a local one
  with ``num_cpus=workers`` (and shuts down only what it started).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing.connection import wait as wait_any

from agents.harness.rollout import EpisodeRunner, EpisodeSpec, RolloutSettings

BACKENDS = ("process", "ray", "serial")

RAY_IN_FLIGHT = 2
"""Episodes queued on each Ray actor: one runs while the next waits, so the actor does not idle
during the driver's round trip (~1 ms per call); each comes back the moment it finishes."""


@dataclass(frozen=True)
class Job:
    """One episode to run; ``video`` is the mp4 path for a video episode, else None (numbers)."""

    spec: EpisodeSpec
    video: str | None = None

    def describe(self) -> str:
        s = self.spec
        return f"{s.criterion} run {s.run} (seed {s.seed})" + (" video" if self.video else "")


class WorkerDied(RuntimeError):
    """A worker process or actor ended (killed, crashed, out of memory) while running ``jobs``
    (one episode for ``process``, those queued on the actor for ``ray``)."""

    def __init__(self, jobs: list[Job], detail: str) -> None:
        names = ", ".join(j.describe() for j in jobs)
        what = f"episode {names}" if len(jobs) == 1 else f"one of the episodes {names}"
        super().__init__(f"a worker died while running {what}: {detail}")
        self.jobs = jobs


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
        from agents.harness.video import record_episode

        record_episode(self.runner(True), job.spec, job.video)
        return job, []

    def close(self) -> None:
        for r in self._runners.values():
            r.close()
        self._runners.clear()


def _single_threaded_gl() -> None:
    """One rasterizer thread per worker: the workers already use the cores.

    Mesa's software rasterizer (llvmpipe, what EGL gives on a machine without a GPU) otherwise
    starts a thread per core in every worker; on 2 cores two rendering workers then ran 20 %
    slower than with one thread each. Ignored by GPU drivers; an explicit setting wins.
    """
    os.environ.setdefault("LP_NUM_THREADS", "1")


def serial(jobs: list[Job], config) -> Iterator[tuple[Job, list[dict]]]:
    runner = JobRunner(config.settings)
    try:
        for job in jobs:
            yield runner.run(job)
    finally:
        runner.close()


def _worker_main(conn, settings: RolloutSettings) -> None:
    """A ``process`` worker: receives jobs (None: stop), sends ``("ok", (job, rows))`` or
    ``("error", exception, traceback text)``."""
    import traceback

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    _single_threaded_gl()
    runner = JobRunner(settings)
    try:
        while (job := conn.recv()) is not None:
            try:
                result = ("ok", runner.run(job))
            except Exception as err:  # noqa: BLE001  (sent to the main process, raised there)
                result = ("error", err, traceback.format_exc())
            conn.send(result)
    except (EOFError, OSError):  # the main process went away (killed): end quietly
        pass
    finally:
        runner.close()


class _RemoteTraceback(Exception):
    def __str__(self) -> str:
        return str(self.args[0])


def _receive(proc, conn, job: Job) -> tuple[Job, list[dict]]:
    """The result a worker sent for ``job``; WorkerDied if it ended without sending one."""
    try:
        status, *payload = conn.recv()
    except (EOFError, OSError):
        proc.join(5)
        detail = f"process {proc.pid} ended with exit code {proc.exitcode}"
        raise WorkerDied([job], detail) from None
    if status == "error":
        err, tb = payload
        where = f"in worker process {proc.pid}, episode {job.describe()}:\n{tb}"
        raise err from _RemoteTraceback(where)
    return payload[0]


def _start_workers(ctx, n: int, settings: RolloutSettings, workers: list) -> None:
    """Appends ``n`` spawned worker processes to ``workers`` as (process, the main process's end
    of its pipe), each as soon as it started (so a failed start stops those already running)."""
    for _ in range(n):
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker_main, args=(child, settings), daemon=True)
        proc.start()
        child.close()
        workers.append((proc, parent))


def _send_next(queue: deque, busy: dict, i: int, conn) -> None:
    """The next queued job (if any) to worker ``i``, recorded in ``busy``."""
    if queue:
        busy[i] = queue.popleft()
        conn.send(busy[i])


def _stop_workers(workers: list, finished: bool) -> None:
    """Idle workers of a finished batch get the stop message; otherwise (interrupted, failed)
    they are terminated now. Then every worker is joined (killed after 10 s) and its pipe closed."""
    for proc, conn in workers:
        if finished and proc.is_alive():
            conn.send(None)
        else:  # interrupted or failed: stop the running episodes now
            proc.terminate()
    for proc, conn in workers:
        proc.join(10)
        if proc.is_alive():
            proc.kill()
            proc.join()
        conn.close()


def process(jobs: list[Job], config) -> Iterator[tuple[Job, list[dict]]]:
    ctx = multiprocessing.get_context("spawn")
    queue, workers, busy = deque(jobs), [], {}
    finished = False
    try:
        _start_workers(ctx, min(config.workers, len(jobs)), config.settings, workers)
        for i, (_, conn) in enumerate(workers):
            _send_next(queue, busy, i, conn)
        while busy:
            wait_any([workers[i][1] for i in busy] + [workers[i][0].sentinel for i in busy])
            for i in list(busy):
                proc, conn = workers[i]
                if not (conn.poll() or not proc.is_alive()):
                    continue
                result = _receive(proc, conn, busy.pop(i))
                _send_next(queue, busy, i, conn)  # first, so the worker is busy while we write
                yield result
        finished = True
    finally:
        _stop_workers(workers, finished)


def import_ray():
    """``import ray``, or ImportError saying how to install it."""
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            "backend 'ray' needs Ray, an optional dependency: pip install 'tactilepose[ray]' "
            "(or use the 'process' backend)"
        ) from err
    return ray


class _RayJobRunner(JobRunner):
    def __init__(self, settings: RolloutSettings) -> None:
        _single_threaded_gl()
        super().__init__(settings)


def _init_ray(ray, config) -> bool:
    """Connects to ``config.ray_address``, reuses an initialised Ray or starts a local one with
    ``config.workers`` CPUs; True when this call started Ray (the caller shuts it down)."""
    if ray.is_initialized():
        return False
    if config.ray_address:
        ray.init(address=config.ray_address, log_to_driver=False)
    else:
        ray.init(num_cpus=config.workers, include_dashboard=False, log_to_driver=False)
    return True


def _ray_result(ray, ref, actor, job: Job, pending: dict) -> tuple[Job, list[dict]]:
    """The result of the call ``ref`` (``job`` on ``actor``): WorkerDied naming the episodes
    queued on the actor if it died, the episode's own exception if it raised."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayActorError as err:
        lost = [job, *(j for a, j in pending.values() if a is actor)]
        raise WorkerDied(lost, f"its Ray actor died ({err})") from err
    except ray.exceptions.RayTaskError as err:
        raise err.as_instanceof_cause() from None


def ray_backend(jobs: list[Job], config) -> Iterator[tuple[Job, list[dict]]]:
    ray = import_ray()
    started = _init_ray(ray, config)
    queue = deque(jobs)
    actor_cls = ray.remote(num_cpus=1)(_RayJobRunner)
    actors = [actor_cls.remote(config.settings) for _ in range(min(config.workers, len(jobs)))]
    pending: dict = {}  # ref -> (actor, job), in submission order

    def submit(actor) -> None:
        if queue:
            job = queue.popleft()
            pending[actor.run.remote(job)] = (actor, job)

    try:
        for _ in range(RAY_IN_FLIGHT):
            for actor in actors:
                submit(actor)
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            actor, job = pending.pop(ref)
            result = _ray_result(ray, ref, actor, job, pending)
            submit(actor)
            yield result
    finally:
        for actor in actors:
            ray.kill(actor)
        if started:
            ray.shutdown()


RUNNERS = {"process": process, "ray": ray_backend, "serial": serial}
"""Backend name -> generator function."""
