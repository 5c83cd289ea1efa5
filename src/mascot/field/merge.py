"""The run of a field team from its robots' journals: one
:class:`~mascot.run.record.RunRecord`, so that the run files of docs/outputs.md, ``mascot
verify``, ``figures`` and ``export --mcap`` serve field runs as they serve simulated ones.

Each robot's journal (:mod:`mascot.field.journal`) gives

* its trajectory rows: one per period, at the pose sample's own time stamp (``t`` of the
  robot's clock, not a common grid), body position, mode, goal and heading;
* its events, the records of the messages it dropped as out of range among them;
* for a follower, its formation rows: ``mu`` (Eq. (3)) from its own control point and its
  leader's, the leader's taken from the leader's journal at the follower's sample time
  (linear interpolation between the leader's samples), ``rho`` of Eq. (5) at that time;
* its last plan (summary.json's ``final_plan``, ``replans``).

Events are merged in time order: by their period's time ``k dt``, then by the time
stamp of the period's pose sample (when the robot actually ran the period: a late period
of one robot runs after the same period of another, and may answer a message that
period sent), then scenario order of the robots, then journal order.
summary.json's ``runtime`` part says ``clock = "field"`` and states what a judge of the
run needs: the age bound of neighbour poses, the clock-synchronisation bound assumed
(0 s for robots on one host, sharing its clock), and each robot's late and missed periods.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..agent import PlanStatus
from ..control.formation import FormationLaw
from ..errors import RunDirError
from ..run.record import FormationRow, RunRecord, TrajectoryRow
from ..run.summary import Summary
from ..scenario import Scenario
from .journal import JournalData, union_journals

__all__ = ["merge_journals", "FIELD_CLOCK"]

log = logging.getLogger(__name__)

FIELD_CLOCK = "field"
"""summary.json's ``runtime.clock`` of a field run."""


def _by_robot(scenario: Scenario, journals: Sequence[JournalData]) -> dict[str, JournalData]:
    ids = [a.id for a in scenario.agents]
    copies: dict[str, list[JournalData]] = {}
    for j in journals:
        aid = j.head["agent"]
        if aid not in ids:
            raise RunDirError(f"journal of {aid!r}: no such agent in scenario {scenario.name}")
        copies.setdefault(aid, []).append(j)
    out = {aid: union_journals(cs) for aid, cs in copies.items()}
    runs = {str(j.head.get("run")) for j in out.values()}
    if len(runs) > 1:
        raise RunDirError(f"journals of different runs: {', '.join(sorted(runs))}")
    return out


def _periods(j: JournalData) -> list[dict[str, Any]]:
    """The entries in period order, the last written of each period kept."""
    seen: dict[int, dict[str, Any]] = {}
    for e in j.entries:
        seen[int(e["k"])] = e
    return [seen[k] for k in sorted(seen)]


def _microseconds_up(seconds: float) -> float:
    """``seconds`` rounded up to the microsecond (a bound stays a bound), after the float
    noise of a difference of two times is rounded away."""
    return math.ceil(round(seconds * 1e6, 3)) / 1e6


