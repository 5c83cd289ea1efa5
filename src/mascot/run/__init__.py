"""The record of a run and its files (docs/outputs.md).

* :mod:`~mascot.run.record`: :class:`RunRecord`, the one typed, column-based record of a
  run (built once by the world at the end of a run, or read back from its files), with
  :meth:`RunRecord.to_pandas`; no I/O;
* :mod:`~mascot.run.summary`: :class:`Summary`, summary.json as a type;
* :mod:`~mascot.run.write`: atomic writes and the writers of the four files;
* :mod:`~mascot.run.read`: :func:`load_run`, the hardened reader;
* :mod:`~mascot.run.directory`: run directories (the destination check and staging);
* :mod:`~mascot.run.checkpoint`: a run's four files replaced as one set while it runs.

Names are imported on first use (PEP 562), so importing the record type loads no writer.
"""

from __future__ import annotations

from .._lazy import load_lazy

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing

if TYPE_CHECKING:
    from .directory import RUN_DIR_ENTRIES, check_destination, is_run_dir, staged_run_dir
    from .read import load_run
    from .record import (
        EVENTS_FILE,
        FORMATION_COLUMNS,
        FORMATION_FILE,
        MODES,
        SUMMARY_FILE,
        THETA_COLUMN,
        TRAJECTORY_COLUMNS,
        TRAJECTORY_FILE,
        AgentTrajectory,
        FormationTrace,
        RunFrames,
        RunRecord,
    )
    from .summary import Summary, request_timeline
    from .write import (
        atomic_write_bytes,
        atomic_write_text,
        write_events,
        write_formation,
        write_logs,
        write_run,
        write_summary,
        write_trajectory,
    )

_LAZY: dict[str, str] = {
    "TRAJECTORY_FILE": "record",
    "EVENTS_FILE": "record",
    "FORMATION_FILE": "record",
    "SUMMARY_FILE": "record",
    "TRAJECTORY_COLUMNS": "record",
    "THETA_COLUMN": "record",
    "FORMATION_COLUMNS": "record",
    "MODES": "record",
    "AgentTrajectory": "record",
    "FormationTrace": "record",
    "RunRecord": "record",
    "RunFrames": "record",
    "Summary": "summary",
    "request_timeline": "summary",
    "atomic_write_text": "write",
    "atomic_write_bytes": "write",
    "write_trajectory": "write",
    "write_events": "write",
    "write_formation": "write",
    "write_summary": "write",
    "write_logs": "write",
    "write_run": "write",
    "load_run": "read",
    "RUN_DIR_ENTRIES": "directory",
    "is_run_dir": "directory",
    "check_destination": "directory",
    "staged_run_dir": "directory",
}

__all__ = [
    "TRAJECTORY_FILE",
    "EVENTS_FILE",
    "FORMATION_FILE",
    "SUMMARY_FILE",
    "TRAJECTORY_COLUMNS",
    "THETA_COLUMN",
    "FORMATION_COLUMNS",
    "MODES",
    "AgentTrajectory",
    "FormationTrace",
    "RunRecord",
    "RunFrames",
    "Summary",
    "request_timeline",
    "atomic_write_text",
    "atomic_write_bytes",
    "write_trajectory",
    "write_events",
    "write_formation",
    "write_summary",
    "write_logs",
    "write_run",
    "load_run",
    "RUN_DIR_ENTRIES",
    "is_run_dir",
    "check_destination",
    "staged_run_dir",
]


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    return load_lazy(__name__, _LAZY, globals(), name)


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted(set(globals()) | set(__all__))
