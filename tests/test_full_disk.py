"""A full disk (issue 20, item 2): a one-line error, exit status 1, and the rows written before
kept in whole lines; ``--resume`` then finishes the batch with an uninterrupted run's rows."""

import csv
import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from agents.harness import results_dir as rd
from agents.harness.batch import BatchConfig, OutputError, run_batch
from agents.harness.rollout import CSV_COLUMNS, RolloutSettings

ROOT = Path(__file__).resolve().parents[1]
TIMING = ("decide_ms", "update_ms")
ROW = {c: "1" for c in CSV_COLUMNS} | {"criterion": "kl", "pos_err_m": "0.0123456789"}


def rows_of(folder):
    with open(folder / "results.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def disk_full_after(monkeypatch, n_bytes):
    """``rd._write_all`` writes ``n_bytes`` in all, then half of the next write and raises
    ENOSPC, as a full disk does."""
    left = [n_bytes]
    real = rd._write_all

    def write_all(fd, data):
        if len(data) > left[0]:
            os.write(fd, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        left[0] -= len(data)
        real(fd, data)

    monkeypatch.setattr(rd, "_write_all", write_all)


def test_a_failed_write_is_cut_back_to_whole_rows(tmp_path, monkeypatch):
    stream = rd.CsvStream(tmp_path / "results.csv", [ROW])
    stream.write([ROW, ROW])
    disk_full_after(monkeypatch, 0)
    with pytest.raises(OutputError, match=r"cannot write '.*results.csv': No space left"):
        stream.write([ROW, ROW])
    with pytest.raises(OutputError) as err:
        rd.write_json_atomic(tmp_path / "config.json", {"a": 1})
    assert err.value.errno == errno.ENOSPC
    stream.close()
    text = (tmp_path / "results.csv").read_text()
    assert text.endswith("\n") and len(text.splitlines()) == 1 + 3
    assert rd.read_complete_rows(tmp_path / "results.csv") == ([ROW] * 3, 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]  # no temporary file


def test_a_failed_sync_is_cut_back_and_an_interrupted_one_keeps_its_rows(tmp_path, monkeypatch):
    stream = rd.CsvStream(tmp_path / "results.csv", [ROW])
    real = os.fsync

    def fsync_raising(error):
        def fsync(fd):
            monkeypatch.setattr(rd.os, "fsync", real)  # once
            raise error

        return fsync

    monkeypatch.setattr(rd.os, "fsync", fsync_raising(OSError(errno.EIO, os.strerror(errno.EIO))))
    with pytest.raises(OutputError, match="Input/output error"):
        stream.write([ROW, ROW])
    assert rd.read_complete_rows(tmp_path / "results.csv") == ([ROW], 0)  # cut back
    monkeypatch.setattr(rd.os, "fsync", fsync_raising(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):  # Ctrl-C while the whole rows are being synced
        stream.write([ROW, ROW])
    stream.write([ROW])  # the stream goes on after them
    stream.close()
    assert rd.read_complete_rows(tmp_path / "results.csv") == ([ROW] * 4, 0)


@pytest.mark.slow
def test_a_batch_on_a_full_disk_keeps_whole_rows_and_resumes(tmp_path, monkeypatch):
    settings = RolloutSettings(touches=5, candidates=40)
    config = BatchConfig(
        criteria=("kl", "random"), runs=2, videos=0, backend="serial", settings=settings
    )
    run_batch(config, tmp_path / "reference", report=False)
    reference = rows_of(tmp_path / "reference")
    out = tmp_path / "out"
    ref = tmp_path / "reference"
    episode = len((ref / "results.csv").read_bytes()) // (2 * 2)
    fits = len((ref / "config.json").read_bytes()) + int(2.5 * episode)  # and the header
    with monkeypatch.context() as m:
        disk_full_after(m, fits)  # config.json, the header and two episodes fit
        with pytest.raises(OutputError, match="No space left"):
            run_batch(config, out)
    kept = rows_of(out)
    assert len(kept) == 2 * settings.touches
    assert all(r in reference for r in kept)  # kl and random run 0, whole (unsorted)
    assert not list(out.rglob(".*.tmp*")) and not (out / ".tactilepose.lock").exists()
    assert json.loads((out / "config.json").read_text())["finished"] is False
    run_batch(config, out, existing="resume", report=False)
    assert rows_of(out) == reference


def _tmpfs_error():
    if shutil.which("unshare") is None:
        return "no unshare"
    probe = ["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=24k tmpfs /mnt"]
    proc = subprocess.run(probe, capture_output=True, text=True)
    return proc.returncode and f"no tmpfs in a user namespace: {proc.stderr.strip()}"


@pytest.mark.slow
def test_the_cli_on_a_24_kib_tmpfs(tmp_path):
    """The issue's reproducer: --out on a 24 KiB tmpfs (mounted in a user namespace)."""
    if err := _tmpfs_error():
        pytest.skip(err)
    disk, copy = tmp_path / "disk", tmp_path / "copy"
    disk.mkdir()
    args = ["--criteria", "kl,random", "--runs", "40", "--touches", "4", "--candidates", "40"]
    args += ["--workers", "1", "--videos", "0", "--out", str(disk / "out")]
    shell = 'mount -t tmpfs -o size=24k tmpfs "$0" || exit 99; "$@"; rc=$?; cp -a "$0/out" '
    shell += f"{copy}; exit $rc"
    cmd = ["unshare", "-rm", "sh", "-c", shell, str(disk), sys.executable]
    cmd += [str(ROOT / "scripts" / "rollouts.py"), *args]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("rollouts.py: error: cannot write ") and "No space left" in last, last
    assert "--resume runs the rest once there is space" in last
    text = (copy / "results.csv").read_text()
    assert text.endswith("\n")
    rows, dropped = rd.read_complete_rows(copy / "results.csv")
    assert rows and dropped == 0 and len(rows) % 4 == 0
