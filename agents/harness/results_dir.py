"""A batch's output folder: refuse, overwrite or resume an existing one; atomic writes; the CSV.

What happens to a folder that is not empty is the caller's choice, ``existing``:

- ``"refuse"`` (default): ValueError; nothing is touched.
- ``"overwrite"``: the outputs of a previous batch are deleted first (:data:`OUTPUTS`: results.csv,
  config.json, summary.md, plots/*.png, videos/*.mp4, temporary files); other files are left alone.
- ``"resume"``: finish the episodes the folder lacks. Allowed only when its ``config.json`` has the
  same configuration (:func:`identity`: every field except :data:`NOT_CONFIGURATION`); the complete
  episodes of ``results.csv`` are kept as they are (an episode cut short is run again), and a video
  counts as done when its mp4 exists (videos are written under a temporary name and renamed). An
  empty or missing folder starts a new batch.

``config.json``, ``summary.md``, the plots and the sorted ``results.csv`` are written to a
temporary file in the same folder and renamed over the target (:func:`write_text_atomic`), so a
crash leaves either the old file or the new one.
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
from collections.abc import Iterable
from pathlib import Path

from agents.harness.folder_lock import LOCK_NAME, lock_folder
from agents.harness.rollout import CSV_COLUMNS

EXISTING = ("refuse", "overwrite", "resume")
"""What to do with an output folder that is not empty."""

NOT_CONFIGURATION = (
    "out",
    "workers",
    "backend",
    "ray_address",
    "packages",
    "git",
    "machine",
    "started_utc",
    "resumed_utc",
    "finished",
    "interrupted",
    "episodes",
    "wall_s",
    "resume_dropped_rows",
)
"""Fields of ``config.json`` that are not the configuration: where and how the batch ran (the rows
do not depend on the backend or the worker count) and its provenance and timing."""

OUTPUTS = ("results.csv", "config.json", "summary.md", "plots/*.png", "videos/*.mp4", ".*.tmp*")
"""What a batch writes into its folder (glob patterns), deleted by ``existing="overwrite"``."""


def check_existing(existing: str) -> None:
    if existing not in EXISTING:
        raise ValueError(f"existing must be one of {EXISTING}, got {existing!r}")


def check_writable(out: Path) -> None:
    """ValueError unless ``out`` is a folder, or can be created as one, that this user can write."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {str(out)!r} is a file, expected a folder")
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"output folder {str(out)!r}: {str(parent)!r} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"output folder {str(out)!r}: {str(parent)!r} is not writable")


def _contents(out: Path) -> list[str]:
    """Names in ``out``, but the lock file (:data:`agents.harness.folder_lock.LOCK_NAME`)."""
    if not out.is_dir():
        return []
    return sorted(p.name for p in out.iterdir() if p.name != LOCK_NAME)


def is_empty(out: Path) -> bool:
    return not _contents(out)


def refuse_non_empty(out: Path) -> None:
    if not is_empty(out):
        shown = _contents(out)[:5]
        raise ValueError(
            f"output folder {str(out)!r} is not empty (holds {', '.join(shown)}): resume it "
            "(--resume: finish the missing episodes of the same configuration), overwrite it "
            "(--overwrite) or choose another folder"
        )


def remove_outputs(out: Path) -> None:
    """Delete what a batch wrote into ``out`` (:data:`OUTPUTS`), and plots/, videos/ if empty."""
    for pattern in OUTPUTS:
        for path in out.glob(pattern):
            path.unlink()
    for sub in ("plots", "videos"):
        if (out / sub).is_dir() and not any((out / sub).iterdir()):
            (out / sub).rmdir()


def batch_folders(out: Path) -> list[Path]:
    """Subfolders of ``out`` holding a batch (a ``config.json``): :func:`run_objects`' folders."""
    if not out.is_dir():
        return []
    return sorted(p for p in out.iterdir() if p.is_dir() and (p / "config.json").is_file())


def remove_batch_folder(folder: Path) -> None:
    """Delete a batch folder's outputs, and the folder if nothing else is left; FolderInUse if a
    batch runs there."""
    lock = lock_folder(folder)
    try:
        remove_outputs(folder)
    finally:
        lock.release()
    if not any(folder.iterdir()):
        folder.rmdir()


def identity(cfg: dict) -> dict:
    """The configuration of a ``config.json`` dict: what the rows depend on, JSON-normalised."""
    kept = {k: v for k, v in cfg.items() if k not in NOT_CONFIGURATION}
    return json.loads(json.dumps(kept, default=repr))


def read_config(out: Path) -> dict:
    """The ``config.json`` of a folder to resume; ValueError if missing or unreadable."""
    path = out / "config.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ValueError(
            f"cannot resume {str(out)!r}: no readable config.json ({err}), so its configuration "
            "is unknown: overwrite it or choose another folder"
        ) from err


def check_same_configuration(out: Path, old: dict, new: dict) -> None:
    a, b = identity(old), identity(new)
    if a != b:
        diff = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
        shown = "; ".join(f"{k}: {a.get(k)!r} there, {b.get(k)!r} now" for k in diff[:3])
        raise ValueError(
            f"cannot resume {str(out)!r}: its configuration differs in {', '.join(diff)} "
            f"({shown[:300]}): run the same configuration, overwrite it or choose another folder"
        )


def complete_episodes(csv_path: Path, touches: int) -> list[dict]:
    """Rows of the episodes of ``csv_path`` that have every touch 1..``touches``, as written; a
    torn or unparsable row (:func:`read_complete_rows`) does not count, so its episode runs
    again."""
    rows, _ = read_complete_rows(csv_path)
    episodes: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        episodes.setdefault((r["criterion"], r["run"]), []).append(r)
    want = sorted(str(t) for t in range(1, touches + 1))
    return [r for ep in episodes.values() if sorted(x["touch"] for x in ep) == want for r in ep]


