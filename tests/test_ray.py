"""The Ray backend: a local Ray (2 CPUs, no dashboard) started once for the module and shut down;
rows equal to the process backend's in every non-timing column (floats within
``_rows``' tolerance: other processes); chunked episodes."""

import csv
import os
import re
import signal
import time
from pathlib import Path

import pytest
from _rows import assert_rows_close

from agents.harness.backends import RAY_CHUNKS_PER_WORKER, Job, WorkerDied, ray_chunks
from agents.harness.batch import BatchConfig, run_batch
from agents.harness.rollout import EpisodeSpec, RolloutSettings

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.slow

TINY = RolloutSettings(touches=5, candidates=40)
TIMING = ("decide_ms", "update_ms")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
    assert not ray.is_initialized()


def actor_pids():
    """Pids of the processes running a batch's Ray actor (Ray titles them ray::_RayJobRunner)."""
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmdline = Path("/proc", pid, "cmdline").read_bytes()
        except OSError:
            continue
        if cmdline.startswith(b"ray::_RayJobRunner"):
            pids.append(int(pid))
    return pids


def no_actors_left(timeout_s=20.0):
    """Whether the actor processes end within ``timeout_s`` (ray.kill is asynchronous)."""
    deadline = time.monotonic() + timeout_s
    while actor_pids() and time.monotonic() < deadline:
        time.sleep(0.1)
    return not actor_pids()


def rows_of(folder):
    with open(folder / "results.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def test_chunks_keep_order_and_put_videos_alone():
    jobs = [Job(EpisodeSpec("kl", r, r)) for r in range(16)]
    jobs += [Job(EpisodeSpec("kl", 0, 0), "v.mp4")]
    chunks = ray_chunks(jobs, workers=2)
    assert [j for c in chunks for j in c] == jobs
    assert len(chunks) == 2 * RAY_CHUNKS_PER_WORKER + 1 and chunks[-1] == [jobs[-1]]
    assert len(ray_chunks(jobs[:1], workers=2)) == 1


def test_ray_rows_equal_process_rows(local_ray, tmp_path):
    config = BatchConfig(criteria=("kl", "random"), runs=3, videos=0, workers=2, settings=TINY)
    run_batch(config, tmp_path / "process", report=False)
    ray_config = BatchConfig(**{**config.__dict__, "backend": "ray"})
    seen = []
    result = run_batch(ray_config, tmp_path / "ray", progress=lambda d, t, j: seen.append(d))
    assert seen == list(range(1, 7)) and result.episodes == 6
    assert_rows_close(rows_of(tmp_path / "ray"), rows_of(tmp_path / "process"))
    assert (tmp_path / "ray" / "summary.md").is_file()
    assert local_ray.is_initialized()  # a Ray it did not start is left running
    assert no_actors_left()  # its actors are killed


@pytest.mark.skipif(not Path("/proc/self/cmdline").is_file(), reason="needs /proc to find actors")
def test_dead_ray_actor_names_its_episodes(local_ray, tmp_path):
    assert no_actors_left()
    config = BatchConfig(criteria=("kl",), runs=4, videos=0, workers=1, backend="ray",
                         settings=TINY)  # fmt: skip

    def kill_actor(done, total, job):
        if done == 1:  # chunk 1 (kl run 0) is in; the actor runs a later chunk (tiny episodes:
            (pid,) = actor_pids()  # it may have finished chunk 2 already, measured on an EPYC)
            os.kill(pid, signal.SIGKILL)

    pattern = r"episode kl run ([1-3]) \(seed \d+\): its Ray actor died"
    with pytest.raises(WorkerDied, match=pattern) as died:
        run_batch(config, tmp_path, progress=kill_actor)
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    lost = int(re.search(pattern, str(died.value)).group(1))
    assert len(rows) >= TINY.touches and len(rows) % TINY.touches == 0  # finished chunks kept
    assert {int(r["run"]) for r in rows} <= set(range(lost))  # none from the lost run on
    assert no_actors_left()
