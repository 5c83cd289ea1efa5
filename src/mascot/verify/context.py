"""What every check needs from a run, computed once: parameters, traces, look-ups.

:class:`Tolerances` holds the slack each comparison allows; :class:`RunContext` wraps a
:class:`~mascot.run.record.RunRecord` with the scenario's parameters (``r``, ``delta_d``,
the regions), every agent's :class:`~mascot.verify.trace.RegionTrace`, positions at
arbitrary times, and the request rounds with their events.

Two rules keep a doctored file from loosening its own judgement (docs/verification.md):

* **Tolerances never come from the file being judged.** The log period is the scenario's
  ``controller.dt``, bounded by the scenario format (at most :data:`LOG_PERIOD_BOUND`);
  summary.json's ``dt`` is only cross-checked against it and against the samples. A
  message delay claimed by a distributed run (``runtime.delay``) widens the latency only
  when the run bears it out: the radio delays every message, so no reply can come sooner
  than the delay (:func:`plausible_delay`). Its variable delay (``runtime.jitter``) widens
  it further only when the run shows variable delay: the exact transit times of the
  messages whose sending and receipt are both logged (a reply and its ``confirm_received``
  / ``deny_received``, a ``service_done`` and its ``done_received``, a ``release_sent`` and
  its ``release_received``) differ (:func:`plausible_jitter`).
* **Obligations come from the events.** Every round that events.jsonl shows confirmed is
  an obligation (:meth:`RunContext.obligations`), whatever summary.json lists; the two are
  compared by :mod:`~mascot.verify.consistency`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .. import defaults
from ..errors import RunDirError
from ..run.record import RunRecord
from ..scenario.limits import MAX_DT
from ..tolerances import LENGTH_EPS
from .trace import Regions, RegionTrace, positions_at, region_trace, sample_labels

__all__ = [
    "Tolerances",
    "RunContext",
    "round_key",
    "same_round",
    "plausible_delay",
    "plausible_jitter",
    "check_scenario_fields",
    "LOG_PERIOD_BOUND",
    "DEFAULT_SPEED",
]

log = logging.getLogger(__name__)

LOG_PERIOD_BOUND = MAX_DT
"""The largest control and log period the scenario format allows (``controller.dt``, s)."""
DEFAULT_SPEED = defaults.SPEED
"""The scenario format's default speed cap ``controller.speed`` (m/s)."""


@dataclass(frozen=True)
class Tolerances:
    """Slack of the comparisons (docs/verification.md, "Tolerances").

    Attributes
    ----------
    time_eps
        Times are logged with 6 decimals: two times closer than this are equal (s).
    finish_slack
        How far a reported finish or release may be from the first time the trace met the
        task (s). ``None``: one log period plus ``time_eps``.
    latency
        Message latency: a reply or delivery may follow its message by this much, and a
        leader learns of a confirmation this much later (s). ``None``: one log period (the
        simulator delivers in the next period), plus a plausible ``runtime.delay`` and
        ``runtime.jitter`` rounded up to whole periods, as the radio does
        (docs/runtime.md).
    distance
        Slack on the communication radius (m).
    numeric
        Agreement required between a logged number and its recomputation (absolute, and
        relative for larger values), for the log-consistency checks.
    speed
        Relative slack on the speed cap ``controller.speed`` between two samples: the
        sampled speed may exceed the cap by this fraction (the first-order step of the
        integrator, docs/verification.md).
    follower_speed
        The speed bound of a formation step, as a multiple of ``controller.speed``: the
        formation law (13) has no cap; 10 is twice the fastest follower of the golden runs.
    """

    time_eps: float = 1e-6
    finish_slack: float | None = None
    latency: float | None = None
    distance: float = LENGTH_EPS
    numeric: float = 1e-6
    speed: float = 0.05
    follower_speed: float = 10.0

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if v is not None and (not math.isfinite(v) or v < 0):
                raise ValueError(f"tolerance `{name}` must be a finite number >= 0, got {v}")

    def resolved(self, dt: float, delay: float = 0.0, jitter: float = 0.0) -> Tolerances:
        """These tolerances with the ``None`` ones filled in from the log period ``dt`` and
        a message ``delay`` and ``jitter`` already judged plausible.

        Parameters
        ----------
        dt
            The log period of trajectory.csv (s).
        delay
            A message delay already judged plausible (s), rounded up to whole periods as
            the radio does.
        jitter
            A variable message delay already judged plausible (s): a message is late by
            at most ``delay + jitter`` rounded up to whole periods, after the next period.
        """
        # the radio delivers in whole periods: a delay of 0.025 s at dt = 0.01 is 3 periods
        lat = dt * (1 + math.ceil((delay + jitter) / dt - self.time_eps))
        return Tolerances(
            time_eps=self.time_eps,
            finish_slack=dt + self.time_eps if self.finish_slack is None else self.finish_slack,
            latency=lat if self.latency is None else self.latency,
            distance=self.distance,
            numeric=self.numeric,
            speed=self.speed,
            follower_speed=self.follower_speed,
        )

    @property
    def slack(self) -> float:
        """``finish_slack`` (after :meth:`resolved`)."""
        return float(self.finish_slack or 0.0)

    @property
    def lat(self) -> float:
        """``latency`` (after :meth:`resolved`)."""
        return float(self.latency or 0.0)


