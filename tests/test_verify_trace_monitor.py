"""Three-valued trace monitors (mascot.verify.trace_monitor), judged by Spot's prefix_verdict."""

from __future__ import annotations

import random

from mascot import spot_adapter as sa
from mascot.verify.trace_monitor import TraceMonitor, trace_monitor

from .verify_helpers import NAMES, TASKS


def test_trace_monitor_agrees_with_prefix_verdict() -> None:
    rng = random.Random(7)
    for f in TASKS:
        mon = trace_monitor(f)
        assert isinstance(mon, TraceMonitor)
        for _ in range(4):
            labels = [rng.choice([*NAMES, None]) for _ in range(rng.randint(0, 6))]
            assert mon.verdict(labels) == sa.prefix_verdict(f, labels), (f, labels)
            vs = mon.verdicts(labels)
            assert vs == [sa.prefix_verdict(f, labels[: k + 1]) for k in range(len(labels))]


def test_first_finds_the_first_good_and_bad_prefix() -> None:
    mon = trace_monitor("F(R1 & F R2)")
    labels = [None, "R1", None, "R2", None]
    assert mon.first(labels, "satisfied") == 3
    assert mon.first(labels, "violated") is None
    bad = trace_monitor("G !R0")
    assert bad.first(["R1", "R0", "R1"], "violated") == 1
    assert bad.first(["R1", "R0"], "violated", start=2) is None


def test_a_quoted_operator_like_name_is_monitored_as_itself() -> None:
    """A region called Ftrue: the monitor of F "Ftrue" waits for that region, not for true."""
    mon = trace_monitor('F "Ftrue"')
    assert mon.props == ("Ftrue",)
    assert mon.verdict([None, "R1"]) == "pending"
    assert mon.verdict([None, "Ftrue"]) == "satisfied"
