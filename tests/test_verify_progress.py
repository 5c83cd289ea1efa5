"""mascot.verify.progress and the Spot helpers it stands on: the monitor against prefix_verdict."""

from __future__ import annotations

import random

from mascot import spot_adapter as sa
from mascot.verify.trace_monitor import trace_monitor

from .verify_helpers import (
    no_fsync,  # noqa: F401 (autouse fixture)
)

TASKS = [
    "F(R2 & F R5) & GF R3 & GF R6",
    "GF(R2 & F R5) & G !R0",
    "F R3 & F R4 & FG R5 & G !R0",
    "GF R3 & GF R4",
    "F(R1 & F R2)",
    "!R1 U R2",
    "G(R1 -> F R2)",
    "(R1 | R2) U R3",
    "R1 -> G !R2",
]
NAMES = [f"R{i}" for i in range(7)]


def test_trace_monitor_agrees_with_prefix_verdict() -> None:
    rng = random.Random(7)
    for f in TASKS:
        mon = trace_monitor(f)
        for _ in range(4):
            labels = [rng.choice([*NAMES, None]) for _ in range(rng.randint(0, 6))]
            assert mon.verdict(labels) == sa.prefix_verdict(f, labels), (f, labels)
            vs = mon.verdicts(labels)
            assert vs == [sa.prefix_verdict(f, labels[: k + 1]) for k in range(len(labels))]


def test_spot_syntax_helpers() -> None:
    task = "GF(R2 & F R5) & G !R0"
    sa.prefix_verdict(task, ["R3"])  # translating rewrites Spot's cached formula in place ...
    assert sa.top_conjuncts(task) == ("G!R0", "GF(R2 & FR5)")  # ... the helpers do not see it
    assert sa.recurrence_body("GF(R2 & F R5)") == "R2 & FR5"
    assert sa.recurrence_body("FG R5") is None
    classes = {c: sa.mp_class(c) for c in sa.top_conjuncts("F R3 & FG R5 & G !R0 & GF R1")}
    assert classes == {"FR3": "G", "FGR5": "P", "G!R0": "S", "GFR1": "R"}
