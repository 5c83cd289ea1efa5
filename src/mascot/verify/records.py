"""The run check ``records``: every file of the run against every other it can be compared
with, where the per-agent checks do not already compare them (docs/verification.md).

* **The embedded scenario** (summary.json's ``scenario``) is itself valid by the rules
  ``mascot plan`` applies to a scenario file (:func:`mascot.scenario.parse_scenario`), and
  agrees with what the events record: a message dropped ``out of range`` was farther than
  the scenario's ``comm_radius`` ``r`` (Section III-A).
* **The derived tables**: summary.json's ``requests`` is what
  :func:`mascot.run.summary.request_timeline` derives from the events and the scenario, in
  every field of every entry (its times, and rounds the events show sent or confirmed,
  are compared by :mod:`~mascot.verify.consistency`), with no entry the events lack; its
  ``agents`` lists the scenario's agents in order, each with the plan of its
  ``plan_initial`` event and at least as many ``replans`` as it logged ``plan_changed``
  events (the agent records a changed plan once per period, however often it replanned).
* **The plan records** (Section IV-D): every agent logs one ``plan_initial`` at its first
  sample, before any ``plan_changed`` (another only after its ``agent_rejoined``: a
  process restarted without its journal plans afresh); every plan names regions of the
  scenario; and every navigation goal trajectory.csv logs is a region of the plan in force
  at that sample (the agent steers to the next region of its plan).

Events of a type the format does not define, or naming a request the scenario lacks, are
refused when the run is read (:func:`mascot.run.read.load_run`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..run.summary import REQUEST_TIMES, request_timeline
from .context import RunContext
from .report import CheckResult, Violation, status_of

__all__ = ["check_records"]

log = logging.getLogger(__name__)

INVALID_SCENARIO = "summary.json's scenario is invalid"
SCENARIO_DISAGREES = "summary.json's scenario disagrees with the events"
TABLE_DISAGREES = "summary.json disagrees with the events"
PLAN_RECORDS = "plan records inconsistent"

_OUT_OF_RANGE = "out of range"


def scenario_error(scenario: Mapping[str, Any]) -> str | None:
    """Why a resolved scenario is not a valid scenario file's, by the rules ``mascot plan``
    applies (:func:`mascot.scenario.parse_scenario`); None when it is valid.

    Parameters
    ----------
    scenario
        summary.json's ``scenario``.
    """
    from ..scenario import parse_scenario

    try:
        parse_scenario(dict(scenario), source="summary.json: scenario")
    except ScenarioError as err:
        return str(err)
    return None


def _scenario_valid(ctx: RunContext) -> list[Violation]:
    why = scenario_error(ctx.run.scenario)
    return [] if why is None else [Violation("", 0.0, INVALID_SCENARIO, None, why)]


def _drops(ctx: RunContext) -> list[Violation]:
    out = []
    r = ctx.comm_radius
    for e in ctx.run.events:
        if e["type"] != "message_dropped":
            continue
        d = e.get("distance")
        if not isinstance(d, int | float) or isinstance(d, bool):
            continue
        # a drop is a finding only where the distance it records is inside r beyond the
        # slack (a field run's slack is its two robots' position uncertainty at the drop,
        # verify.field)
        eps = ctx.tol.distance + _drop_slack(ctx, e)
        if e.get("reason") == _OUT_OF_RANGE and float(d) < r - eps:
            out.append(
                Violation(
                    str(e["agent"]),
                    float(e["t"]),
                    SCENARIO_DISAGREES,
                    float(d) - r,
                    f"message_dropped at {e['t']:.3f} s ({e.get('msg_type')} to "
                    f"{e.get('peer')}): reason {e.get('reason')!r} at distance {float(d):.6g} m, "
                    f"the scenario's comm_radius is {r:g} m",
                )
            )
    return out


def _drop_slack(ctx: RunContext, e: Mapping[str, Any]) -> float:
    """:meth:`~mascot.verify.context.RunContext.pair_slack` of a drop's two robots at its
    time; the receiver's own alone when the peer is not an agent of the run."""
    a, p, t = str(e["agent"]), e.get("peer"), float(e["t"])
    if ctx.field is None:
        return 0.0
    if p in ctx.run.trajectories:
        return float(ctx.pair_slack(a, str(p), t))
    return 2.0 * float(ctx.field.slack_at(a, t))


def _specs(scenario: Mapping[str, Any]) -> list[SimpleNamespace]:
    reqs = scenario.get("requests") or []
    return [
        SimpleNamespace(
            name=q.get("name"),
            from_=q.get("from"),
            to=q.get("to"),
            kind=q.get("kind"),
            task=q.get("task"),
        )
        for q in reqs
        if isinstance(q, Mapping)
    ]


