"""From a :class:`~mascot.sim.world.RunResult` to a :class:`~mascot.runfiles.RunRecord`,
in memory.

Verification (:mod:`mascot.verify`) and figures (:mod:`mascot.viz`) read a
:class:`~mascot.runfiles.RunRecord`. :func:`to_record` builds the record that
:func:`~mascot.runfiles.load_run` would read back from the files
:func:`~mascot.sim.run.write_outputs` writes, without writing them: the same summary, the
same arrays (times rounded to the 6 decimals of the CSV files), the same events (numpy
values and tuples become what JSON gives back). ``tests/test_api.py`` checks the equality.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..runfiles import AgentTrajectory, FormationTrace, RunRecord, json_default
from .run import summary_of
from .world import RunResult

__all__ = ["to_record"]


def _file_time(t: float) -> float:
    """``t`` as trajectory.csv and formation.csv print it (6 decimals) and read it back."""
    return float(f"{float(t):.6f}")


def _as_json(obj: Any) -> Any:
    """``obj`` after a JSON round trip, as the files would give it back."""
    return json.loads(json.dumps(obj, allow_nan=False, default=json_default))


def to_record(result: RunResult, *, run_dir: str | Path | None = None) -> RunRecord:
    """The :class:`~mascot.runfiles.RunRecord` of a simulated run, without writing files.

    Equal, field by field, to ``load_run(d)`` after ``write_outputs(result, d)``: use it to
    verify (:func:`mascot.verify.verify_record`) or draw (:mod:`mascot.viz`) a run straight
    from memory.

    Parameters
    ----------
    result
        What :func:`~mascot.sim.world.simulate` returned.
    run_dir
        What the record gives as its directory in messages and reports (nothing is read or
        written there); default ``<NAME>`` with the scenario's name.

    Returns
    -------
    RunRecord
        Summary, trajectories (scenario order), events (time order) and formation traces
        (order of first appearance), as :func:`~mascot.runfiles.load_run` returns them.
    """
    summary = _as_json(summary_of(result))
    agents = [a["id"] for a in summary["scenario"]["agents"]]
    cols: dict[str, tuple[list[float], list[float], list[float], list[str], list[str]]] = {
        a: ([], [], [], [], []) for a in agents
    }
    thetas: dict[str, list[float]] = {}
    for row in result.trajectory:
        t, agent, x, y, mode, goal = row[:6]
        theta = row[6] if len(row) > 6 else None
        c = cols.setdefault(str(agent), ([], [], [], [], []))
        c[0].append(_file_time(t))
        c[1].append(float(x))
        c[2].append(float(y))
        c[3].append(str(mode))
        c[4].append("" if goal is None else str(goal))
        thetas.setdefault(str(agent), []).append(math.nan if theta is None else float(theta))
    trajectories = {
        a: AgentTrajectory.from_columns(a, *c, thetas.get(a, [])) for a, c in cols.items()
    }
    events = []
    for ev in result.events:
        obj: dict[str, Any] = {
            "t": float(ev["t"]),
            "type": str(ev["type"]),
            "agent": str(ev["agent"]),
        }
        obj.update((k, v) for k, v in ev.items() if k not in obj)
        events.append(_as_json(obj))
    forms: dict[str, tuple[str, str, list[float], list[float], list[float], list[bool]]] = {}
    for t, leader, follower, mu, rho, h, request in result.formation:
        f = forms.setdefault(str(request), (str(leader), str(follower), [], [], [], []))
        f[2].append(_file_time(t))
        f[3].append(float(mu))
        f[4].append(float(rho))
        f[5].append(bool(h))
    formations = {name: FormationTrace.from_columns(name, *f) for name, f in forms.items()}
    where = Path(run_dir) if run_dir is not None else Path(f"<{result.scenario.name}>")
    return RunRecord(
        run_dir=where,
        summary=summary,
        trajectories=trajectories,
        events=tuple(events),
        formations=formations,
    )
