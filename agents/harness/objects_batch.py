"""Batches of several objects: one :mod:`agents.harness.batch` batch per object, into
``out/<name>/``, then ``out/summary.md`` with every object's answer table.

The folder ``out`` is locked (:mod:`agents.harness.folder_lock`) for the whole call, and each
object's folder by its own batch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from agents.harness import results_dir as rd
from agents.harness.batch import (
    BatchConfig,
    BatchPlan,
    BatchResult,
    Job,
    execute_batch,
    prepare_batch,
)
from agents.harness.folder_lock import FolderLock, lock_folder


@dataclass
class ObjectsPlan:
    """Checked batches of :func:`run_objects`: one plan per object folder ``out/<name>``."""

    out: Path
    names: list[str]
    plans: list[BatchPlan]
    existing: str
    lock: FolderLock | None = None

    def release(self) -> None:
        """Free every folder of the plan without running it (:meth:`BatchPlan.release`)."""
        for p in self.plans:
            p.release()
        if self.lock is not None:
            self.lock.release()


def folder_names(objects: list[str]) -> list[str]:
    """The folder of each object under a several-object run: a mesh path's stem, a YCB object's
    name, a bundled object's own name; ValueError if none or two share a folder."""
    names = [Path(o).stem if ("/" in o or "." in o) else o.split(":")[-1] for o in objects]
    if not objects or len(set(names)) != len(names):
        raise ValueError(f"objects must be distinct names or paths, got {objects}")
    return names


def prepare_objects(
    config: BatchConfig, objects: list[str], out_dir: str | Path, existing: str = "refuse"
) -> ObjectsPlan:
    """:func:`prepare_batch` for each object, into ``out_dir/<name>/``; ``existing`` applies to
    ``out_dir`` (refuse it if not empty) and to each object folder (resume, overwrite)."""
    rd.check_existing(existing)
    names = folder_names(objects)
    out = Path(out_dir).resolve()
    rd.check_writable(out)
    configs = [replace(config, settings=replace(config.settings, object=o)) for o in objects]
    plan = ObjectsPlan(out, names, [], existing, lock_folder(out))
    try:
        if existing == "refuse":
            rd.refuse_non_empty(out)
        for c, n in zip(configs, names, strict=True):
            plan.plans.append(prepare_batch(c, out / n, existing))
    except BaseException:
        plan.release()
        raise
    return plan


def execute_objects(
    plan: ObjectsPlan, progress: Callable[[int, int, Job], None] | None = None
) -> list[BatchResult]:
    """Run an :func:`prepare_objects` plan, then write ``out/summary.md`` (every object's answer
    table and the objects pooled, :func:`agents.harness.objects_summary.objects_markdown`).
    Overwrite also removes the batch folders of objects no longer run."""
    try:
        return _execute(plan, progress)
    finally:
        plan.release()


def _execute(plan: ObjectsPlan, progress) -> list[BatchResult]:
    from agents.harness.objects_summary import write_objects_summary
    from agents.harness.results import load_results

    if plan.existing == "overwrite":
        rd.remove_outputs(plan.out)
        for folder in rd.batch_folders(plan.out):
            if folder.name not in plan.names:
                rd.remove_batch_folder(folder)
    results = [execute_batch(p, progress) for p in plan.plans]
    tables = {n: load_results(r.csv_path) for n, r in zip(plan.names, results, strict=True)}
    metrics = {n: p.cfg["success_metric"] for n, p in zip(plan.names, plan.plans, strict=True)}
    write_objects_summary(plan.out, tables, metrics)
    return results


def run_objects(
    config: BatchConfig,
    objects: list[str],
    out_dir: str | Path,
    progress: Callable[[int, int, Job], None] | None = None,
    existing: str = "refuse",
) -> list[BatchResult]:
    """:func:`run_batch` of ``config`` once per object (the same seeds), into ``out_dir/<name>/``,
    then ``out_dir/summary.md``: the answer table of every object and the objects pooled
    (:func:`agents.harness.objects_summary.objects_markdown`). Every object is checked before any
    runs.

    Args:
        config: the batch; its ``settings.object`` is replaced by each of ``objects``.
        objects: bundled names, ``ycb:<name>`` or mesh paths (distinct); a path's folder is
            named by its stem, a YCB object's by its name.
        out_dir, progress, existing: as for :func:`run_batch`.
    """
    return execute_objects(prepare_objects(config, objects, out_dir, existing), progress)
