"""scripts/rollouts.py --report-only (agents/harness/rereport.py): the reports of a finished batch
written again from its files, equal to what the batch wrote; bad folders refused."""

from __future__ import annotations

import json

import pytest
from test_cli import TINY_ARGS, assert_usage_error, run_cli


@pytest.fixture(scope="module")
def objects_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("objects") / "two"
    proc = run_cli([*TINY_ARGS, "--object", "bunny,block", "--out", str(out)], out.parent)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out


def _texts(out):
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*.md"))}


@pytest.mark.slow
def test_report_only_writes_the_same_reports_again(objects_run, tmp_path):
    before = _texts(objects_run)
    assert set(before) == {"summary.md", "bunny/summary.md", "block/summary.md"}
    csv_before = (objects_run / "bunny" / "results.csv").read_bytes()
    for name in before:
        (objects_run / name).unlink()
    again = ["--object", "bunny,block", "--out", str(objects_run), "--report-only"]
    proc = run_cli(again, tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert _texts(objects_run) == before
    assert (objects_run / "bunny" / "results.csv").read_bytes() == csv_before
    assert "## All objects pooled" in proc.stdout
    one = run_cli(["--out", str(objects_run / "block"), "--report-only"], tmp_path)
    assert one.returncode == 0 and _texts(objects_run) == before


@pytest.mark.slow
def test_report_only_refuses_a_missing_or_unfinished_batch(objects_run, tmp_path):
    two = ["--object", "bunny,mug", "--out", str(objects_run), "--report-only"]
    missing = run_cli(two, tmp_path)
    assert_usage_error(missing, "mug", "results.csv")
    cfg = json.loads((objects_run / "block" / "config.json").read_text())
    unfinished = tmp_path / "block"
    unfinished.mkdir()
    (unfinished / "results.csv").write_bytes((objects_run / "block" / "results.csv").read_bytes())
    (unfinished / "config.json").write_text(json.dumps(cfg | {"finished": False}))
    proc = run_cli(["--out", str(unfinished), "--report-only"], tmp_path)
    assert_usage_error(proc, "not finished", "--resume")
    assert not (unfinished / "summary.md").exists()
