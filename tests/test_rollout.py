"""Episodes and batches: paired seeds, determinism, streamed results, argument checks."""

import csv
import json
import sys

import numpy as np
import pytest

from agents.harness.batch import BatchConfig, make_jobs, run_batch
from agents.harness.provenance import git_revision, package_versions
from agents.harness.rollout import (
    CSV_COLUMNS,
    EpisodeRunner,
    EpisodeSpec,
    RolloutSettings,
    agent_rng,
    run_seed,
)

TINY = RolloutSettings(touches=6, candidates=60)
TIMING = ("decide_ms", "update_ms")


class Recorder:
    """Episode hooks that keep the reset observation and every action."""

    def __init__(self):
        self.obs = self.info = None
        self.actions = []

    def on_reset(self, obs, info, agent):
        self.obs, self.info = obs, info

    def before_touch(self, touch, action, agent):
        self.actions.append(np.array(action))

    def after_touch(self, touch, obs, info, agent, row):
        pass


@pytest.fixture(scope="module")
def runner():
    r = EpisodeRunner(TINY)
    yield r
    r.close()


def test_run_seeds_are_paired_and_distinct():
    seeds = [run_seed(0, r) for r in range(50)]
    assert seeds == [run_seed(0, r) for r in range(50)]
    assert len(set(seeds)) == 50
    assert run_seed(1, 0) != run_seed(0, 0)
    a, b = agent_rng(seeds[0]).random(3), agent_rng(seeds[0]).random(3)
    assert np.array_equal(a, b)
    jobs = make_jobs(BatchConfig(criteria=("kl", "renyi", "random"), runs=3, videos=1), "out")
    by_run = {}
    for j in jobs:
        by_run.setdefault(j.spec.run, set()).add(j.spec.seed)
    assert all(len(s) == 1 for s in by_run.values())  # one seed per run, whatever the criterion
    assert [j.video is not None for j in jobs].count(True) == 3
    assert jobs[-1].video.endswith("videos/random_run0.mp4")
    some = BatchConfig(criteria=("kl", "random"), runs=2, videos=2, video_criteria=("random",))
    videos = [j.video for j in make_jobs(some, "out") if j.video is not None]
    assert [v.rsplit("/", 1)[1] for v in videos] == ["random_run0.mp4", "random_run1.mp4"]
    with pytest.raises(ValueError, match="video_criteria"):
        BatchConfig(criteria=("kl",), video_criteria=("mi",))


def test_paired_runs_share_pose_prior_and_random_touches(runner):
    seed = run_seed(7, 0)
    rec = {}
    rows = {}
    for crit in ("kl", "random"):
        rec[crit] = Recorder()
        rows[crit] = runner.run(EpisodeSpec(crit, 0, seed), rec[crit])
    kl, rnd = rec["kl"], rec["random"]
    np.testing.assert_array_equal(kl.info["object_pose"], rnd.info["object_pose"])
    np.testing.assert_array_equal(kl.obs["prior_pose"], rnd.obs["prior_pose"])
    # the random touches (same agent seed) and their noisy contacts are identical
    n = TINY.n_random_touches
    np.testing.assert_array_equal(np.array(kl.actions[:n]), np.array(rnd.actions[:n]))
    for k in range(n):
        a, b = rows["kl"][k], rows["random"][k]
        np.testing.assert_equal(  # NaN (no converged flag) equals NaN here
            {c: a[c] for c in CSV_COLUMNS[1:] if c not in TIMING},
            {c: b[c] for c in CSV_COLUMNS[1:] if c not in TIMING},
        )
    # another run is another episode
    other = Recorder()
    runner.run(EpisodeSpec("kl", 1, run_seed(7, 1)), other)
    assert not np.allclose(other.obs["prior_pose"], kl.obs["prior_pose"])


def test_episode_rows_and_determinism(runner):
    spec = EpisodeSpec("renyi", 0, run_seed(3, 0))
    a, b = runner.run(spec), runner.run(spec)
    assert len(a) == TINY.touches
    assert [r["touch"] for r in a] == list(range(1, TINY.touches + 1))
    assert all(tuple(r) == CSV_COLUMNS for r in a)
    strip = [{k: v for k, v in r.items() if k not in TIMING} for r in a]
    np.testing.assert_equal(strip, [{k: v for k, v in r.items() if k not in TIMING} for r in b])
    for r in a:
        assert r["adi_m"] <= r["add_m"] + 1e-12  # ADD-S never exceeds ADD
        assert r["pos_err_m"] >= 0 and 0 <= r["rot_err_deg"] <= 180


