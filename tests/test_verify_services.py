"""mascot.verify.services (check 2): confirmed services, Eq. (8)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mascot.verify import verify_run

from .verify_helpers import (
    HOME,
    ev,
    kinds,
    no_fsync,  # noqa: F401 (autouse fixture)
    reply,
    req,
    summary_round,
    tiny_run,
    tiny_speed_validated,  # noqa: F401 (autouse fixture)
)


def _visit_r1(a: str, t: float) -> tuple[float, float]:
    """Agent 2 in R1 from 0.4 s (entered, with the 0.1 s dwell, at 0.5 s)."""
    if a == "2" and t >= 0.4:
        return (0.8, 2.0)
    return HOME[a]


def _service_run(tmp_path: Path, finish: float | None, with_event: bool = True) -> Path:
    events = [
        req(0.1, "1", "2", "service", "S12"),
        reply(0.11, "2", "1", "service", "S12"),
        ev(0.5, "region_enter", "2", region="R1"),
    ]
    if finish is not None and with_event:
        events.append(
            ev(finish, "service_done", "2", peer="1", request="S12", round="S12#1", kind="service")
        )
        # 2 is in R1 then, 1.56 m from 1: the done message cannot arrive (the simulator logs it)
        events.append(ev(finish, "message_dropped", "2", peer="1", request="S12", msg_type="done"))
    rounds = [summary_round("S12", "1", "2", "service", 0.1, 0.11, finish)]
    return tiny_run(tmp_path, events, path=_visit_r1, requests=rounds)


def test_service_finished_on_time(tmp_path: Path) -> None:
    report = verify_run(_service_run(tmp_path, 0.5))
    c = report.agent("2").check("service S12#1")
    assert report.ok and c.status == "pass" and c.data["met_at"] == pytest.approx(0.5)


def test_service_finish_within_one_period_is_accepted(tmp_path: Path) -> None:
    assert verify_run(_service_run(tmp_path, 0.51)).ok


def test_service_finished_late(tmp_path: Path) -> None:
    report = verify_run(_service_run(tmp_path, 0.7))
    (v,) = report.violations
    assert v.what == "service finish reported late" and v.amount == pytest.approx(0.2)


def test_service_never_finished(tmp_path: Path) -> None:
    report = verify_run(
        tiny_run(
            tmp_path,
            [req(0.1, "1", "2", "service", "S12"), reply(0.11, "2", "1", "service", "S12")],
            requests=[summary_round("S12", "1", "2", "service", 0.1, 0.11, None)],
        )
    )
    # open at the horizon: pending (Item 13), not a violation; --strict makes it one
    assert report.ok and kinds(report) == []
    assert [v.what for v in report.pending] == ["service not finished by the end"]
    assert report.status == "pending"
    assert report.agent("2").check("service S12#1").status == "pending"


def test_service_met_but_not_reported(tmp_path: Path) -> None:
    report = verify_run(_service_run(tmp_path, None))
    assert kinds(report) == ["service met but no finish reported"]
    assert report.violations[0].t == pytest.approx(0.5)
