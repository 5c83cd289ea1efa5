"""A synthetic run directory for the reader, figure and export tests: four agents on
piecewise-linear paths, two formations inside their funnels, services and a denial, written
with the run-file writers (docs/outputs.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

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

DT = 0.05
HORIZON = 20.0

# ------------------------------------------------------------------ a synthetic run
# Loosely the paper's Section V-B: F43 on [0.1, 5.5], S12 on [0.6, 4.2], S31 on [0.6, 7.1],
# F24 on [7.7, 9.4], S13 confirmed at 5.5 and unfinished, F31 sent at 14.8 and denied.

KNOTS = {  # agent -> (times, points): piecewise-linear paths between region centres
    "1": (
        [0, 3.5, 7.1, 11, 15, 20],
        [(0.3, 0.5), (2.45, 0.45), (0.42, 0.62), (0.75, 2.0), (2.2, 3.2), (0.46, 3.36)],
    ),
    "2": (
        [0, 4.2, 7.7, 9.4, 14, 20],
        [(3.8, 0.5), (0.46, 3.0), (1.2, 2.9), (0.42, 0.9), (2.2, 3.55), (2.7, 3.3)],
    ),
    "3": ([0, 6, 10, 14.8, 20], [(2.0, 3.5), (3.0, 2.5), (3.57, 0.69), (2.2, 3.55), (3.4, 0.9)]),
    "4": ([0, 5.5, 7.7, 12, 20], [(0.3, 3.5), (3.3, 0.8), (1.9, 2.6), (0.75, 2.0), (2.7, 0.5)]),
}
FORMATIONS = [  # name, leader, follower, confirmed, released, offset, rho0, rho_inf, rate, decay
    ("F43", "4", "3", 0.1, 5.5, (0.3, 0.0), 7.0, 1e-4, 10.0, 8.0),
    ("F24", "2", "4", 7.7, 9.4, (-0.5, 0.0), 6.0, 1e-4, 3.0, 4.0),
]


def _base_path(agent: str, t: np.ndarray) -> np.ndarray:
    kt, pts = KNOTS[agent]
    pts = np.array(pts)
    return np.column_stack((np.interp(t, kt, pts[:, 0]), np.interp(t, kt, pts[:, 1])))


def _goal(agent: str, t: float, names: dict[tuple[float, float], str]) -> str:
    kt, pts = KNOTS[agent]
    k = int(np.searchsorted(kt, t, side="right"))
    return names.get(tuple(pts[min(k, len(pts) - 1)]), "")


def build_synthetic_run(out: Path, scenario: dict) -> dict:
    """Write a realistic run directory into ``out`` with the writers; return the inputs."""
    t = np.round(np.arange(0.0, HORIZON + DT / 2, DT), 9)
    agents = [a["id"] for a in scenario["agents"]]
    pos = {a: _base_path(a, t) for a in agents}
    mode = {a: np.array(["nav"] * t.size, dtype=object) for a in agents}
    form_rows = []
    for name, lead, fol, t0, t1, c, rho0, rho_inf, rate, decay in FORMATIONS:
        on = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        k0 = int(np.argmax(on))
        e0 = pos[lead][k0] - np.array(c) - pos[fol][k0]
        s = t[on] - t[k0]
        decay_e = np.maximum(np.exp(-decay * s), 3e-3)  # down to a floor, as numerics do
        pos[fol][on] = pos[lead][on] - np.array(c) - e0 * decay_e[:, None]
        mode[fol][on] = "form"
        after = t > t1 + 1e-9  # back to its own path smoothly after the release
        k1 = int(np.nonzero(on)[0][-1])
        gap = pos[fol][k1] - _base_path(fol, t[k1 : k1 + 1])[0]
        pos[fol][after] += gap * np.exp(-(t[after] - t[k1]) / 0.5)[:, None]
        for k in np.nonzero(on)[0]:
            e = pos[lead][k] - pos[fol][k] - np.array(c)
            mu = float(e @ e)
            rho = (rho0 - rho_inf) * math.exp(-rate * (t[k] - t[k0])) + rho_inf
            assert mu < rho, (name, t[k], mu, rho)
            form_rows.append((float(t[k]), lead, fol, mu, rho, mu / rho < 1.0, name))
    form_rows.sort(key=lambda r: r[0])

    names = {tuple(r["center"]): r["name"] for r in scenario["regions"]}
    traj_rows = []
    for k, tk in enumerate(t):
        for a in agents:
            goal = "" if mode[a][k] == "form" else _goal(a, float(tk), names)
            traj_rows.append(
                (float(tk), a, float(pos[a][k, 0]), float(pos[a][k, 1]), str(mode[a][k]), goal)
            )

    ev = [
        {
            "t": 0.0,
            "type": "plan_initial",
            "agent": a,
            "plan": {"prefix": ["R2", "R5"], "suffix": ["R3", "R6"]},
        }
        for a in agents
    ]
    centres = np.array([r["center"] for r in scenario["regions"]])
    radii = np.array([r["radius"] for r in scenario["regions"]])
    for a in agents:  # region enter / leave from the trajectories (no dwell: synthetic)
        d2 = ((pos[a][:, None, :] - centres[None]) ** 2).sum(axis=2)
        inside = d2 <= radii**2
        label = np.where(inside.any(axis=1), inside.argmax(axis=1), -1)
        for k in range(1, t.size):
            if label[k] != label[k - 1]:
                if label[k - 1] >= 0:
                    ev.append(
                        {
                            "t": float(t[k]),
                            "type": "region_leave",
                            "agent": a,
                            "region": scenario["regions"][label[k - 1]]["name"],
                        }
                    )
                if label[k] >= 0:
                    ev.append(
                        {
                            "t": float(t[k]),
                            "type": "region_enter",
                            "agent": a,
                            "region": scenario["regions"][label[k]]["name"],
                        }
                    )

    def proto(tt, typ, agent, peer, req, kind, **kw):
        ev.append(
            {"t": tt, "type": typ, "agent": agent, "peer": peer, "request": req, "kind": kind, **kw}
        )

    proto(0.1, "request_sent", "4", "3", "F43", "formation", msg_id=1, distance=0.9)
    proto(0.1, "request_confirmed", "3", "4", "F43", "formation", msg_id=2)
    ev.append({"t": 0.1, "type": "mode_changed", "agent": "3", "mode": "form"})
    for req, frm, to in (("S12", "1", "2"), ("S31", "3", "1")):
        proto(0.6, "request_sent", frm, to, req, "service", msg_id=3)
        proto(0.6, "request_confirmed", to, frm, req, "service", msg_id=4)
        ev.append(
            {
                "t": 0.6,
                "type": "plan_changed",
                "agent": to,
                "reason": f"service {req}",
                "plan": {"prefix": ["R6"], "suffix": ["R2", "R5"]},
            }
        )
    proto(4.2, "service_done", "2", "1", "S12", "service", msg_id=5)
    proto(5.5, "formation_done", "4", "3", "F43", "formation")
    proto(5.5, "release_sent", "4", "3", "F43", "formation", msg_id=6)
    proto(5.5, "release_received", "3", "4", "F43", "formation", msg_id=6)
    proto(5.5, "request_sent", "1", "3", "S13", "service", msg_id=7)
    proto(5.5, "request_confirmed", "3", "1", "S13", "service", msg_id=8)
    proto(7.1, "service_done", "1", "3", "S31", "service", msg_id=9)
    proto(7.7, "request_sent", "2", "4", "F24", "formation", msg_id=10)
    proto(7.7, "request_confirmed", "4", "2", "F24", "formation", msg_id=11)
    proto(9.4, "formation_done", "2", "4", "F24", "formation")
    proto(9.4, "release_sent", "2", "4", "F24", "formation", msg_id=12)
    proto(14.8, "request_sent", "3", "1", "F31", "formation", msg_id=13)
    proto(
        14.8,
        "request_denied",
        "1",
        "3",
        "F31",
        "formation",
        msg_id=14,
        reason="serving a formation",
    )
    ev.append({"t": 15.0, "type": "message_dropped", "agent": "2", "peer": "1", "msg_id": 15})
    ev.sort(key=lambda e: e["t"])

    def req(name, frm, to, kind, task, s, c, f):
        return {
            "name": name,
            "from": frm,
            "to": to,
            "kind": kind,
            "task": task,
            "sent_at": s,
            "confirmed_at": c,
            "finished_at": f,
        }

    summary = {
        "scenario": scenario,
        "requests": [
            req("F43", "4", "3", "formation", "F R3", 0.1, 0.1, 5.5),
            req("S12", "1", "2", "service", "F R6", 0.6, 0.6, 4.2),
            req("S31", "3", "1", "service", "F(R1 & F R2)", 0.6, 0.6, 7.1),
            req("S13", "1", "3", "service", "F(R2 & F R5)", 5.5, 5.5, None),
            req("F24", "2", "4", "formation", "F R2", 7.7, 7.7, 9.4),
            req("F31", "3", "1", "formation", "F R5", 14.8, None, None),
        ],
        "agents": [
            {
                "id": a,
                "initial_plan": {"prefix": ["R2"], "suffix": ["R3"]},
                "final_plan": {"prefix": [], "suffix": ["R3"]},
            }
            for a in agents
        ],
        "dt": DT,
        "horizon": HORIZON,
        "verdict": "pending",
    }
    write_summary(out / SUMMARY_FILE, summary)
    write_trajectory(out / TRAJECTORY_FILE, traj_rows)
    write_events(out / EVENTS_FILE, ev)
    write_formation(out / FORMATION_FILE, form_rows)
    return {"summary": summary, "trajectory": traj_rows, "events": ev, "formation": form_rows}