def round_key(entry: Mapping[str, Any]) -> str:
    """The round a summary request entry or an event concerns (``round``, else its name).

    Parameters
    ----------
    entry
        A summary.json request entry or an event record.
    """
    r = entry.get("round")
    return str(r) if r else str(entry.get("request") or entry.get("name"))


def same_round(entry: Mapping[str, Any], event: Mapping[str, Any]) -> bool:
    """Whether ``event`` concerns the request round ``entry`` of summary.json: the same
    ``round`` when both name one, else the same request name.

    Parameters
    ----------
    entry
        A request entry of summary.json.
    event
        An event record of events.jsonl.
    """
    if entry.get("round") and event.get("round"):
        return str(entry["round"]) == str(event["round"])
    return str(entry.get("name")) == str(event.get("request"))


# ---------------------------------------------------------------------- scenario fields


def _fail(where: str, field: str, reason: str) -> RunDirError:
    return RunDirError(f"{where}: {field}: {reason}")


def _number(v: Any, where: str, field: str, *, positive: bool = True) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _fail(where, field, f"expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise _fail(where, field, f"{v!r} is not a finite number")
    if positive and f <= 0:
        raise _fail(where, field, f"expected a number > 0, got {v!r}")
    return f


def _point(v: Any, where: str, field: str) -> tuple[float, float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise _fail(where, field, f"expected [x, y], got {v!r}")
    return (
        _number(v[0], where, f"{field}[0]", positive=False),
        _number(v[1], where, f"{field}[1]", positive=False),
    )


def _obj(v: Any, where: str, field: str) -> Mapping[str, Any]:
    if not isinstance(v, dict):
        raise _fail(where, field, "missing" if v is None else "expected an object")
    return v


def check_scenario_fields(sc: Mapping[str, Any], where: str) -> None:
    """Check that the resolved scenario has every field the checks need, each finite.

    Parameters
    ----------
    sc
        summary.json's ``scenario`` (or the resolved original of ``--scenario``).
    where
        The file and key, for the message (e.g. ``run/summary.json: scenario``).

    Raises
    ------
    RunDirError
        One line naming the field and the reason: a missing ``workspace``, a non-finite or
        non-positive radius, an empty agent list, a formation without ``rho0``...
    """
    for key in ("comm_radius", "dwell_time", "horizon"):
        if key not in sc:
            raise _fail(where, key, "missing")
        _number(sc[key], where, key)
    ws = _obj(sc.get("workspace"), where, "workspace")
    _point(ws.get("center"), where, "workspace.center")
    _number(ws.get("radius"), where, "workspace.radius")
    _check_regions(sc.get("regions"), where)
    _check_agents(sc.get("agents"), where)
    _check_controller(sc.get("controller"), where)
    _check_requests(sc.get("requests", []), where)
    for k, a in enumerate(sc["agents"]):
        _formula(a["task"], where, f"agents[{k}].task")
    for k, q in enumerate(sc.get("requests", [])):
        _formula(q["task"], where, f"requests[{k}].task")


def _formula(task: str, where: str, field: str) -> None:
    """A task Spot can parse (one line naming the field otherwise)."""
    from .. import spot_adapter as sa
    from ..errors import FormulaError

    try:
        sa.top_conjuncts(task)
    except FormulaError as err:
        raise _fail(where, field, str(err)) from None


def _check_regions(regions: Any, where: str) -> None:
    if not isinstance(regions, list):
        raise _fail(where, "regions", "expected a list")
    names: set[str] = set()
    for k, r in enumerate(regions):
        f = f"regions[{k}]"
        r = _obj(r, where, f)
        if not isinstance(r.get("name"), str) or not r["name"] or r["name"] in names:
            raise _fail(where, f"{f}.name", f"expected a new non-empty name, got {r.get('name')!r}")
        names.add(r["name"])
        _point(r.get("center"), where, f"{f}.center")
        _number(r.get("radius"), where, f"{f}.radius")


def _check_agents(agents: Any, where: str) -> None:
    if not isinstance(agents, list) or not agents:
        raise _fail(where, "agents", "expected a non-empty list of agents")
    ids = {str(a.get("id")) for a in agents if isinstance(a, dict)}
    for k, a in enumerate(agents):
        f = f"agents[{k}]"
        a = _obj(a, where, f)
        if not isinstance(a.get("task"), str):
            raise _fail(where, f"{f}.task", f"expected a formula, got {a.get('task')!r}")
        _point(a.get("start"), where, f"{f}.start")
        nb = a.get("neighbors")
        if not isinstance(nb, list) or not all(isinstance(n, str) and n in ids for n in nb):
            raise _fail(where, f"{f}.neighbors", f"expected a list of agent ids, got {nb!r}")


def _check_controller(ctl: Any, where: str) -> None:
    if ctl is None:
        return
    ctl = _obj(ctl, where, "controller")
    for key in ("dt", "speed"):
        if key in ctl:
            _number(ctl[key], where, f"controller.{key}")
    if float(ctl.get("dt", LOG_PERIOD_BOUND)) > LOG_PERIOD_BOUND:
        raise _fail(where, "controller.dt", f"{ctl['dt']!r} exceeds the bound {LOG_PERIOD_BOUND} s")


def _check_requests(reqs: Any, where: str) -> None:
    if not isinstance(reqs, list):
        raise _fail(where, "requests", "expected a list")
    for k, q in enumerate(reqs):
        f = f"requests[{k}]"
        q = _obj(q, where, f)
        for key in ("name", "from", "to", "task"):
            if not isinstance(q.get(key), str):
                raise _fail(where, f"{f}.{key}", f"expected a string, got {q.get(key)!r}")
        if q.get("kind") == "formation":
            _point(q.get("offset", [0.0, 0.0]), where, f"{f}.offset")
            for key in ("rho0", "rho_inf", "rate"):
                _number(q.get(key), where, f"{f}.{key}")


def plausible_delay(claimed: Any, reply_gaps: Sequence[float], eps: float) -> float | None:
    """The message delay of a distributed run, if the run bears it out.

    Parameters
    ----------
    claimed
        summary.json's ``runtime.delay`` (anything; a non-number counts as none).
    reply_gaps
        Every answered request's time from ``request_sent`` to its reply (s).
    eps
        Time comparison slack (s).

    Returns
    -------
    float or None
        ``0.0`` when nothing is claimed, the delay when it is a finite number ``>= 0`` and
        no reply came sooner than it (the radio delays every message by at least the delay,
        docs/runtime.md), ``None`` when the claim is implausible (the caller reports it and
        uses no delay).
    """
    if claimed is None:
        return 0.0
    if isinstance(claimed, bool) or not isinstance(claimed, int | float):
        return None
    d = float(claimed)
    if not math.isfinite(d) or d < 0:
        return None
    if reply_gaps and min(reply_gaps) < d - eps:
        return None
    return d


def plausible_jitter(claimed: Any, transit_gaps: Sequence[float], eps: float) -> float | None:
    """The variable message delay of a distributed run, if the run bears it out.

    Parameters
    ----------
    claimed
        summary.json's ``runtime.jitter`` (anything; a non-number counts as none).
    transit_gaps
        The exact transit times of the messages whose sending and receipt are both logged
        and none of whose copies was dropped in between (s, :func:`transits`).
    eps
        Time comparison slack (s).

    Returns
    -------
    float or None
        ``0.0`` when nothing (or 0) is claimed, the jitter when it is a finite number
        ``> 0`` and the transit times differ by more than ``eps`` (a radio with a fixed
        delay delivers every message equally late, docs/runtime.md), ``None`` when the
        claim is implausible (the caller reports it and uses no jitter). A jitter larger
        than the run's delays cannot be refuted from the files: the latency it gives is
        reported in the ``claims`` check's data.
    """
    if claimed is None:
        return 0.0
    if isinstance(claimed, bool) or not isinstance(claimed, int | float):
        return None
    j = float(claimed)
    if not math.isfinite(j) or j < 0:
        return None
    if j == 0.0:
        return 0.0
    if not transit_gaps or max(transit_gaps) - min(transit_gaps) <= eps:
        return None
    return j


@dataclass(frozen=True)
class Plausibility:
    """What the context found implausible in the run's own claims (reported by the run
    checks): ``(field, detail)`` pairs."""

    findings: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True, eq=False)
class RunContext:
    """A run with everything the checks share.

    Build it with :meth:`of`. Attributes mirror the scenario judged against (summary.json's,
    or the original file's with ``--scenario``): ``comm_radius`` (``r`` of Section III-A),
    ``dwell`` (``delta_d`` of Section IV-B), ``regions``, ``tasks`` (``phi_i^1`` per agent),
    ``specs`` (request name -> the scenario's request), ``starts`` and ``neighbors``, the
    ``horizon`` and the speed cap ``speed``; ``claims`` lists run-level implausibilities;
    ``delay`` is the run's plausible fixed message delay (s, 0 in process).
    """

    run: RunRecord
    tol: Tolerances
    dt: float
    comm_radius: float
    dwell: float
    horizon: float
    speed: float
    regions: Regions
    tasks: Mapping[str, str]
    starts: Mapping[str, tuple[float, float]]
    neighbors: Mapping[str, frozenset[str]]
    specs: Mapping[str, Mapping[str, Any]]
    traces: Mapping[str, RegionTrace]
    scenario: Mapping[str, Any]
    claims: Plausibility
    delay: float = 0.0

    @classmethod
    def of(
        cls,
        run: RunRecord,
        tol: Tolerances | None = None,
        *,
        scenario: Mapping[str, Any] | None = None,
    ) -> RunContext:
        """Derive the context of ``run`` (labels every sample, traces with the dwell rule).

        Parameters
        ----------
        run
            The loaded run.
        tol
            Tolerances; ``None`` fields are resolved from the scenario's log period.
        scenario
            The resolved scenario to judge against (default: summary.json's).

        Raises
        ------
        RunDirError
            The scenario lacks a parameter the checks need, or has a non-finite one.
        """
        sc = run.scenario if scenario is None else scenario
        where = f"{run.run_dir / 'summary.json'}: scenario" if scenario is None else "scenario"
        check_scenario_fields(sc, where)
        regions = Regions.from_scenario(sc)
        agents = sc["agents"]
        tasks = {str(a["id"]): str(a["task"]) for a in agents}
        for agent in run.trajectories:
            if agent not in tasks:
                raise RunDirError(f"{where}: agents: no agent {agent!r}, which trajectory.csv logs")
        for k, q in enumerate(run.requests):
            for role in ("from", "to"):
                if q[role] not in run.trajectories:
                    raise RunDirError(
                        f"{run.run_dir / 'summary.json'}: requests[{k}].{role}: "
                        f"{q[role]!r} is not an agent of the run"
                    )
        ctl = sc.get("controller") or {}
        dt = float(ctl.get("dt", LOG_PERIOD_BOUND))
        dwell = float(sc["dwell_time"])
        traces = {}
        for agent, traj in run.trajectories.items():
            lab = sample_labels(traj.x, traj.y, regions)
            traces[agent] = region_trace(traj, regions, dwell, labels=lab)
        specs = {str(q["name"]): q for q in sc.get("requests", [])}
        tolerances = tol or Tolerances()
        findings: list[tuple[str, str]] = []
        logged_dt = run.summary.dt
        if logged_dt is not None and abs(float(logged_dt) - dt) > tolerances.time_eps:
            findings.append(
                (
                    "dt",
                    f"summary.json dt = {logged_dt!r} s, but the scenario's log period "
                    f"controller.dt is {dt:g} s (tolerances use the scenario's)",
                )
            )
        rt = run.summary.runtime
        claimed = rt.get("delay") if isinstance(rt, dict) else None
        delay = plausible_delay(claimed, _reply_gaps(run), tolerances.time_eps)
        if delay is None:
            findings.append(
                (
                    "runtime.delay",
                    f"summary.json runtime.delay = {claimed!r} s is not borne out by the run: "
                    f"the fastest reply took {min(_reply_gaps(run), default=math.nan):.3f} s "
                    "(the radio delays every message); latency is one period",
                )
            )
            delay = 0.0
        claimed_j = rt.get("jitter") if isinstance(rt, dict) else None
        gaps = [float(e["t"]) - t0 for e, t0 in transits(run)]
        jitter = plausible_jitter(claimed_j, gaps, tolerances.time_eps)
        if jitter is None:
            spread = max(gaps) - min(gaps) if gaps else math.nan
            findings.append(
                (
                    "runtime.jitter",
                    f"summary.json runtime.jitter = {claimed_j!r} s is not borne out by the "
                    f"run: its {len(gaps)} exact message transit time(s) spread over "
                    f"{spread:.3f} s (a variable delay makes them differ); latency without it",
                )
            )
            jitter = 0.0
        return cls(
            run=run,
            tol=tolerances.resolved(dt, delay, jitter),
            dt=dt,
            comm_radius=float(sc["comm_radius"]),
            dwell=dwell,
            horizon=float(sc["horizon"]),
            speed=float(ctl.get("speed", DEFAULT_SPEED)),
            regions=regions,
            tasks=tasks,
            starts={str(a["id"]): (float(a["start"][0]), float(a["start"][1])) for a in agents},
            neighbors={str(a["id"]): frozenset(map(str, a["neighbors"])) for a in agents},
            specs=specs,
            traces=traces,
            scenario=sc,
            claims=Plausibility(tuple(findings)),
            delay=delay,
        )

    # ------------------------------------------------------------------ look-ups
    @property
    def agents(self) -> tuple[str, ...]:
        """Agent ids in scenario order."""
        return self.run.agents

    @property
    def t_end(self) -> float:
        """The last logged time."""
        return self.run.t_end

    def position(self, agent: str, t: float) -> np.ndarray:
        """``p_agent(t)`` (linear between samples).

        Parameters
        ----------
        agent
            The agent id.
        t
            The time (s).
        """
        return positions_at(self.run.trajectories[agent], [t])[0]

    def distance(self, a: str, b: str, t: float) -> float:
        """``||p_a(t) - p_b(t)||``.

        Parameters
        ----------
        a
            One agent id.
        b
            The other agent id.
        t
            The time (s).
        """
        return float(np.linalg.norm(self.position(a, t) - self.position(b, t)))

    def min_distance(self, a: str, b: str, t0: float, t1: float) -> float:
        """Smallest distance between ``a`` and ``b`` at the samples of ``a`` in ``[t0, t1]``
        (and at ``t0`` and ``t1`` themselves).

        Parameters
        ----------
        a
            The agent whose samples are used.
        b
            The other agent id.
        t0
            Start of the interval (s).
        t1
            End of the interval (s).
        """
        ta = self.run.trajectories[a].t
        inside = ta[(ta >= t0 - self.tol.time_eps) & (ta <= t1 + self.tol.time_eps)]
        times = np.concatenate(([t0, t1], inside))
        pa = positions_at(self.run.trajectories[a], times)
        pb = positions_at(self.run.trajectories[b], times)
        return float(np.min(np.linalg.norm(pa - pb, axis=1)))

    def rounds(self, kind: str) -> list[dict[str, Any]]:
        """summary.json's request rounds of ``kind`` (``service`` / ``formation``).

        Parameters
        ----------
        kind
            ``service`` or ``formation``.
        """
        return [q for q in self.run.requests if q.get("kind") == kind]

    def obligations(self, kind: str) -> list[dict[str, Any]]:
        """Every confirmed round of ``kind``: each round events.jsonl shows confirmed (its
        first ``request_confirmed``), then each summary.json round with a ``confirmed_at``
        that no event shows (so that neither file can hide an obligation).

        Parameters
        ----------
        kind
            ``service`` or ``formation``.

        Returns
        -------
        list of dict
            Entries shaped like summary.json's (``name``, ``round``, ``from``, ``to``,
            ``kind``, ``task``, ``sent_at``, ``confirmed_at``, ``finished_at``), built from
            the confirming event: ``task`` is the scenario's (the specification, not the
            run's copy of it), ``sent_at`` and ``finished_at`` the summary entry's claims.
        """
        out: list[dict[str, Any]] = []
        seen: set[str] = set()
        for e in self.run.events:
            if e["type"] != "request_confirmed" or e.get("peer") is None:
                continue
            name = str(e.get("request"))
            spec = self.specs.get(name, {})
            if str(e.get("kind") or spec.get("kind")) != kind:
                continue
            key = round_key(e)
            if key in seen:
                continue
            seen.add(key)
            entry = next((q for q in self.run.requests if same_round(q, e)), None)
            q: dict[str, Any] = {
                "name": name,
                "round": e.get("round") or None,
                "from": str(e["peer"]),
                "to": str(e["agent"]),
                "kind": kind,
                "task": spec.get("task") or (entry or {}).get("task", ""),
                "sent_at": (entry or {}).get("sent_at"),
                "confirmed_at": float(e["t"]),
                "finished_at": (entry or {}).get("finished_at"),
            }
            out.append(q)
        for q in self.rounds(kind):
            if q.get("confirmed_at") is not None and round_key(q) not in seen:
                seen.add(round_key(q))
                out.append(q)
        return out

    def events_of_round(
        self, entry: Mapping[str, Any], type_: str, agent: str | None = None
    ) -> list[dict[str, Any]]:
        """Events of one type concerning a request round (:func:`same_round`).

        Parameters
        ----------
        entry
            A request entry of summary.json (or of :meth:`obligations`).
        type_
            The event type, e.g. ``request_confirmed``.
        agent
            Only events logged by this agent; ``None`` for every agent.
        """
        return [
            e
            for e in self.run.events
            if e["type"] == type_
            and same_round(entry, e)
            and (agent is None or e["agent"] == agent)
        ]


def _reply_gaps(run: RunRecord) -> list[float]:
    """Time from each ``request_sent`` to its reply, for every answered request."""
    sent: dict[tuple[str, str, str], float] = {}
    gaps = []
    for e in run.events:
        if e.get("peer") is None:
            continue
        if e["type"] == "request_sent":
            sent[(str(e["agent"]), str(e["peer"]), round_key(e))] = float(e["t"])
        elif e["type"] in ("request_confirmed", "request_denied"):
            t0 = sent.get((str(e["peer"]), str(e["agent"]), round_key(e)))
            if t0 is not None:
                gaps.append(float(e["t"]) - t0)
    return gaps


_RECEIPTS = {  # receipt -> (the send it receives, msg_type of its message_dropped)
    "confirm_received": ("request_confirmed", "confirm"),
    "deny_received": ("request_denied", "deny"),
    "done_received": ("service_done", "done"),
    "release_received": ("release_sent", "release"),
}


_SENDS = frozenset(send for send, _ in _RECEIPTS.values())


def transits(run: RunRecord) -> list[tuple[dict[str, Any], float]]:
    """``(receipt, time of its send)`` of every message whose sending and receipt are both
    logged (:data:`_RECEIPTS`; the send is the latest of the round from the peer before the
    receipt), leaving out those with a copy of the message dropped in between (a resend,
    not logged, would then be the one received).

    Parameters
    ----------
    run
        The run files.
    """
    sent: dict[tuple[str, str, str, str], float] = {}
    drops: list[tuple[float, tuple[str, str, str, str]]] = []
    out: list[tuple[dict[str, Any], float]] = []
    for e in run.events:
        typ, peer = e["type"], e.get("peer")
        if peer is None:
            continue
        if typ == "message_dropped":
            key = (str(e["agent"]), str(peer), str(e.get("request")), str(e.get("msg_type")))
            drops.append((float(e["t"]), key))
        elif typ in _SENDS:
            sent[(typ, str(e["agent"]), str(peer), round_key(e))] = float(e["t"])
        elif typ in _RECEIPTS:
            send, msg_type = _RECEIPTS[typ]
            t0 = sent.get((send, str(peer), str(e["agent"]), round_key(e)))
            if t0 is None:
                continue
            t1, name = float(e["t"]), str(e.get("request"))
            link = (str(peer), str(e["agent"]), name, msg_type)
            if any(t0 <= t <= t1 and d == link for t, d in drops):
                continue
            out.append((e, t0))
    return out
