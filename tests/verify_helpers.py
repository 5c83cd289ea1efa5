"""Small hand-made runs for the mascot.verify unit tests: three agents, 1 s at 0.01 s."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest

from mascot.run import (
    EVENTS_FILE,
    FORMATION_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
    write_events,
    write_formation,
    write_summary,
    write_trajectory,
)
from mascot.scenario import parse_scenario
from mascot.verify import Report


@pytest.fixture(autouse=True)
def no_fsync(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test runs are scratch copies: skip the writers' fsync (durability is tested in
    test_run.py), which dominates the time of a tampered copy on a busy disk."""
    monkeypatch.setattr(os, "fsync", lambda fd: None)


@pytest.fixture(autouse=True)
def tiny_speed_validated(monkeypatch: pytest.MonkeyPatch) -> None:
    """The small runs' scenario is validated with the speed cap it was validated with (see
    :func:`tiny_scenario`): the ``records`` check re-applies the scenario rules to
    summary.json's scenario, and its raised cap is outside them on purpose."""
    from mascot import defaults
    from mascot.verify import records

    real = records.scenario_error

    def validated(scenario: dict[str, Any]) -> str | None:
        if scenario.get("name") != "tiny":
            return real(scenario)
        data = json.loads(json.dumps(scenario))
        if isinstance(data.get("controller"), dict):
            data["controller"]["speed"] = defaults.SPEED
        return real(data)

    monkeypatch.setattr(records, "scenario_error", validated)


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


def tiny_scenario(tasks: dict[str, str] | None = None) -> dict[str, Any]:
    tasks = tasks or {}
    ids = ["1", "2", "3"]
    reqs = []
    for a in ids:
        for b in ids:
            if a != b:
                reqs.append(
                    {
                        "name": f"S{a}{b}",
                        "from": a,
                        "to": b,
                        "kind": "service",
                        "task": "F R1",
                        "trigger": "repeat",
                    }
                )
                reqs.append(
                    {
                        "name": f"F{a}{b}",
                        "from": a,
                        "to": b,
                        "kind": "formation",
                        "task": "F R2",
                        "trigger": "repeat",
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
        "controller": {"k": 6.0},
    }
    resolved = parse_scenario(data).resolved()
    # The small runs teleport between regions: no speed cap worth the name. It is raised
    # after validation, since the sampled-data check (docs/control.md section 9) would
    # rightly reject a formation led at 1000 m/s.
    resolved["controller"]["speed"] = 1000.0
    return resolved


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
    mode: Callable[[str, float], str] | None = None,
) -> Path:
    """Three agents, 1 s at 0.01 s; positions from ``path`` (default: standing at HOME),
    hybrid modes from ``mode`` (default: ``nav``)."""
    out = tmp_path / "run"
    times = [round(k * DT, 6) for k in range(int(round(T_END / DT)) + 1)]
    rows = []
    for t in times:
        for a in ("1", "2", "3"):
            x, y = path(a, t) if path else HOME[a]
            rows.append((t, a, x, y, mode(a, t) if mode else "nav", ""))
    write_trajectory(out / TRAJECTORY_FILE, rows)
    events = list(events)
    planned = {e["agent"] for e in events if e["type"] == "plan_initial"}
    goals = {a: sorted({r[5] for r in rows if r[1] == a and r[5]}) for a in HOME}
    # every agent logs its initial plan (Section IV-D): here, the goals its path shows
    events += [
        ev(0.0, "plan_initial", a, plan={"prefix": goals[a], "suffix": []})
        for a in HOME
        if a not in planned
    ]
    events.sort(key=lambda e: e["t"])
    write_events(out / EVENTS_FILE, events)
    write_formation(out / FORMATION_FILE, formation_rows)
    scenario = tiny_scenario(tasks)
    listed = {q["name"] for q in requests}
    unsent = [  # summary.json lists every request never sent, with null times
        {**{k: q[k] for k in ("name", "from", "to", "kind", "task")}, "round": None}
        | dict.fromkeys(("sent_at", "confirmed_at", "finished_at"))
        for q in scenario["requests"]
        if q["name"] not in listed
    ]
    write_summary(
        out / SUMMARY_FILE,
        {
            "scenario": scenario,
            "requests": list(requests) + unsent,
            "agents": [
                {
                    "id": a,
                    "initial_plan": next(
                        e["plan"] for e in events if e["agent"] == a and e["type"] == "plan_initial"
                    ),
                    "final_plan": None,
                    "replans": sum(
                        1 for e in events if e["agent"] == a and e["type"] == "plan_changed"
                    ),
                }
                for a in HOME
            ],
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


#: LTL tasks the verify unit tests judge (local, progress, trace monitors), over NAMES.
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
