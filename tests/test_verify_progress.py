"""mascot.verify.progress and the Spot helpers it stands on (the trace monitor itself is
judged in test_verify_trace_monitor.py)."""

from __future__ import annotations

from mascot import spot_adapter as sa

from .verify_helpers import (
    no_fsync,  # noqa: F401 (autouse fixture)
)


def test_spot_syntax_helpers() -> None:
    task = "GF(R2 & F R5) & G !R0"
    sa.prefix_verdict(task, ["R3"])  # translating rewrites Spot's cached formula in place ...
    assert sa.top_conjuncts(task) == ("G!R0", "GF(R2 & FR5)")  # ... the helpers do not see it
    assert sa.recurrence_body("GF(R2 & F R5)") == "R2 & FR5"
    assert sa.recurrence_body("FG R5") is None
    classes = {c: sa.mp_class(c) for c in sa.top_conjuncts("F R3 & FG R5 & G !R0 & GF R1")}
    assert classes == {"FR3": "G", "FGR5": "P", "G!R0": "S", "GFR1": "R"}
