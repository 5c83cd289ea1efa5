"""mascot.verify.protocol (check 4: messages, requests_sent, replies over protocol_state): the
rules of Section IV-C on small runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from mascot.verify import Tolerances, verify_run

from .verify_helpers import (
    HOME,
    ev,
    no_fsync,  # noqa: F401 (autouse fixture)
    reply,
    req,
    tiny_run,
    tiny_speed_validated,  # noqa: F401 (autouse fixture)
)


def test_confirm_while_following(tmp_path: Path) -> None:
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "2", "formation", "F21"),
        req(0.2, "3", "1", "service", "S31"),
        reply(0.21, "1", "3", "service", "S31"),
    ]
    report = verify_run(tiny_run(tmp_path, events), tolerances=Tolerances())
    v = report.of("request confirmed while in a formation")
    assert len(v) == 1 and v[0].agent == "1" and "follows formation F21#1 of 2" in v[0].detail


def test_confirm_after_release_is_fine(tmp_path: Path) -> None:
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "2", "formation", "F21"),
        ev(0.15, "release_received", "1", peer="2", request="F21", round="F21#1"),
        req(0.2, "3", "1", "service", "S31"),
        reply(0.21, "1", "3", "service", "S31"),
    ]
    assert verify_run(tiny_run(tmp_path, events)).of("request confirmed while in a formation") == []


def test_confirm_while_leading(tmp_path: Path) -> None:
    events = [
        req(0.1, "1", "2", "formation", "F12"),
        reply(0.11, "2", "1", "formation", "F12"),
        req(0.2, "3", "1", "service", "S31"),
        reply(0.21, "1", "3", "service", "S31"),
    ]
    (v,) = verify_run(tiny_run(tmp_path, events)).of("request confirmed while in a formation")
    assert v.agent == "1" and "leads its own formation F12#1" in v.detail


def test_leader_may_confirm_before_it_hears_of_its_confirmation(tmp_path: Path) -> None:
    """The leader learns of the confirmation one latency later (the reply's travel)."""
    events = [
        req(0.1, "1", "2", "formation", "F12"),
        req(0.1, "3", "1", "service", "S31"),
        reply(0.11, "2", "1", "formation", "F12"),
        reply(0.11, "1", "3", "service", "S31"),
    ]
    assert verify_run(tiny_run(tmp_path, events)).of("request confirmed while in a formation") == []


def test_service_request_while_peer_still_serves(tmp_path: Path) -> None:
    events = [
        req(0.1, "1", "2", "service", "S12"),
        reply(0.11, "2", "1", "service", "S12"),
        req(0.3, "1", "2", "service", "S12", n=2),
        reply(0.31, "2", "1", "service", "S12", n=2),
    ]
    (v,) = verify_run(tiny_run(tmp_path, events)).of("request sent when the protocol forbids it")
    assert (
        v.agent == "1"
        and v.t == pytest.approx(0.3)
        and "still serves 1's service S12#1" in v.detail
    )


def test_service_request_after_finish_is_fine(tmp_path: Path) -> None:
    events = [
        req(0.1, "1", "2", "service", "S12"),
        reply(0.11, "2", "1", "service", "S12"),
        ev(0.2, "service_done", "2", peer="1", request="S12", round="S12#1", kind="service"),
        req(0.3, "1", "2", "service", "S12", n=2),
        reply(0.31, "2", "1", "service", "S12", n=2),
    ]
    assert (
        verify_run(tiny_run(tmp_path, events)).of("request sent when the protocol forbids it") == []
    )


def test_formation_request_while_following(tmp_path: Path) -> None:
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "2", "formation", "F21"),
        req(0.3, "1", "3", "formation", "F13"),
        reply(0.31, "3", "1", "formation", "F13", ok=False, reason="whatever"),
    ]
    report = verify_run(tiny_run(tmp_path, events))
    (v,) = report.of("request sent when the protocol forbids it")
    assert v.agent == "1" and "while 1 follows formation F21#1" in v.detail
    (d,) = report.of("request denied while free")  # 3 was free and gave no valid reason
    assert d.agent == "3"