def _entry_key(q: Mapping[str, Any]) -> tuple[str, str]:
    return (str(q.get("round")), str(q.get("name")) if q.get("round") is None else "")


def _requests_table(ctx: RunContext) -> list[Violation]:
    derived = request_timeline(SimpleNamespace(requests=_specs(ctx.run.scenario)), ctx.run.events)
    logged = list(ctx.run.requests)
    out = []
    want = {_entry_key(q): q for q in derived}
    have: dict[tuple[str, str], Mapping[str, Any]] = {}
    for k, q in enumerate(logged):
        key = _entry_key(q)
        if key in have:
            continue  # listed twice: the log-consistency check reports it
        have[key] = q
        ref = want.get(key)
        if ref is None:
            out.append(
                Violation(
                    str(q.get("from", "")),
                    0.0,
                    TABLE_DISAGREES,
                    None,
                    f"summary.json requests[{k}] (round {q.get('round')}, request "
                    f"{q.get('name')}): no such round in events.jsonl",
                )
            )
            continue
        for field, v in ref.items():
            if field in REQUEST_TIMES:
                continue  # compared with the events by the log-consistency check
            got = q.get(field)
            same = got == v or (
                isinstance(got, int | float)
                and isinstance(v, int | float)
                and abs(float(got) - float(v)) <= ctx.tol.time_eps
            )
            if not same:
                out.append(
                    Violation(
                        str(q.get("from", "")),
                        float(v) if isinstance(v, int | float) else 0.0,
                        TABLE_DISAGREES,
                        None,
                        f"summary.json requests[{k}].{field} = {got!r}; derived from "
                        f"events.jsonl and the scenario: {v!r} (round {ref.get('round')})",
                    )
                )
    for key, ref in want.items():
        if key not in have and ref["sent_at"] is None and ref["confirmed_at"] is None:
            # a round sent or confirmed but not listed: the log-consistency check says so
            what = f"round {ref['round']}" if ref["round"] else f"request {ref['name']}"
            out.append(
                Violation(
                    str(ref.get("from", "")),
                    float(ref.get("sent_at") or 0.0),
                    TABLE_DISAGREES,
                    None,
                    f"summary.json requests lists no entry for {what}, which events.jsonl "
                    "and the scenario give",
                )
            )
    return out


def _plans(ctx: RunContext) -> dict[str, list[tuple[float, str, Any]]]:
    out: dict[str, list[tuple[float, str, Any]]] = {a: [] for a in ctx.agents}
    for e in ctx.run.events:
        if e["type"] in ("plan_initial", "plan_changed") and e["agent"] in out:
            out[e["agent"]].append((float(e["t"]), e["type"], e.get("plan")))
    return out


def _plan_regions(plan: Any) -> list[str] | None:
    """The regions of a logged plan (``prefix`` then ``suffix``), None if malformed."""
    if not isinstance(plan, Mapping):
        return None
    names: list[str] = []
    for part in ("prefix", "suffix"):
        seq = plan.get(part)
        if not isinstance(seq, list) or not all(isinstance(x, str) for x in seq):
            return None
        names += seq
    return names


def _agents_table(
    ctx: RunContext, plans: Mapping[str, list[tuple[float, str, Any]]]
) -> list[Violation]:
    out = []
    table = ctx.run.summary.agents
    ids = [str(e.get("id")) if isinstance(e, Mapping) else None for e in table]
    if ids != list(ctx.agents):
        return [
            Violation(
                "",
                0.0,
                TABLE_DISAGREES,
                None,
                f"summary.json agents lists {ids}, the scenario's agents are {list(ctx.agents)}",
            )
        ]
    for entry in table:
        a = str(entry["id"])
        # the last plan_initial (after a restart, the process's new one), as the run wrote
        initial = next((p for _, typ, p in reversed(plans[a]) if typ == "plan_initial"), None)
        changes = sum(1 for _, typ, _ in plans[a] if typ == "plan_changed")
        replans = entry.get("replans")
        if entry.get("initial_plan") != initial:
            out.append(
                Violation(
                    a,
                    0.0,
                    TABLE_DISAGREES,
                    None,
                    f"summary.json agents[{a}].initial_plan = {entry.get('initial_plan')!r}; "
                    f"its plan_initial event gives {initial!r}",
                )
            )
        # each plan_changed records at least one replan (several in one period: one event)
        if not isinstance(replans, int) or isinstance(replans, bool) or replans < changes:
            out.append(
                Violation(
                    a,
                    0.0,
                    TABLE_DISAGREES,
                    None,
                    f"summary.json agents[{a}].replans = {replans!r}; events.jsonl logs "
                    f"{changes} plan_changed event(s), each at least one replan",
                )
            )
    return out


