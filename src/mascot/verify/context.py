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
  when the run bears it out, and its variable delay (``runtime.jitter``) only when the run
  shows variable delay (:mod:`~mascot.verify.delays`).
* **Obligations come from the events.** Every round that events.jsonl shows confirmed is
  an obligation (:meth:`RunContext.obligations`), whatever summary.json lists; the two are
  compared by :mod:`~mascot.verify.consistency`.

The scenario's fields are checked first (:mod:`~mascot.verify.scenario_fields`), so that a
missing one is one line naming it, not a failure inside a check.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, replace
from dataclasses import field as field_
from typing import Any, TypeVar

import numpy as np

from .. import defaults
from ..epsilons import LENGTH_EPS
from ..errors import RunDirError
from ..run.record import RunRecord
from ..scenario.limits import MAX_DT
from .delays import plausible_delay, plausible_jitter, reply_gaps, transits
from .field import FieldClock, field_clock
from .precision import Precision
from .rounds import round_key, same_round
from .scenario_fields import check_scenario_fields
from .trace import Regions, RegionTrace, positions_at, region_trace, sample_labels

__all__ = [
    "Tolerances",
    "RunContext",
    "LOG_PERIOD_BOUND",
    "DEFAULT_SPEED",
    "run_horizon",
]

T = TypeVar("T")

log = logging.getLogger(__name__)

LOG_PERIOD_BOUND = MAX_DT
"""The largest control and log period the scenario format allows (``controller.dt``, s)."""
DEFAULT_SPEED = defaults.SPEED
"""The scenario format's default speed cap ``controller.speed`` (m/s)."""


