"""mascot.verify piece by piece: the trace against EventMonitor, the monitor against Spot's
prefix_verdict, forbidden regions against satisfiable_on, and each rule on small runs."""

from __future__ import annotations

import inspect
import json
import math
import os
import random
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mascot.verify as verify_pkg
from mascot import spot_adapter as sa
from mascot.monitor import EventMonitor
from mascot.runfiles import (
    EVENTS_FILE,
    FORMATION_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
    AgentTrajectory,
    write_events,
    write_formation,
    write_summary,
    write_trajectory,
)
from mascot.scenario import parse_scenario
from mascot.verify import Report, Tolerances, Violation, verify_run
from mascot.verify.local import recurrence_count
from mascot.verify.report import CheckResult
from mascot.verify.trace import Regions, region_trace, sample_labels
from mascot.workspace import Region, Workspace

from .conftest import CASE_STUDY


@pytest.fixture(autouse=True)
def _no_fsync(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test runs are scratch copies: skip the writers' fsync (durability is tested in
    test_runfiles.py), which dominates the time of a tampered copy on a busy disk."""
    monkeypatch.setattr(os, "fsync", lambda fd: None)


# ---------------------------------------------------------------------- a small world

REGIONS = [
    {"name": "R0", "center": [2.0, 2.0], "radius": 0.3},
    {"name": "R1", "center": [0.8, 2.0], "radius": 0.25},
    {"name": "R2", "center": [3.2, 2.0], "radius": 0.25},
]
FORMATION = {"offset": [0.3, 0.0], "rho0": 6.0, "rho_inf": 1e-4, "rate": 20.0}
HOME = {"1": (2.0, 1.0), "2": (2.3, 1.0), "3": (1.7, 1.0)}  # 0.3 m apart, in free space
DT = 0.01
T_END = 1.0


def _scenario(tasks: dict[str, str] | None = None) -> dict[str, Any]:
    tasks = tasks or {}
    ids = ["1", "2", "3"]
    reqs = []
    for a in ids:
        for b in ids:
            if a != b:
                reqs.append(
                    {"name": f"S{a}{b}", "from": a, "to": b, "kind": "service", "task": "F R1"}
                )
                reqs.append(
                    {
                        "name": f"F{a}{b}",
                        "from": a,
                        "to": b,
                        "kind": "formation",
                        "task": "F R2",
                        **FORMATION,
                    }
                )
    data = {
        "name": "tiny",
        "workspace": {"center": [2.0, 2.0], "radius": 2.35},
        "regions": REGIONS,
        "comm_radius": 1.0,
        "dwell_time": 0.1,
        "horizon": T_END,
        "agents": [
            {
                "id": a,
                "start": list(HOME[a]),
                "neighbors": [b for b in ids if b != a],
                "task": tasks.get(a, "G !R0"),
            }
            for a in ids
        ],
        "requests": reqs,
    }
    return parse_scenario(data).resolved()


def ev(t: float, type_: str, agent: str, **kw: Any) -> dict[str, Any]:
    return {"t": t, "type": type_, "agent": agent, **kw}


def req(t: float, sender: str, to: str, kind: str, name: str, n: int = 1) -> dict[str, Any]:
    return ev(t, "request_sent", sender, peer=to, request=name, round=f"{name}#{n}", kind=kind)


def reply(
    t: float,
    receiver: str,
    sender: str,
    kind: str,
    name: str,
    ok: bool = True,
    n: int = 1,
    **kw: Any,
) -> dict[str, Any]:
    typ = "request_confirmed" if ok else "request_denied"
    return ev(t, typ, receiver, peer=sender, request=name, round=f"{name}#{n}", kind=kind, **kw)


def tiny_run(
    tmp_path: Path,
    events: Sequence[dict[str, Any]],
    *,
    path: Callable[[str, float], tuple[float, float]] | None = None,
    tasks: dict[str, str] | None = None,
    requests: Sequence[dict[str, Any]] = (),
    formation_rows: Sequence[tuple[Any, ...]] = (),
) -> Path:
    """Three agents, 1 s at 0.01 s; positions from ``path`` (default: standing at HOME)."""
    out = tmp_path / "run"
    times = [round(k * DT, 6) for k in range(int(round(T_END / DT)) + 1)]
    rows = []
    for t in times:
        for a in ("1", "2", "3"):
            x, y = path(a, t) if path else HOME[a]
            rows.append((t, a, x, y, "nav", ""))
    write_trajectory(out / TRAJECTORY_FILE, rows)
    write_events(out / EVENTS_FILE, sorted(events, key=lambda e: e["t"]))
    write_formation(out / FORMATION_FILE, formation_rows)
    write_summary(
        out / SUMMARY_FILE,
        {
            "scenario": _scenario(tasks),
            "requests": list(requests),
            "agents": [],
            "dt": DT,
            "horizon": T_END,
        },
    )
    return out


def kinds(report: Report) -> list[str]:
    return [v.what for v in report.violations]


def summary_round(
    name: str,
    sender: str,
    to: str,
    kind: str,
    sent: float | None,
    conf: float | None,
    fin: float | None,
    task: str | None = None,
) -> dict[str, Any]:
    return {
        "name": name,
        "round": f"{name}#1",
        "from": sender,
        "to": to,
        "kind": kind,
        "task": task or ("F R1" if kind == "service" else "F R2"),
        "sent_at": sent,
        "confirmed_at": conf,
        "finished_at": fin,
    }


# ---------------------------------------------------------------------- the trace


def _random_walk(rng: random.Random, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.round(np.arange(n) * DT, 6)
    x, y = np.empty(n), np.empty(n)
    px, py = 0.8, 2.0
    for k in range(n):
        if rng.random() < 0.05:  # jump somewhere near a region edge now and then
            c = rng.choice(REGIONS)
            ang = rng.uniform(0, 2 * math.pi)
            rad = c["radius"] * rng.uniform(0.8, 1.2)
            px, py = c["center"][0] + rad * math.cos(ang), c["center"][1] + rad * math.sin(ang)
        px += rng.gauss(0, 0.02)
        py += rng.gauss(0, 0.02)
        x[k], y[k] = px, py
    return t, x, y


@pytest.mark.parametrize("seed", range(6))
def test_trace_equals_event_monitor(seed: int) -> None:
    """The vectorised dwell rule gives exactly EventMonitor's crossings (a second
    implementation: the one the agents run)."""
    rng = random.Random(seed)
    t, x, y = _random_walk(rng, 1500)
    dwell = rng.choice([0.03, 0.1, 0.25])
    ws = Workspace(
        (2.0, 2.0), 2.35, tuple(Region(r["name"], tuple(r["center"]), r["radius"]) for r in REGIONS)
    )
    mon = EventMonitor(ws, dwell, (x[0], y[0]))
    expected = []
    for k in range(len(t)):
        expected += [
            (e.kind, e.region, e.t, e.since) for e in mon.observe(float(t[k]), (x[k], y[k]))
        ]
    regions = Regions.from_scenario(
        {"regions": REGIONS, "workspace": {"center": [2, 2], "radius": 2.35}}
    )
    traj = AgentTrajectory("1", t, x, y, np.array(["nav"] * len(t)), np.array([""] * len(t)))
    got = [(c.kind, c.region, c.t, c.since) for c in region_trace(traj, regions, dwell).crossings]
    assert got == expected
    assert len(got) > 4  # the walk does cross regions


def test_sample_labels_closed_disks() -> None:
    regions = Regions.from_scenario(
        {"regions": REGIONS, "workspace": {"center": [2, 2], "radius": 2.35}}
    )
    x = np.array([2.0, 2.3, 2.3001, 0.8, 3.2, 1.0])
    y = np.array([2.0, 2.0, 2.0, 2.25, 2.0, 1.0])
    assert sample_labels(x, y, regions).tolist() == [0, 0, -1, 1, 2, -1]


# ---------------------------------------------------------------------- Spot helpers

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


def test_forbidden_by_safety_agrees_with_satisfiable_on() -> None:
    for f, first in zip(TASKS[:6], ["R2", "R3", "R5", "R6", None, "R1"], strict=True):
        if sa.satisfiable_on(f, first, NAMES):
            ref = tuple(r for r in NAMES if not sa.satisfiable_on(f"({f}) & F({r})", first, NAMES))
        else:
            ref = ()
        assert sa.forbidden_by_safety(f, first, NAMES) == ref, (f, first)
    assert sa.forbidden_by_safety("G !R0", "R0", NAMES) == ()  # infeasible from there
    assert sa.forbidden_by_safety("G !R0", "R0", NAMES, any_first=True) == ("R0",)


def test_spot_syntax_helpers() -> None:
    task = "GF(R2 & F R5) & G !R0"
    sa.prefix_verdict(task, ["R3"])  # translating rewrites Spot's cached formula in place ...
    assert sa.top_conjuncts(task) == ("G!R0", "GF(R2 & FR5)")  # ... the helpers do not see it
    assert sa.recurrence_body("GF(R2 & F R5)") == "R2 & FR5"
    assert sa.recurrence_body("FG R5") is None
    classes = {c: sa.mp_class(c) for c in sa.top_conjuncts("F R3 & FG R5 & G !R0 & GF R1")}
    assert classes == {"FR3": "G", "FGR5": "P", "G!R0": "S", "GFR1": "R"}


def test_recurrence_count_restarts_after_each_completion() -> None:
    labels = ["R3", "R2", "R6", "R5", "R2", "R5", "R5"]
    times = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert recurrence_count(labels, times, "R2 & F R5") == [3.0, 5.0]
    assert recurrence_count(labels, times, "R5") == [3.0, 5.0, 6.0]
    assert recurrence_count(labels, times, "R4") == []


# ---------------------------------------------------------------------- local task


def test_clean_tiny_run(tmp_path: Path) -> None:
    report = verify_run(tiny_run(tmp_path, []))
    assert report.ok, report.format_text()
    assert report.agent("1").check("local task").status == "pending"  # G !R0: not decided


def test_cosafe_pending_at_the_end(tmp_path: Path) -> None:
    report = verify_run(tiny_run(tmp_path, [], tasks={"1": "F R1 & G !R0"}))
    assert kinds(report) == ["co-safe obligation pending at the end"]
    assert report.violations[0].agent == "1" and report.violations[0].t == pytest.approx(T_END)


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


# ---------------------------------------------------------------------- services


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
    assert kinds(report) == ["service not finished by the end"]


def test_service_met_but_not_reported(tmp_path: Path) -> None:
    report = verify_run(_service_run(tmp_path, None))
    assert kinds(report) == ["service met but no finish reported"]
    assert report.violations[0].t == pytest.approx(0.5)


# ---------------------------------------------------------------------- formations


def _formation_run(tmp_path: Path, release: float, follower_dx: float = 0.0) -> Path:
    """Leader 2 asks 1 to hold (-0.3, 0); leader walks into R2 (its task F R2)."""

    def path(a: str, t: float) -> tuple[float, float]:
        if a == "2":
            return (3.2, 2.0) if t >= 0.5 else HOME["2"]
        if a == "1" and t >= 0.11:
            lx, ly = (3.2, 2.0) if t >= 0.5 else HOME["2"]
            return (lx - 0.3 - follower_dx, ly)
        return HOME[a]

    rows = []
    for k in range(11, int(round(release / DT)) + 1):
        t = round(k * DT, 6)
        lx, ly = path("2", t)
        fx, fy = path("1", t)
        mu = (lx - fx - 0.3) ** 2 + (ly - fy) ** 2
        rho = (6.0 - 1e-4) * math.exp(-20.0 * (t - 0.11)) + 1e-4
        rows.append((t, "2", "1", mu, rho, mu < rho, "F21"))
    events = [
        req(0.1, "2", "1", "formation", "F21"),
        reply(0.11, "1", "2", "formation", "F21"),
        ev(0.6, "region_enter", "2", region="R2"),
        ev(
            release, "formation_done", "2", peer="1", request="F21", round="F21#1", kind="formation"
        ),
        ev(release, "release_sent", "2", peer="1", request="F21", round="F21#1", kind="formation"),
        ev(round(release + DT, 6), "release_received", "1", peer="2", request="F21", round="F21#1"),
    ]
    rounds = [summary_round("F21", "2", "1", "formation", 0.1, 0.11, release)]
    return tiny_run(tmp_path, events, path=path, requests=rounds, formation_rows=rows)


def test_formation_clean(tmp_path: Path) -> None:
    report = verify_run(_formation_run(tmp_path, 0.6))
    assert report.ok, report.format_text()
    c = report.agent("2").check("formation F21#1")
    assert c.data["max_mu_over_rho"] == pytest.approx(0.0)
    assert c.data["met_at"] == pytest.approx(0.6)


def test_release_late(tmp_path: Path) -> None:
    report = verify_run(_formation_run(tmp_path, 0.8))
    assert kinds(report) == ["release late"]
    assert report.violations[0].amount == pytest.approx(0.2)


def test_follower_off_its_offset_the_whole_time(tmp_path: Path) -> None:
    """0.05 m off the offset: mu = 0.0025 exceeds rho(t) once the funnel has shrunk."""
    report = verify_run(_formation_run(tmp_path, 0.6, follower_dx=0.05))
    (v,) = report.of("formation error outside the funnel")
    rho_end = (6.0 - 1e-4) * math.exp(-20.0 * (0.6 - 0.11)) + 1e-4
    assert v.amount == pytest.approx(0.0025 / rho_end)  # worst at the release
    rho = lambda t: (6.0 - 1e-4) * math.exp(-20.0 * (t - 0.11)) + 1e-4  # noqa: E731
    first = next(k * DT for k in range(11, 61) if 0.0025 >= rho(k * DT))
    assert v.t == pytest.approx(first)
    assert report.of("log inconsistency") == []  # formation.csv was written consistently
    assert kinds(report) == ["formation error outside the funnel"]


# ---------------------------------------------------------------------- protocol rules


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


def test_region_events_must_match_the_trajectory(tmp_path: Path) -> None:
    report = verify_run(tiny_run(tmp_path, [ev(0.3, "region_enter", "2", region="R1")]))
    (v,) = report.of("log inconsistency")
    assert v.agent == "2" and "region events" in v.detail


# ---------------------------------------------------------------------- values and docs


def test_values_validate() -> None:
    with pytest.raises(ValueError, match="not finite"):
        Violation("1", math.nan, "x", None, "")
    with pytest.raises(ValueError, match="status"):
        CheckResult("c", "pass", "s", violations=(Violation("1", 0.0, "x", None, ""),))
    with pytest.raises(ValueError, match="ok"):
        Report(ok=True, agents=(), violations=[Violation("1", 0.0, "x", 1.0, "")])
    with pytest.raises(ValueError, match="latency"):
        Tolerances(latency=-1.0)
    assert Tolerances().resolved(0.02).finish_slack == pytest.approx(0.020001)


def test_json_of_a_failing_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tiny_run(tmp_path, [], tasks={"1": "F R1"})
    assert verify_pkg.main_verify(run, as_json=True) == verify_pkg.EXIT_VIOLATED
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is False
    assert data["violations"][0]["what"] == "co-safe obligation pending at the end"
    assert data["violations"][0]["amount"] is None


def test_every_public_function_is_documented() -> None:

    mods = [verify_pkg] + [
        getattr(verify_pkg, m)
        for m in (
            "consistency",
            "context",
            "formations",
            "local",
            "progress",
            "protocol",
            "report",
            "run",
            "services",
            "trace",
        )
    ]
    for mod in mods:
        assert mod.__doc__, mod.__name__
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                assert obj.__doc__ and obj.__doc__.strip(), f"{mod.__name__}.{name}"
    for name in (
        "top_conjuncts",
        "mp_class",
        "recurrence_body",
        "forbidden_by_safety",
    ):
        assert getattr(sa, name).__doc__, name
    assert CASE_STUDY.exists()
