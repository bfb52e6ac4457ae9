"""Write a finished batch's reports again from what it wrote, running no episode.

:func:`rewrite_report` writes ``summary.md`` and the plots of one batch folder from its
``results.csv`` and ``config.json`` (:func:`agents.harness.report.write_report`, with the
diameter, the random touches, the preset, the success metric and the task the batch recorded);
:func:`rewrite_objects` does it for each object of a several-object run and then writes its
``summary.md`` (:func:`agents.harness.objects_summary.write_objects_summary`). This is for a
report whose format changed after the batch ran (``scripts/rollouts.py --report-only``): the
rows are read, never written, and the text is what the batch would write today.
"""

from __future__ import annotations

import json
from pathlib import Path

from agents.harness.results import Results


def _config(out: Path) -> dict:
    if not (out / "results.csv").is_file() or not (out / "config.json").is_file():
        raise ValueError(f"{out}: expected a batch folder holding results.csv and config.json")
    cfg = json.loads((out / "config.json").read_text())
    if not cfg.get("finished", False):
        raise ValueError(f"{out}: the batch is not finished; finish it with --resume first")
    return cfg


def rewrite_report(out_dir: str | Path) -> Results:
    """Write ``summary.md`` and ``plots/*.png`` of the finished batch in ``out_dir`` again;
    returns its :class:`Results`. ValueError if it lacks ``results.csv`` or ``config.json``, or
    is not finished."""
    out = Path(out_dir)
    return _rewrite(out, _config(out))


def _rewrite(out: Path, cfg: dict) -> Results:
    """:func:`rewrite_report` of the batch in ``out`` whose ``config.json`` is ``cfg``."""
    from agents.harness.report import write_report

    s = cfg["settings"]
    return write_report(
        out,
        cfg["object_diameter_m"],
        s["n_random_touches"],
        s["preset"],
        "",
        cfg["success_metric"],
        cfg["task"],
    )


def rewrite_objects(out_dir: str | Path, names: list[str]) -> None:
    """:func:`rewrite_report` of ``out_dir/<name>`` for each of ``names`` (in the summary's
    order), then ``out_dir/summary.md``. Every folder is checked before anything is written."""
    from agents.harness.objects_summary import write_objects_summary

    out = Path(out_dir)
    configs = {n: _config(out / n) for n in names}
    tables = {n: _rewrite(out / n, cfg) for n, cfg in configs.items()}
    metrics = {n: cfg["success_metric"] for n, cfg in configs.items()}
    write_objects_summary(out, tables, metrics)