def _plan_records(
    ctx: RunContext, plans: Mapping[str, list[tuple[float, str, Any]]]
) -> list[Violation]:
    out = []
    names = set(ctx.regions.names)
    eps = ctx.tol.time_eps
    for a in ctx.agents:
        # events at k dt on the robot's clock, samples at its poses' (verify.field)
        eps = ctx.tol.time_eps + ctx.time_slack(a)
        tr = ctx.run.trajectories[a]
        recs = plans[a]
        initial = [r for r in recs if r[1] == "plan_initial"]
        t0 = float(tr.t[0])
        # a process restarted without its journal plans afresh: a plan_initial may follow
        # the agent's agent_rejoined, and only then
        rejoined = [float(e["t"]) for e in ctx.events_of_type("agent_rejoined") if e["agent"] == a]
        again = [
            t for t, typ, _ in initial[1:] if not any(recs[0][0] <= r <= t + eps for r in rejoined)
        ]
        if not initial or again or recs[0][1] != "plan_initial" or abs(recs[0][0] - t0) > eps:
            what = (
                "no plan_initial event"
                if not initial
                else f"a second plan_initial at {again[0]:.3f} s, with no agent_rejoined before it"
                if again
                else f"its first plan record is {recs[0][1]} at {recs[0][0]:.3f} s"
            )
            out.append(
                Violation(
                    a,
                    t0,
                    PLAN_RECORDS,
                    None,
                    f"{what}; an agent logs one plan_initial at its first sample ({t0:.3f} s), "
                    "before any plan_changed",
                )
            )
            continue
        for t, typ, plan in recs:
            regions = _plan_regions(plan)
            unknown = sorted({r for r in regions or [] if r not in names})
            if regions is None or unknown:
                why = (
                    "is not {prefix, suffix} lists of region names"
                    if regions is None
                    else (f"names {', '.join(unknown)}, not regions of the scenario")
                )
                out.append(
                    Violation(a, t, PLAN_RECORDS, None, f"{typ} at {t:.3f} s: the plan {why}")
                )
        starts = np.array([r[0] for r in recs])
        # the plans in force within the time slack of a sample: any of them may have set
        # its goal (a field run stamps samples and events on different instants)
        k_lo = np.maximum(np.searchsorted(starts, tr.t - eps, side="right") - 1, 0)
        k = np.searchsorted(starts, tr.t + eps, side="right") - 1
        # a sample's goal must be in one of the plans k_lo..k in force around it: the
        # membership of each goal in each plan once, then every sample at once
        goals, gid = np.unique(tr.goal, return_inverse=True)
        in_plan = [frozenset(_plan_regions(r[2]) or ()) for r in recs]
        member = np.array([[g in regs for g in goals.tolist()] for regs in in_plan], dtype=bool)
        member = member.reshape(len(recs), len(goals))
        span = k - k_lo  # -1: no plan yet
        ok = np.zeros(len(tr), dtype=bool)
        for d in range(int(span.max(initial=-1)) + 1):
            sel = span >= d
            ok[sel] |= member[k_lo[sel] + d, gid[sel]]
        need = (tr.goal != "") & (tr.mode != "form")
        bad = np.flatnonzero(need & ~ok).tolist()
        if bad:
            i = bad[0]
            out.append(
                Violation(
                    a,
                    float(tr.t[i]),
                    PLAN_RECORDS,
                    None,
                    f"trajectory.csv goal {tr.goal[i]} at {tr.t[i]:.3f} s ({len(bad)} sample(s)) "
                    f"is not a region of the plan in force ({recs[int(k[i])][1]} at "
                    f"{recs[int(k[i])][0]:.3f} s)",
                )
            )
    return out


def check_records(ctx: RunContext) -> CheckResult:
    """The run check ``records`` (see the module docstring).

    Parameters
    ----------
    ctx
        The run.

    Returns
    -------
    CheckResult
        ``pass``, or ``fail`` with one finding per disagreement.
    """
    plans = _plans(ctx)
    v = (
        _scenario_valid(ctx)
        + _drops(ctx)
        + _requests_table(ctx)
        + _agents_table(ctx, plans)
        + _plan_records(ctx, plans)
    )
    return CheckResult(
        "records",
        status_of(tuple(v), True),
        "agree: the scenario is valid and matches the events; summary.json's tables and the "
        "plan records match the events and trajectories"
        if not v
        else f"{len(v)} disagreement(s) between the run's files",
        violations=tuple(sorted(v, key=lambda x: x.t)),
    )
