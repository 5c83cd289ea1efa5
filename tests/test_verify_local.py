"""mascot.verify.local (check 1): the local task, forbidden regions, the workspace."""

from __future__ import annotations

from pathlib import Path

import pytest

from mascot import spot_adapter as sa
from mascot.verify import verify_run
from mascot.verify.local import recurrence_count

from .verify_helpers import (
    HOME,
    NAMES,
    T_END,
    TASKS,
    ev,
    kinds,
    no_fsync,  # noqa: F401 (autouse fixture)
    tiny_run,
    tiny_speed_validated,  # noqa: F401 (autouse fixture)
)


def test_forbidden_by_safety_agrees_with_satisfiable_on() -> None:
    for f, first in zip(TASKS[:6], ["R2", "R3", "R5", "R6", None, "R1"], strict=True):
        if sa.satisfiable_on(f, first, NAMES):
            ref = tuple(r for r in NAMES if not sa.satisfiable_on(f"({f}) & F({r})", first, NAMES))
        else:
            ref = ()
        assert sa.forbidden_by_safety(f, first, NAMES) == ref, (f, first)
    assert sa.forbidden_by_safety("G !R0", "R0", NAMES) == ()  # infeasible from there
    assert sa.forbidden_by_safety("G !R0", "R0", NAMES, any_first=True) == ("R0",)


def test_recurrence_count_restarts_after_each_completion() -> None:
    labels = ["R3", "R2", "R6", "R5", "R2", "R5", "R5"]
    times = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert recurrence_count(labels, times, "R2 & F R5") == [3.0, 5.0]
    assert recurrence_count(labels, times, "R5") == [3.0, 5.0, 6.0]
    assert recurrence_count(labels, times, "R4") == []


def test_clean_tiny_run(tmp_path: Path) -> None:
    report = verify_run(tiny_run(tmp_path, []))
    assert report.ok, report.format_text()
    assert report.agent("1").check("local task").status == "pending"  # G !R0: not decided


def test_cosafe_pending_at_the_end(tmp_path: Path) -> None:
    report = verify_run(tiny_run(tmp_path, [], tasks={"1": "F R1 & G !R0"}))
    assert report.ok and kinds(report) == []
    assert [v.what for v in report.pending] == ["co-safe obligation pending at the end"]
    assert report.pending[0].agent == "1" and report.pending[0].t == pytest.approx(T_END)
    assert report.agent("1").check("local task").status == "pending"


def test_entering_a_forbidden_region(tmp_path: Path) -> None:
    """Agent 1 goes into R0 (G !R0) for 0.3 s: the trace violates the task, and every sample
    inside is reported as one intrusion with its depth."""

    def path(a: str, t: float) -> tuple[float, float]:
        if a == "1" and 0.5 <= t < 0.8:
            return (2.0, 2.1)  # 0.1 m from R0's centre: depth 0.2 m
        return HOME[a]

    events = [ev(0.6, "region_enter", "1", region="R0"), ev(0.9, "region_leave", "1", region="R0")]
    report = verify_run(tiny_run(tmp_path, events, path=path))
    assert kinds(report) == ["sample in forbidden region", "local task violated"]
    intrusion, bad = report.violations
    assert intrusion.t == pytest.approx(0.5) and intrusion.amount == pytest.approx(0.2)
    assert "30 sample(s) inside R0" in intrusion.detail
    assert bad.t == pytest.approx(0.6) and "entering R0" in bad.detail


def test_starting_inside_a_forbidden_region(tmp_path: Path) -> None:
    def path(a: str, t: float) -> tuple[float, float]:
        return (2.0, 2.0) if a == "1" else HOME[a]

    report = verify_run(tiny_run(tmp_path, [], path=path))
    assert set(kinds(report)) >= {"sample in forbidden region", "local task violated"}
    assert report.of("local task violated")[0].t == 0.0


def test_leaving_the_workspace(tmp_path: Path) -> None:
    def path(a: str, t: float) -> tuple[float, float]:
        return (2.0, -0.45) if a == "3" and t == 0.5 else HOME[a]  # 0.1 m outside pi_B

    report = verify_run(tiny_run(tmp_path, [], path=path))
    (v,) = report.of("sample outside the workspace")
    assert v.agent == "3" and v.amount == pytest.approx(0.1)