@pytest.mark.slow
def test_streaming_keeps_finished_episodes(tmp_path):
    config = BatchConfig(
        criteria=("kl", "random"), runs=2, videos=0, backend="serial", settings=TINY
    )

    class Stop(Exception):
        pass

    def progress(done, total, job):
        assert total == 4
        if done == 3:
            raise Stop

    with pytest.raises(Stop):
        run_batch(config, tmp_path, progress=progress)
    with open(tmp_path / "results.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CSV_COLUMNS
        rows = list(reader)
    assert len(rows) == 3 * TINY.touches
    episodes = {(r["criterion"], r["run"]) for r in rows}
    assert episodes == {("kl", "0"), ("random", "0"), ("kl", "1")}  # run-major order
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["finished"] is False and cfg["runs"] == 2
    assert not (tmp_path / "summary.md").exists()


def test_bad_batch_arguments_raise():
    with pytest.raises(ValueError, match="'nope'"):
        BatchConfig(criteria=("kl", "nope"))
    with pytest.raises(ValueError, match="videos"):
        BatchConfig(runs=2, videos=3)
    with pytest.raises(ValueError, match="backend"):
        BatchConfig(backend="threads")
    with pytest.raises(ValueError, match="touches"):
        RolloutSettings(touches=0)
    with pytest.raises(ValueError, match="noise_std"):
        RolloutSettings(noise_std=-1.0)
    with pytest.raises(ValueError, match="criterion"):
        EpisodeSpec("", 0, 1)  # any agent name (checked by the batch), not an empty one
    with pytest.raises(ValueError, match="base_seed"):
        run_seed(-1, 0)


def test_ray_backend_without_ray_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError, as if not installed
    config = BatchConfig(criteria=("kl",), runs=1, videos=0, backend="ray", settings=TINY)
    with pytest.raises(ImportError, match=r"tactilepose\[ray\]"):
        run_batch(config, tmp_path / "out")
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_provenance(tmp_path):
    versions = package_versions(("numpy", "surely-not-installed-xyz"))
    assert versions == {"numpy": np.__version__, "surely-not-installed-xyz": None}
    assert git_revision(tmp_path) == {"revision": None, "dirty": None}  # not a checkout


def test_rotation_error_is_taken_modulo_the_objects_symmetry():
    """The bottle is symmetric about its axis: its rows' rotation error is the angle between the
    true and the estimated axis, never more than the plain error (here: the prior agent)."""
    from tiqf.metrics import rotation_error_deg
    from tiqf.quaternion import pose_to_matrix

    runner = EpisodeRunner(RolloutSettings(object="bottle", touches=2, candidates=20))
    spec = EpisodeSpec("prior", 0, run_seed(0, 0))
    rows = runner.run(spec)
    obs, info = runner.env.reset(seed=spec.seed)
    runner.close()
    T_gt, T_prior = (pose_to_matrix(p) for p in (info["object_pose"], obs["prior_pose"]))
    z_gt, z_prior = T_gt[:3, 2], T_prior[:3, 2]  # the bottle's axis (object z) in the world
    axis_angle = np.degrees(np.arccos(np.clip(z_gt @ z_prior, -1.0, 1.0)))
    assert rows[-1]["rot_err_deg"] == pytest.approx(axis_angle, abs=1e-6)
    assert rows[-1]["rot_err_deg"] <= rotation_error_deg(T_gt, T_prior) + 1e-9


def test_git_revision_sees_the_whole_checkout(tmp_path):
    """A tracked file outside agents/ that changed makes the tree dirty; docs/ and README don't."""
    import subprocess

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    for path in ("envs/a.py", "docs/r.md", "README.md"):
        (tmp_path / path).parent.mkdir(exist_ok=True)
        (tmp_path / path).write_text("x\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qm", "init")
    assert git_revision(tmp_path)["dirty"] is False
    (tmp_path / "docs/r.md").write_text("y\n")
    (tmp_path / "README.md").write_text("y\n")
    assert git_revision(tmp_path)["dirty"] is False  # results and README do not count
    (tmp_path / "envs/a.py").write_text("y\n")
    assert git_revision(tmp_path)["dirty"] is True
