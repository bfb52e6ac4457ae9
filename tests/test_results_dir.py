"""Results are not lost: a non-empty folder is refused, overwritten or resumed; Ctrl-C and a dead
worker keep the finished rows; a resumed batch ends with the rows of an uninterrupted one."""

import csv
import json
import multiprocessing
import os
import signal

import pytest
from _rows import assert_rows_close

from agents.harness.backends import WorkerDied
from agents.harness.batch import BatchConfig, run_batch
from agents.harness.objects_batch import run_objects
from agents.harness.rollout import CSV_COLUMNS, RolloutSettings

pytestmark = pytest.mark.slow

TINY = RolloutSettings(touches=5, candidates=40)
TIMING = ("decide_ms", "update_ms")
CONFIG = BatchConfig(criteria=("kl", "random"), runs=2, videos=0, backend="serial", settings=TINY)


def rows_of(folder):
    with open(folder / "results.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CSV_COLUMNS
        return [{k: v for k, v in r.items() if k not in TIMING} for r in reader]


def stop_after(n):
    def progress(done, total, job):
        if done == n:
            raise KeyboardInterrupt

    return progress


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted batch."""
    out = tmp_path_factory.mktemp("reference")
    run_batch(CONFIG, out, report=False)
    return rows_of(out)


def test_non_empty_folder_is_refused_untouched(tmp_path):
    (tmp_path / "results.csv").write_text("precious\n")
    with pytest.raises(ValueError, match="not empty.*results.csv"):
        run_batch(CONFIG, tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["results.csv"]
    assert (tmp_path / "results.csv").read_text() == "precious\n"
    with pytest.raises(ValueError, match="existing must be one of"):
        run_batch(CONFIG, tmp_path, existing="append")


def test_overwrite_replaces_outputs_and_stale_videos(tmp_path, reference):
    (tmp_path / "videos").mkdir()
    (tmp_path / "videos" / "kl_run5.mp4").write_bytes(b"stale")
    (tmp_path / "results.csv").write_text("stale\n")
    (tmp_path / "notes.txt").write_text("mine")
    run_batch(CONFIG, tmp_path, existing="overwrite")
    assert rows_of(tmp_path) == reference
    assert not (tmp_path / "videos").exists()  # the stale video and its empty folder are gone
    assert (tmp_path / "notes.txt").read_text() == "mine"  # not a batch output: left alone
    assert not list(tmp_path.rglob(".*.tmp*"))  # atomic writes leave no temporary file
    assert json.loads((tmp_path / "config.json").read_text())["finished"] is True


def test_overwrite_renders_the_videos_again(tmp_path):
    """A video already in the folder is stale under --overwrite: it is rendered again."""
    from _gl import gl_backend_error

    if (err := gl_backend_error()) is not None:
        pytest.skip(f"no GL backend for offscreen rendering: {err}")
    config = BatchConfig(criteria=("kl",), runs=1, videos=1, backend="serial", settings=TINY)
    (tmp_path / "videos").mkdir()
    (tmp_path / "videos" / "kl_run0.mp4").write_bytes(b"stale")
    result = run_batch(config, tmp_path, existing="overwrite", report=False)
    assert result.ran == 2  # the number episode and the video
    assert (tmp_path / "videos" / "kl_run0.mp4").read_bytes()[4:8] == b"ftyp"  # an mp4 again


def test_ctrl_c_keeps_rows_writes_summary_and_resume_finishes(tmp_path, reference):
    with pytest.raises(KeyboardInterrupt):
        run_batch(CONFIG, tmp_path, progress=stop_after(3))
    assert len(rows_of(tmp_path)) == 3 * TINY.touches
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["finished"] is False and cfg["interrupted"] is True and cfg["episodes"] == 3
    assert "Interrupted: 3 of 4 episodes finished." in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "plots" / "adi_boxplots.png").is_file()

    with pytest.raises(ValueError, match="not empty"):
        run_batch(CONFIG, tmp_path)
    seen = []
    result = run_batch(
        CONFIG, tmp_path, progress=lambda d, t, j: seen.append((d, t, j)), existing="resume"
    )
    assert [(d, t, j.spec.criterion, j.spec.run) for d, t, j in seen] == [(1, 1, "random", 1)]
    assert result.episodes == 4 and result.ran == 1
    assert rows_of(tmp_path) == reference
    cfg2 = json.loads((tmp_path / "config.json").read_text())
    assert cfg2["finished"] is True and "interrupted" not in cfg2
    assert cfg2["started_utc"] == cfg["started_utc"] and len(cfg2["resumed_utc"]) == 1
    assert "Interrupted" not in (tmp_path / "summary.md").read_text()
    again = run_batch(CONFIG, tmp_path, existing="resume")  # nothing left: only the report
    assert again.ran == 0 and rows_of(tmp_path) == reference


@pytest.mark.parametrize("when", ["after the write", "inside the write"])
def test_an_interrupt_next_to_a_write_leaves_config_and_rows_agreeing(tmp_path, monkeypatch, when):
    """SIGTERM to a process group can land between an episode's rows reaching the file and the
    loop counting it (seen in CI), or inside the write: config.json's episodes count what is on
    disk, and a write cut by the signal leaves no torn row."""
    from agents.harness import results_dir

    write, write_all, episodes, torn = results_dir.CsvStream.write, results_dir._write_all, [], []

    def episode_write(stream, rows):
        episodes.append(1)
        write(stream, rows)
        if len(episodes) == 2:
            raise KeyboardInterrupt  # after the rows, before the loop counts the episode

    def torn_write(fd, data):
        if len(episodes) == 2 and not torn:
            torn.append(1)
            write_all(fd, data[: len(data) // 2])  # half the episode's rows, then the signal
            raise KeyboardInterrupt
        write_all(fd, data)

    monkeypatch.setattr(results_dir.CsvStream, "write", episode_write)
    if when == "inside the write":
        monkeypatch.setattr(results_dir, "_write_all", torn_write)
    with pytest.raises(KeyboardInterrupt):
        run_batch(CONFIG, tmp_path, report=False)
    kept = 2 if when == "after the write" else 1
    assert len(rows_of(tmp_path)) == kept * TINY.touches
    assert (tmp_path / "results.csv").read_text().endswith("\n")
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["episodes"] == kept and cfg["interrupted"] is True


def test_resume_reruns_an_episode_cut_short_on_another_backend(tmp_path, reference):
    run_batch(CONFIG, tmp_path, report=False)
    with open(tmp_path / "results.csv") as f:
        lines = f.readlines()
    cut = lines[: 1 + 2 * TINY.touches + 2]  # header, 2 episodes, 2 rows of the third
    cut[-1] = cut[-1][:10]  # and a line torn mid-write
    (tmp_path / "results.csv").write_text("".join(cut))
    cfg = json.loads((tmp_path / "config.json").read_text())
    (tmp_path / "config.json").write_text(json.dumps(cfg | {"finished": False}))
    other = BatchConfig(**{**CONFIG.__dict__, "backend": "process", "workers": 1})
    result = run_batch(other, tmp_path, report=False, existing="resume")
    assert result.ran == 2
    assert_rows_close(rows_of(tmp_path), reference)  # the resumed rows come from a worker process


@pytest.mark.parametrize("keep", ["inside a number", "after a comma"])
def test_resume_redoes_a_torn_last_row(tmp_path, reference, keep):
    """A full disk cut the last line of a finished episode (issue: '...,92' for 92.779, kept
    as 92; or '...,' that no resume could parse): the line has no newline, so it does not count,
    its episode runs again, the rows equal an uninterrupted run's, and config.json says so."""
    run_batch(CONFIG, tmp_path, report=False)
    with open(tmp_path / "results.csv") as f:
        lines = f.readlines()
    last = lines[2 * TINY.touches].rstrip("\n")  # the last row of the second episode
    cut = last[: last.rindex(",") + (3 if keep == "inside a number" else 1)]
    (tmp_path / "results.csv").write_text("".join(lines[: 2 * TINY.touches]) + cut)
    cfg = json.loads((tmp_path / "config.json").read_text())
    (tmp_path / "config.json").write_text(json.dumps(cfg | {"finished": False}))
    result = run_batch(CONFIG, tmp_path, report=False, existing="resume")
    assert result.ran == 3  # the torn episode and the two never written
    assert_rows_close(rows_of(tmp_path), reference)
    assert json.loads((tmp_path / "config.json").read_text())["resume_dropped_rows"] == 1


def test_resume_with_another_configuration_is_refused(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_batch(CONFIG, tmp_path, progress=stop_after(1))
    before = (tmp_path / "results.csv").read_bytes(), (tmp_path / "config.json").read_bytes()
    more = BatchConfig(**{**CONFIG.__dict__, "runs": 3})
    with pytest.raises(ValueError, match=r"configuration differs in run_seeds, runs"):
        run_batch(more, tmp_path, existing="resume")
    noisier = BatchConfig(
        **{
            **CONFIG.__dict__,
            "settings": RolloutSettings(touches=5, candidates=40, noise_std=0.002),
        }
    )
    with pytest.raises(ValueError, match="env_kwargs.*settings"):
        run_batch(noisier, tmp_path, existing="resume")
    after = (tmp_path / "results.csv").read_bytes(), (tmp_path / "config.json").read_bytes()
    assert after == before
    (tmp_path / "config.json").unlink()
    with pytest.raises(ValueError, match="no readable config.json"):
        run_batch(CONFIG, tmp_path, existing="resume")


def test_dead_worker_is_named_and_finished_rows_are_kept(tmp_path, reference):
    config = BatchConfig(**{**CONFIG.__dict__, "backend": "process", "workers": 1})

    def kill_worker(done, total, job):
        if done == 1:  # kl run 0 is in; the worker already has the next one, random run 0
            (worker,) = multiprocessing.active_children()
            os.kill(worker.pid, signal.SIGKILL)

    with pytest.raises(WorkerDied, match=r"episode random run 0 \(seed \d+\).*exit code -9"):
        run_batch(config, tmp_path, progress=kill_worker)
    kept = [r for r in reference if (r["criterion"], r["run"]) == ("kl", "0")]
    assert_rows_close(rows_of(tmp_path), kept)  # rows of a worker process
    assert not multiprocessing.active_children()
    run_batch(config, tmp_path, existing="resume", report=False)
    assert_rows_close(rows_of(tmp_path), reference)


def test_objects_follow_the_same_rules(tmp_path):
    config = BatchConfig(criteria=("random",), runs=2, videos=0, backend="serial", settings=TINY)
    with pytest.raises(ValueError, match="object="):  # every object is checked before any runs
        run_objects(config, ["block", "nope"], tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
    out = tmp_path / "objects"
    with pytest.raises(KeyboardInterrupt):
        run_objects(config, ["block", "bracket"], out, progress=stop_after(1))
    with pytest.raises(ValueError, match="not empty"):
        run_objects(config, ["block", "bracket"], out)
    results = run_objects(config, ["block", "bracket"], out, existing="resume")
    assert [r.ran for r in results] == [1, 2]
    assert "## block" in (out / "summary.md").read_text()
    reference = tmp_path / "reference"
    run_objects(config, ["block", "bracket"], reference)
    for name in ("block", "bracket"):
        assert rows_of(out / name) == rows_of(reference / name)
    run_objects(config, ["block"], out, existing="overwrite")
    assert not (out / "bracket").exists()  # a folder of the previous batch, not of this one
    assert "bracket" not in (out / "summary.md").read_text()


@pytest.mark.slow
def test_resume_refuses_a_folder_whose_object_changed(tmp_path, monkeypatch):
    """The same path, another object (a box turned 90 deg): --resume would mix two objects' runs;
    the configuration holds the object's content hash, so it refuses, naming it."""
    import numpy as np
    import trimesh

    from agents.harness.batch import prepare_batch

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # the asset cache, under tmp
    part = tmp_path / "part.obj"
    box = trimesh.creation.box((0.12, 0.06, 0.04))
    box.export(part)
    settings = RolloutSettings(object=str(part), touches=2, candidates=20, n_metric_points=100)
    config = BatchConfig(criteria=("prior",), runs=1, videos=0, workers=1, settings=settings)
    run_batch(config, tmp_path / "out")
    box.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1]))
    box.export(part)
    with pytest.raises(ValueError, match="object_sha256"):
        prepare_batch(config, tmp_path / "out", existing="resume")
