"""The in-process simulator: the deterministic world (:mod:`.world`), its files
(:mod:`.run`), and the generated scenarios whose requests all happen, kept by simulating
them (:mod:`.generate_checked`).

``simulate(scenario)`` returns the run's :class:`~mascot.run.record.RunRecord` (also named
:data:`RunResult`); :func:`write_outputs` writes the files of docs/outputs.md (and the
figures). Names are imported on first use (PEP 562).
"""

from __future__ import annotations

from .._lazy import load_lazy

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing

if TYPE_CHECKING:
    from .run import write_outputs as write_outputs
    from .world import RunResult as RunResult
    from .world import simulate as simulate

_LAZY: dict[str, str] = {
    "simulate": "world",
    "RunResult": "world",
    "write_outputs": "run",
}

# the public names are the table's; type checkers read the TYPE_CHECKING imports (their
# "X as X" form re-exports X), which tests/test_control_docs.py checks against the table
if not TYPE_CHECKING:
    __all__ = list(_LAZY)


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    return load_lazy(__name__, _LAZY, globals(), name)


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted(set(globals()) | set(_LAZY))