@dataclass(frozen=True)
class Tolerances:
    """Slack of the comparisons (docs/verification.md, "Tolerances").

    The slack a judgement of a recorded run allows, which the user may set; the
    floating-point slack of the library's own exact comparisons is :mod:`mascot.epsilons`.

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


def run_horizon(claimed: object, scenario_horizon: float, eps: float) -> float:
    """The horizon a run is judged on: the ``claimed`` one (summary.json's ``horizon``)
    when it is a finite positive number at most ``scenario_horizon`` (plus ``eps``), else
    ``scenario_horizon``.

    Parameters
    ----------
    claimed
        summary.json's ``horizon`` (s), or ``None``.
    scenario_horizon
        The scenario's horizon (s).
    eps
        Two times closer than this are equal (s).
    """
    if isinstance(claimed, bool) or not isinstance(claimed, int | float):
        return scenario_horizon
    h = float(claimed)
    if not math.isfinite(h) or h <= 0 or h > scenario_horizon + eps:
        return scenario_horizon
    return h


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
    ``delay`` is the run's plausible fixed message delay (s, 0 in process); ``precision``
    the rounding its files carry (:mod:`~mascot.verify.precision`); ``field`` the clock
    assumption of a field run (:mod:`~mascot.verify.field`), ``None`` for a lockstep one.
    ``tol`` is the lockstep tolerances (with a field run's latency); the position and
    time slack of a field run are each robot's own, where it is: a check adds
    :meth:`pair_slack` of the two robots it compares, at the time it compares them, and
    :meth:`time_slack` / :meth:`finish_slack` of the robot whose event it judges.

    ``horizon`` is the run's: summary.json's ``horizon`` when it is at most the scenario's
    (``mascot run --horizon N`` and ``mascot launch --horizon N`` record a shortened run,
    a legitimate run of horizon ``N``), else the scenario's (a longer claim is
    implausible, :func:`~mascot.verify.run.check_claims`); ``scenario_horizon`` is the
    scenario's.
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
    scenario_horizon: float = math.nan
    precision: Precision = Precision()
    field: FieldClock | None = None
    _memo: dict[str, Any] = field_(default_factory=dict, init=False, repr=False, compare=False)
    """What the look-ups below derive once per run (the run's files do not change)."""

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
        check_scenario_fields(sc, where, dt_bound=LOG_PERIOD_BOUND)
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
        delay = plausible_delay(claimed, reply_gaps(run), tolerances.time_eps)
        if delay is None:
            findings.append(
                (
                    "runtime.delay",
                    f"summary.json runtime.delay = {claimed!r} s is not borne out by the run: "
                    f"the fastest reply took {min(reply_gaps(run), default=math.nan):.3f} s "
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
        scenario_horizon = float(sc["horizon"])
        fs = ctl.get("follower_speed")
        field = field_clock(
            run,
            dt,
            float(ctl.get("speed", DEFAULT_SPEED)) * (1.0 + tolerances.speed),
            float(fs) * (1.0 + tolerances.speed)
            if isinstance(fs, int | float) and fs > 0
            else None,
        )
        resolved = tolerances.resolved(dt, delay, jitter)
        if field is not None:
            # a field run's times and positions are only as comparable as its clocks
            # and samples allow (mascot.verify.field); the position and time slacks are
            # each robot's own (pair_slack, finish_slack), not widened here
            resolved = replace(
                resolved,
                # a message travels with the pose broadcast of its period: a receiver
                # that senses its sender took it within the age bound of its stamp
                latency=max(resolved.lat, field.age_bound) + field.clock_sync,
            )
        return cls(
            run=run,
            tol=resolved,
            dt=dt,
            comm_radius=float(sc["comm_radius"]),
            dwell=dwell,
            horizon=run_horizon(run.summary.horizon, scenario_horizon, tolerances.time_eps),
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
            scenario_horizon=scenario_horizon,
            precision=Precision.of(run),
            field=field,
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

    def pair_slack(self, a: str, b: str, t: float | np.ndarray) -> float | np.ndarray:
        """How far a distance between ``a`` and ``b`` at ``t`` may be from the one their
        interpolated samples give: ``s_a(t) + s_b(t)`` in a field run
        (:meth:`~mascot.verify.field.FieldClock.slack_at`, each robot's slack at that
        time), 0 in a lockstep one; to be added to ``tol.distance`` (m).

        Parameters
        ----------
        a
            One agent id.
        b
            The other agent id.
        t
            The time(s) compared (s): a float gives a float, an array an array.
        """
        fc = self.field
        if fc is None:
            return 0.0 if np.ndim(t) == 0 else np.zeros(np.shape(t))
        return fc.slack_at(a, t) + fc.slack_at(b, t)

    def time_slack(self, agent: str) -> float:
        """How far an event of ``agent`` may be from the sample that caused it, beyond the
        time rounding: in a field run its own largest sample gap, its stamp offset and
        ``clock_sync`` (:meth:`~mascot.verify.field.FieldClock.time_slack_of`), 0 in a
        lockstep one (s).

        Parameters
        ----------
        agent
            The agent id.
        """
        return 0.0 if self.field is None else self.field.time_slack_of(agent)

    def finish_slack(self, agent: str) -> float:
        """How far a finish or release reported by ``agent`` may be from the first time its
        trace met the task: ``tol.finish_slack``, plus :meth:`time_slack` of ``agent`` in a
        field run (s).

        Parameters
        ----------
        agent
            The agent whose trace meets the task.
        """
        return self.tol.slack + self.time_slack(agent)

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
        return float(np.min(self._distances_over(a, b, t0, t1)[1]))

    def _distances_over(
        self, a: str, b: str, t0: float, t1: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The times of :meth:`min_distance` (``t0``, ``t1`` and the samples of ``a``
        between) and the distance between ``a`` and ``b`` at each."""
        ta = self.run.trajectories[a].t
        inside = ta[(ta >= t0 - self.tol.time_eps) & (ta <= t1 + self.tol.time_eps)]
        times = np.concatenate(([t0, t1], inside))
        pa = positions_at(self.run.trajectories[a], times)
        pb = positions_at(self.run.trajectories[b], times)
        return times, np.linalg.norm(pa - pb, axis=1)

    def closest(self, a: str, b: str, t0: float, t1: float) -> tuple[float, float]:
        """Where ``a`` and ``b`` came closest in ``[t0, t1]`` allowing for the slack: the
        distance and :meth:`pair_slack` at the time (of :meth:`min_distance`'s) where the
        distance less the slack is least, ``(d, slack)`` (m). In a lockstep run the slack
        is 0 and ``d`` is :meth:`min_distance`.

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
        times, d = self._distances_over(a, b, t0, t1)
        slack = np.asarray(self.pair_slack(a, b, times))
        k = int(np.argmin(d - slack))
        return float(d[k]), float(slack[k])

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
        return list(self.derived(f"obligations {kind}", lambda: self._obligations(kind)))

    def _obligations(self, kind: str) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        seen: set[str] = set()
        for e in self.events_of_type("request_confirmed"):
            if e.get("peer") is None:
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
            for e in self.events_of_type(type_)
            if same_round(entry, e) and (agent is None or e["agent"] == agent)
        ]

    def derived(self, key: str, make: Callable[[], T]) -> T:
        """``make()``, computed once per context under ``key`` (what several checks of
        every agent derive from the same files).

        Parameters
        ----------
        key
            The name of what is derived.
        make
            Computes it.
        """
        if key not in self._memo:
            self._memo[key] = make()
        value: T = self._memo[key]
        return value

    def events_of_agent(self, agent: str) -> tuple[dict[str, Any], ...]:
        """The events ``agent`` logged, in the order of events.jsonl (indexed once per run).

        Parameters
        ----------
        agent
            The agent id.
        """
        return self._events_by("agent").get(agent, ())

    def events_of_type(self, type_: str) -> tuple[dict[str, Any], ...]:
        """The events of one type, in the order of events.jsonl (indexed once per run: a
        check that looks for one round's events then reads only those of its type).

        Parameters
        ----------
        type_
            The event type, e.g. ``request_confirmed``.
        """
        return self._events_by("type").get(type_, ())

    def _events_by(self, key: str) -> dict[str, tuple[dict[str, Any], ...]]:
        """The events grouped by their field ``key``, each group in file order (made once)."""

        def index() -> dict[str, tuple[dict[str, Any], ...]]:
            groups: dict[str, list[dict[str, Any]]] = {}
            for e in self.run.events:
                groups.setdefault(e[key], []).append(e)
            return {k: tuple(v) for k, v in groups.items()}

        return self.derived(f"events by {key}", index)
