"""From a :class:`~mascot.sim.world.RunResult` to the files of docs/outputs.md."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import runfiles
from .world import RunResult

__all__ = ["summary_of", "write_outputs", "request_timeline"]

log = logging.getLogger(__name__)


def request_timeline(scenario: Any, events: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per request round, from the events: sent, confirmed, finished.

    Requests that were never sent appear once with ``null`` times. For a formation,
    ``finished_at`` is when the leader met its formation task and sent the release.

    Parameters
    ----------
    scenario
        The scenario (its ``requests``).
    events
        The run's events, in time order.
    """
    specs = {r.name: r for r in scenario.requests}
    rounds: dict[str, dict[str, Any]] = {}
    for e in events:
        key = e.get("round")
        if key is None or e.get("request") not in specs:
            continue
        entry = rounds.setdefault(key, _entry(specs[e["request"]], key))
        kind = e["type"]
        if kind == "request_sent" and entry["sent_at"] is None:
            entry["sent_at"] = e["t"]
        elif kind == "request_confirmed" and entry["confirmed_at"] is None:
            entry["confirmed_at"] = e["t"]
        elif kind in ("service_done", "formation_done") and entry["finished_at"] is None:
            entry["finished_at"] = e["t"]
    out = sorted(
        rounds.values(), key=lambda r: (r["sent_at"] is None, r["sent_at"] or 0.0, r["round"])
    )
    seen = {r["name"] for r in out}
    out += [_entry(spec, None) for spec in scenario.requests if spec.name not in seen]
    return out


def _entry(spec: Any, key: str | None) -> dict[str, Any]:
    return {
        "name": spec.name,
        "round": key,
        "from": spec.from_,
        "to": spec.to,
        "kind": spec.kind,
        "task": spec.task,
        "sent_at": None,
        "confirmed_at": None,
        "finished_at": None,
    }


def summary_of(result: RunResult) -> dict[str, Any]:
    """The ``summary.json`` object of a run.

    Parameters
    ----------
    result
        The finished run.
    """
    initial = {e["agent"]: e["plan"] for e in result.events if e["type"] == "plan_initial"}
    agents = []
    for a in result.scenario.agents:
        last = result.plans.get(a.id)
        agents.append(
            {
                "id": a.id,
                "initial_plan": initial.get(a.id),
                "final_plan": None if last is None else last.remaining(),
                "replans": 0 if last is None else last.replans,
            }
        )
    return {
        "scenario": result.scenario.resolved(),
        "requests": request_timeline(result.scenario, result.events),
        "agents": agents,
        "dt": result.dt,
        "horizon": result.horizon,
        "max_normalised_error": result.max_mu_hat,
    }


def write_outputs(
    result: RunResult, out_dir: str | Path, *, figures: bool = True, progress: bool = False
) -> dict[str, Any]:
    """Write trajectory.csv, events.jsonl, formation.csv, summary.json (and figures/).

    Every file is written atomically (:mod:`mascot.runfiles`). Returns the summary.

    Parameters
    ----------
    result
        The finished run.
    out_dir
        The run directory (created when missing).
    figures
        Also render the figures into ``out_dir/figures``.
    progress
        Show a progress bar on a terminal while the animation renders.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summary_of(result)
    runfiles.write_trajectory(out / runfiles.TRAJECTORY_FILE, result.trajectory)
    runfiles.write_events(out / runfiles.EVENTS_FILE, result.events)
    runfiles.write_formation(out / runfiles.FORMATION_FILE, result.formation)
    runfiles.write_summary(out / runfiles.SUMMARY_FILE, summary)
    if figures:
        from ..viz import render_all

        render_all(runfiles.load_run(out), out, progress=progress)
    return summary