def read_complete_rows(csv_path: Path) -> tuple[list[dict], int]:
    """(rows, dropped) of ``csv_path``: a row counts only when its whole line was written (it
    ends with a newline: a full disk or a crash can cut the last line, even inside a number)
    and every field parses; ``dropped`` counts the others. ValueError for another header."""
    if not csv_path.is_file():
        return [], 0
    with csv_path.open(newline="") as f:
        lines = f.read().splitlines(keepends=True)
    torn = int(bool(lines) and not lines[-1].endswith(("\n", "\r")))
    reader = csv.DictReader(lines[: len(lines) - torn])
    if tuple(reader.fieldnames or ()) != CSV_COLUMNS:
        raise ValueError(
            f"cannot resume: {str(csv_path)!r} has header {reader.fieldnames}, expected "
            f"{list(CSV_COLUMNS)}"
        )
    rows = list(reader)
    good = [r for r in rows if _parsable(r)]
    return good, torn + len(rows) - len(good)


def _parsable(row: dict) -> bool:
    """Every column present, nothing extra, every field but ``criterion`` a number."""
    if None in row or None in row.values():
        return False
    try:
        for column in CSV_COLUMNS[1:]:
            float(row[column])
    except ValueError:
        return False
    return True


class OutputError(OSError):
    """Writing an output of the batch failed (a full disk, a quota, an I/O error). What was
    written before is kept: ``results.csv`` holds whole rows only, other files the old or the new
    version. ``path``: the file; ``errno``/``strerror``: the operating system's error."""

    def __init__(self, path: Path, err: OSError) -> None:
        super().__init__(err.errno, err.strerror or str(err))
        self.path = path

    def __str__(self) -> str:
        return f"cannot write {str(self.path)!r}: {self.strerror}"


def temporary_path(path: Path) -> Path:
    """A name beside ``path`` no other process or call uses: ``.{stem}.{pid}-{random}.tmp{suffix}``
    (the suffix kept: a plot's format follows it)."""
    tag = f"{os.getpid()}-{secrets.token_hex(4)}"
    return path.with_name(f".{path.stem}.{tag}.tmp{path.suffix}")


def _write_all(fd: int, data: bytes) -> None:
    """``os.write`` until every byte of ``data`` is written (a write may take only a part)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _write_new(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` (a new file), synced; on an error the file is removed."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            _write_all(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as err:
        path.unlink(missing_ok=True)
        raise OutputError(path, err) from None


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path`` and rename it over ``path``; on an
    error (:class:`OutputError`) ``path`` is unchanged and the temporary file gone."""
    tmp = temporary_path(path)
    _write_new(tmp, data)
    try:
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OutputError(path, err) from None


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode())


def write_json_atomic(path: Path, data: dict) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, default=repr) + "\n")


def csv_text(rows: Iterable[dict], header: bool = False) -> str:
    """``rows`` as CSV lines of :data:`CSV_COLUMNS` (``\\r\\n`` ends, as :mod:`csv` writes)."""
    buffer = io.StringIO()
    w = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS)
    if header:
        w.writeheader()
    w.writerows(rows)
    return buffer.getvalue()


def write_rows_atomic(path: Path, rows: Iterable[dict]) -> None:
    write_text_atomic(path, csv_text(rows, header=True))


class CsvStream:
    """``results.csv`` written episode by episode: each episode's rows in whole lines, synced at
    once; a failed write or sync (:class:`OutputError`), or a write that Ctrl-C or SIGTERM
    interrupts, is cut back to the rows before it. An interrupt during the sync keeps the rows:
    they are whole in the file by then (cutting them back lost a finished episode and, with no
    rows left, the summary of an interrupted batch).

    Args:
        path: the CSV.
        keep: rows to start with (resume), written atomically before anything is appended.
    """

    def __init__(self, path: Path, keep: Iterable[dict] = ()) -> None:
        self.path = path
        write_rows_atomic(path, keep)
        self._fd: int | None = os.open(path, os.O_WRONLY | os.O_APPEND)
        self._size = os.fstat(self._fd).st_size  # bytes of whole rows

    def write(self, rows: Iterable[dict]) -> None:
        data = csv_text(rows).encode()
        try:
            _write_all(self._fd, data)
        except OSError as err:
            self._cut_back()
            raise OutputError(self.path, err) from None
        except BaseException:  # Ctrl-C or SIGTERM inside the write: no torn episode is left
            self._cut_back()
            raise
        self._size += len(data)  # whole rows in the file: an interrupt from here keeps them
        try:
            os.fsync(self._fd)
        except OSError as err:  # not on disk after all: back to the rows before
            self._size -= len(data)
            self._cut_back()
            raise OutputError(self.path, err) from None

    def _cut_back(self) -> None:
        """Truncate the file to the whole rows written before (freeing needs no space)."""
        try:
            os.ftruncate(self._fd, self._size)
        except OSError:
            pass

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def sort(self, criteria: tuple[str, ...]) -> int:
        """Rewrite the file sorted by (criterion in ``criteria`` order, run, touch), atomically;
        returns the number of rows."""
        with self.path.open(newline="") as f:
            rows = list(csv.DictReader(f))
        order = {c: i for i, c in enumerate(criteria)}
        rows.sort(key=lambda r: (order[r["criterion"]], int(r["run"]), int(r["touch"])))
        write_rows_atomic(self.path, rows)
        return len(rows)
