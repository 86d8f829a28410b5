"""A study's results on disk, written as cases finish: resumable, lossless, no duplicates.

A study folder holds ``study.json`` (the :class:`~impact_bringup.study.case.StudySpec`, its key
and the number of points) and ``results.csv``, one row per finished case. Each row is appended,
flushed and fsynced by the one process that collects the results (the study's driver), so:

- a rerun reads the finished cases' ids and leaves them out (:attr:`ResultStore.done`);
- a row is never written twice (a case whose result arrives again, e.g. recomputed after a
  worker died, is dropped by :meth:`ResultStore.add`);
- a driver killed while writing leaves at most one partial last line, which the next open cuts
  off (that case is simply run again).

Values are written with ``repr`` (floats round-trip exactly; NaN as an empty cell), so two runs
of the same study give identical files. :meth:`ResultStore.finish` sorts the rows by the points'
order.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

RESULTS = "results.csv"
STUDY = "study.json"


class StoreError(RuntimeError):
    """The folder holds the results of another study, or a results file that cannot be read."""


def cell(value: Any) -> str:
    """A table cell: floats by ``repr`` (exact), NaN and None empty, the rest by ``str``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


class ResultStore:
    """The results of one study in ``folder`` (created when missing).

    Args:
        folder: the study's folder.
        columns: the table's columns (the first is the case id).
        study: what identifies the study (its spec as a dict, with a ``key`` entry).

    Raises:
        StoreError: the folder holds another study's results, or a results file whose header
            differs from ``columns``.
    """

    def __init__(self, folder: str | Path, columns: Sequence[str], study: dict[str, Any]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.columns = tuple(columns)
        self.path = self.folder / RESULTS
        meta = self.folder / STUDY
        if meta.exists():
            old = json.loads(meta.read_text())
            if old.get("key") != study.get("key"):
                raise StoreError(
                    f"{self.folder} holds the results of another study (key {old.get('key')}, "
                    f"this one {study.get('key')}): choose another --out or delete it"
                )
        else:
            meta.write_text(json.dumps(study, indent=2, sort_keys=True) + "\n")
        self.done: set[str] = set()
        self._rows: list[dict[str, str]] = []
        self._open()

    def _open(self) -> None:
        """Read the finished rows, cutting off a partial last line."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            self._write_all([])
            return
        data = self.path.read_bytes()
        complete = data[: data.rfind(b"\n") + 1]
        if len(complete) != len(data):
            with open(self.path, "r+b") as fh:
                fh.truncate(len(complete))
        reader = csv.DictReader(io.StringIO(complete.decode()))
        if tuple(reader.fieldnames or ()) != self.columns:
            raise StoreError(f"{self.path} has other columns than this study's")
        for row in reader:
            case = row[self.columns[0]]
            if case not in self.done:
                self.done.add(case)
                self._rows.append(row)

    def _write_all(self, rows: Iterable[dict[str, str]]) -> None:
        """Replace the file atomically with the header and ``rows``."""
        tmp = self.path.with_suffix(".tmp")
        with open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, self.columns)
            writer.writeheader()
            writer.writerows(rows)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def add(self, row: dict[str, Any]) -> bool:
        """Append one finished case's row (durably); False, and nothing written, when that
        case is already there."""
        case = str(row[self.columns[0]])
        if case in self.done:
            return False
        text = {c: cell(row.get(c)) for c in self.columns}
        buffer = io.StringIO()
        csv.DictWriter(buffer, self.columns).writerow(text)
        with open(self.path, "a", newline="") as fh:
            fh.write(buffer.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
        self.done.add(case)
        self._rows.append(text)
        return True

    def rows(self) -> list[dict[str, str]]:
        """Every finished row (as text), in the order they were written."""
        return list(self._rows)

    def finish(self, order: Sequence[str]) -> None:
        """Rewrite the table with its rows in the order of the case ids ``order`` (rows of
        other ids last)."""
        rank = {case: k for k, case in enumerate(order)}
        key = self.columns[0]
        self._rows.sort(key=lambda r: rank.get(r[key], len(rank)))
        self._write_all(self._rows)
