"""The results of a sweep on disk: the journal of finished cases and the results table.

``rows.jsonl`` holds one JSON line per finished case (its row, summary and verdict),
appended and fsynced as each case ends, so a killed sweep loses at most the cases in
flight and ``--resume`` knows what is done. At the end, ``results.csv`` and
``results.parquet`` (pyarrow, ``pip install 'mascot[parquet]'``) hold one row per case,
sorted by case id, written atomically.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..run.write import atomic_write_bytes
from ..safe_input import parse_json
from .execute import MEASURES

__all__ = [
    "JOURNAL",
    "CSV",
    "PARQUET",
    "META",
    "VOLATILE",
    "columns",
    "Journal",
    "read_journal",
    "write_table",
    "csv_text",
    "atomic_write_bytes",
]

log = logging.getLogger(__name__)

JOURNAL = "rows.jsonl"
CSV = "results.csv"
PARQUET = "results.parquet"
META = "campaign.json"
META_BYTES = 1 << 20
"""The largest ``campaign.json`` read back (``--resume``, ``--report``)."""

VOLATILE = ("wall_s", "attempts")
"""Columns that depend on where and how a case ran (its wall time, how often it was
started); every other column is the same wherever the case runs."""

_INTS = ("agents", "requests", "sent", "confirmed", "finished", "violations", "pending")
_FLOATS = ("finish_mean_s", "finish_max_s", "mu_rho_max")


def columns(axes: Sequence[str]) -> list[str]:
    """The table's columns: ``case``, the axes, the measures, then :data:`VOLATILE`.

    Parameters
    ----------
    axes
        The case parameters' names, in campaign order.
    """
    return ["case", *axes, *MEASURES, *VOLATILE]


class Journal:
    """``rows.jsonl``, opened for appending: :meth:`add` makes a record durable.

    Parameters
    ----------
    path
        The journal file (created when missing).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def add(self, record: dict[str, Any]) -> None:
        """Append one case's record and fsync it.

        Parameters
        ----------
        record
            What :func:`~mascot.campaign.execute.run_case` returned.
        """
        line = json.dumps(record, sort_keys=True, allow_nan=False) + "\n"
        os.write(self._fd, line.encode("utf-8"))
        os.fsync(self._fd)

    def close(self) -> None:
        """Close the file."""
        os.close(self._fd)


def read_journal(path: Path) -> dict[str, dict[str, Any]]:
    """The records of a journal by case id (the last record of a case wins; a line cut
    short by a kill is ignored).

    Parameters
    ----------
    path
        ``rows.jsonl`` (missing: no records).
    """
    out: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return out
    with open(path, "rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                break  # the line being written when the sweep was killed
            try:
                record = parse_json(raw)
                out[str(record["row"]["case"])] = record
            except (ValueError, KeyError, TypeError):
                log.warning("%s: an unreadable line is ignored", path)
    return out


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_text(rows: Iterable[dict[str, Any]], cols: Sequence[str]) -> str:
    """The rows as CSV (empty cell for none, ``true``/``false``, floats as ``repr``).

    Parameters
    ----------
    rows
        The rows, in order.
    cols
        The columns.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def write_table(out: Path, rows: list[dict[str, Any]], cols: Sequence[str]) -> list[Path]:
    """Write ``results.csv`` and, when pyarrow is installed, ``results.parquet``.

    Parameters
    ----------
    out
        The sweep's folder.
    rows
        One row per case, sorted by case id.
    cols
        The columns (:func:`columns`).

    Returns
    -------
    list of Path
        The files written.
    """
    written = [out / CSV]
    atomic_write_bytes(out / CSV, csv_text(rows, cols).encode("utf-8"))
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        log.warning("%s not written: Parquet needs pip install 'mascot[parquet]'", out / PARQUET)
        return written
    arrays = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        if c in _INTS or c == "attempts":
            arrays[c] = pa.array(values, type=pa.int64())
        elif c in _FLOATS or c == "wall_s":
            arrays[c] = pa.array(values, type=pa.float64())
        elif c == "clean":
            arrays[c] = pa.array(values, type=pa.bool_())
        else:
            try:
                arrays[c] = pa.array(values)
            except (pa.ArrowInvalid, pa.ArrowTypeError):
                arrays[c] = pa.array([None if v is None else str(v) for v in values])
    table = pa.table(arrays)
    tmp = out / (PARQUET + ".tmp")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, out / PARQUET)
    written.append(out / PARQUET)
    return written