def _points(entries: Sequence[Mapping[str, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.array([float(e["pose"]["t"]) for e in entries])
    x = np.array([float(e["pose"]["point"][0]) for e in entries])
    y = np.array([float(e["pose"]["point"][1]) for e in entries])
    return t, x, y


def merge_journals(
    scenario: Scenario,
    journals: Sequence[JournalData],
    *,
    horizon: float | None = None,
    runtime: Mapping[str, Any] | None = None,
) -> RunRecord:
    """The run's record from its robots' journals.

    Parameters
    ----------
    scenario
        The scenario the robots ran.
    journals
        The robots' journals (a robot without one has no samples); several copies of
        one robot's journal (its own, a recorder's) are one journal, their union
        (:func:`~mascot.field.journal.union_journals`).
    horizon
        The horizon recorded (default: the robots' own, their journals' heads say it;
        else the scenario's).
    runtime
        More of summary.json's ``runtime`` part (e.g. the team, the pace).

    Raises
    ------
    RunDirError
        A journal of an agent the scenario does not have, copies of one robot's journal
        that disagree, or journals of different runs.
    """
    ids = [a.id for a in scenario.agents]
    order = {a: i for i, a in enumerate(ids)}
    by = _by_robot(scenario, journals)
    periods = {a: _periods(j) for a, j in by.items()}
    trajectory: list[tuple[int, TrajectoryRow]] = []
    events: list[tuple[float, float, int, int, dict[str, Any]]] = []
    formation: list[FormationRow] = []
    plans: dict[str, PlanStatus | None] = {a: None for a in ids}
    max_mu_hat: dict[str, float] = {}
    offsets: dict[str, float] = {}
    leader_points = {a: _points(es) for a, es in periods.items() if es}
    n = 0
    aid, k = "", -1
    try:
        for aid, entries in periods.items():
            for e in entries:
                k = int(e["k"])
                pose = e["pose"]
                # how far the pose's stamp (the trajectory's t) is from the period's time
                # k dt the agent stepped at and stamps its events with: the period starts a
                # little late, a ROS 2 robot's odometry is stamped before the period reads
                # it; verify widens the robot's time slack by it (verify.field)
                offset = abs(float(pose["t"]) - float(e["obs"]["t"]))
                offsets[aid] = max(offsets.get(aid, 0.0), offset)
                theta = pose.get("theta")
                trajectory.append(
                    (
                        order[aid],
                        (
                            float(pose["t"]),
                            aid,
                            float(pose["body"][0]),
                            float(pose["body"][1]),
                            str(e["mode"]),
                            e.get("goal"),
                            None if theta is None else float(theta),
                        ),
                    )
                )
                for ev in e.get("events", ()):
                    events.append((float(ev["t"]), float(pose["t"]), order[aid], n, ev))
                    n += 1
                if "plan" in e:
                    p = e["plan"]
                    plans[aid] = PlanStatus(
                        tuple(p["prefix"]), tuple(p["suffix"]), int(p["replans"])
                    )
                f = e.get("formation")
                if f is not None:
                    row = _formation_row(aid, float(pose["t"]), pose["point"], f, leader_points)
                    if row is not None:
                        formation.append(row)
                        key = f"{row[1]}->{aid}"
                        max_mu_hat[key] = max(max_mu_hat.get(key, 0.0), row[3] / row[4])
    except (KeyError, IndexError, TypeError, ValueError) as err:
        why = f"{type(err).__name__}: {str(err)[:200]}"
        raise RunDirError(f"journal of robot {aid}: period {k}: unreadable ({why})") from None
    trajectory.sort(key=lambda r: (r[1][0], r[0]))
    events.sort(key=lambda e: (e[0], e[1], e[2], e[3]))
    formation.sort(key=lambda r: r[0])
    evs = [e[4] for e in events]
    rows = [r[1] for r in trajectory]
    heads = {float(j.head["horizon"]) for j in by.values() if "horizon" in j.head}
    end = horizon if horizon is not None else (max(heads) if heads else scenario.horizon)
    rt: dict[str, Any] = {
        "clock": FIELD_CLOCK,
        "run": next((str(j.head.get("run")) for j in by.values()), None),
        # the names verify reads (docs/verification.md, "Field runs")
        "age_bound": max((float(j.head.get("max_age", 0.0)) for j in by.values()), default=0.0),
        "clock_sync": max(
            (float(j.head.get("clock_sync_bound", 0.0)) for j in by.values()), default=0.0
        ),
        "t_end": max((r[0] for r in rows), default=0.0),
        "robots": {
            a: {
                "periods": len(periods.get(a, ())),
                "ended": bool(by[a].end) if a in by else False,
                **{k: v for k, v in (by[a].end if a in by else {}).items()},
                "max_stamp_offset_s": _microseconds_up(offsets.get(a, 0.0)),
            }
            for a in ids
        },
        "late_periods": sum(int(by[a].end.get("late", 0)) for a in by),
        "missed_periods": sum(int(by[a].end.get("missed", 0)) for a in by),
        **dict(runtime or {}),
    }
    summary = Summary.build(
        scenario,
        evs,
        plans,
        dt=scenario.controller.dt,
        horizon=end,
        max_normalised_error=max_mu_hat,
        runtime=rt,
    )
    return RunRecord.from_logs(summary, rows, evs, formation, agents=ids)


def _formation_row(
    follower: str,
    t: float,
    point: Sequence[float],
    f: Mapping[str, Any],
    leader_points: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> FormationRow | None:
    """One formation.csv row of ``follower`` at its sample time ``t``."""
    law_fields = dict(f["law"])
    law_fields["offset"] = tuple(law_fields["offset"])
    law = FormationLaw(**law_fields)
    lp = leader_points.get(law.leader)
    if lp is None:
        return None
    lt, lx, ly = lp
    pl = (float(np.interp(t, lt, lx)), float(np.interp(t, lt, ly)))
    mu = float(law.mu(pl, (float(point[0]), float(point[1]))))
    rho = float(law.rho(t))
    return (t, law.leader, follower, mu, rho, mu < rho, str(f["request"]))