def test_formation_request_while_peer_still_holds_the_previous(tmp_path: Path) -> None:
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "2", "formation", "F21"),
        req(0.3, "2", "1", "formation", "F21", n=2),
        reply(0.31, "1", "2", "formation", "F21", ok=False, n=2, reason="serving formation F21#1"),
    ]
    report = verify_run(tiny_run(tmp_path, events))
    (v,) = report.of("request sent when the protocol forbids it")
    assert "1 still holds 2's formation F21#1" in v.detail
    assert report.of("request denied while free") == []  # 1 was busy: its denial is right


def test_simultaneous_requests_priorities(tmp_path: Path) -> None:
    """Received together: formations first, then the larger id first."""
    good = [
        req(0.1, "2", "1", "service", "S21"),
        req(0.1, "3", "1", "service", "S31"),
        reply(0.11, "1", "3", "service", "S31"),
        reply(0.11, "1", "2", "service", "S21"),
    ]
    assert (
        verify_run(tiny_run(tmp_path / "a", good)).of(
            "simultaneous requests answered out of priority"
        )
        == []
    )
    bad = [good[0], good[1], good[3], good[2]]
    (v,) = verify_run(tiny_run(tmp_path / "b", bad)).of(
        "simultaneous requests answered out of priority"
    )
    assert v.agent == "1" and v.t == pytest.approx(0.11)
    mixed = [
        req(0.1, "3", "1", "service", "S31"),
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "3", "service", "S31"),
        reply(0.11, "1", "2", "formation", "F21"),
    ]
    report = verify_run(tiny_run(tmp_path / "c", mixed))
    assert len(report.of("simultaneous requests answered out of priority")) == 1


def test_formation_requests_first_come_first_served(tmp_path: Path) -> None:
    events = [
        req(0.10, "2", "1", "formation", "F21"),
        req(0.12, "3", "1", "formation", "F31"),
        reply(0.13, "1", "3", "formation", "F31"),
        reply(0.14, "1", "2", "formation", "F21", ok=False, reason="serving formation F31#1"),
    ]
    report = verify_run(tiny_run(tmp_path, events))
    (v,) = report.of("formation requests not first come, first served")
    assert v.agent == "1" and v.amount == pytest.approx(0.02)
    (u,) = report.of("request answered late")  # F21 waited 0.04 s for its reply
    assert u.agent == "1" and u.amount == pytest.approx(0.04)


def test_denials_with_checkable_reasons(tmp_path: Path) -> None:
    """A formation denied for mu >= rho0 when mu is tiny is a false reason."""
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(
            0.11,
            "1",
            "2",
            "formation",
            "F21",
            ok=False,
            reason="initial formation error mu = 9 >= rho0 = 6.0 (Eq. (5))",
        ),
        req(0.2, "3", "1", "service", "S31"),
        reply(
            0.21,
            "1",
            "3",
            "service",
            "S31",
            ok=False,
            reason="infeasible with the local task and the services already confirmed",
        ),
    ]
    (v,) = verify_run(tiny_run(tmp_path, events)).of("request denied while free")
    assert "F21#1" in v.detail and "< rho0 = 6" in v.detail


def test_delivery_beyond_radius_and_dropped_messages(tmp_path: Path) -> None:
    """Agent 3 2 m away: a logged release_received from it is impossible; a service_done to
    it is fine only when recorded as dropped."""

    def path(a: str, t: float) -> tuple[float, float]:
        return (2.0, 3.0) if a == "3" else HOME[a]

    base = [
        ev(0.5, "service_done", "1", peer="3", request="S31", round="S31#1", kind="service"),
        ev(0.6, "release_received", "1", peer="3", request="F31", round="F31#1"),
    ]
    report = verify_run(tiny_run(tmp_path / "a", base, path=path))
    beyond = report.of("message beyond the communication radius")
    assert [(v.agent, v.t) for v in beyond] == [("1", 0.5), ("3", 0.6)]
    assert beyond[0].amount == pytest.approx(1.0) and "delivered to 1" in beyond[1].detail
    dropped = [
        *base,
        ev(0.5, "message_dropped", "1", peer="3", request="S31", msg_type="done", distance=2.0),
    ]
    report = verify_run(tiny_run(tmp_path / "b", dropped, path=path))
    assert [(v.agent, v.t) for v in report.of("message beyond the communication radius")] == [
        ("3", 0.6)
    ]
