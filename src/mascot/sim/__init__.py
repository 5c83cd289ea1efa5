"""The in-process simulator: the deterministic world (:mod:`.world`), its files
(:mod:`.run`) and its in-memory record (:mod:`.record`).

``simulate(scenario)`` returns a :class:`RunResult`; :func:`write_outputs` writes the files
of docs/outputs.md, :func:`to_record` turns the result into the
:class:`~mascot.runfiles.RunRecord` that verification and figures read, without files.
Names are imported on first use (PEP 562).
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing

if TYPE_CHECKING:
    from .record import to_record
    from .run import request_timeline, summary_of, write_outputs
    from .world import RunResult, simulate

_LAZY: dict[str, str] = {
    "simulate": "world",
    "RunResult": "world",
    "write_outputs": "run",
    "summary_of": "run",
    "request_timeline": "run",
    "to_record": "record",
}

__all__ = ["simulate", "RunResult", "write_outputs", "summary_of", "request_timeline", "to_record"]


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'mascot.sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted(set(globals()) | set(__all__))
