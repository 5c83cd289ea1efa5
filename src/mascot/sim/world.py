"""The deterministic in-process world: robot models (Eq. (1) or a unicycle), a radio with
range ``r``, and a recorder.

:class:`World` owns the only mutable world state (robot states, inboxes, the clock) and
advances it one control period at a time (:meth:`World.step`): sense, let every agent
step, deliver messages within the communication radius, integrate every agent's velocity
command through its robot model (:mod:`mascot.control.robots`). It holds no controller:
the follower's formation law runs on the agent (:mod:`mascot.control.sampled`).
:func:`simulate` loops it to the horizon and returns the run's
:class:`~mascot.run.record.RunRecord`, built once at the end (:meth:`World.result`). There
is no randomness; the same scenario gives the same run.

Sensing (Section III-A): an agent observes its own control point (and body), and the body
(and, for a unicycle, the control point) of a neighbour only while their bodies are within
``r``.

Messages sent in period ``k`` are in their receiver's inbox in period ``k + 1``, and only
if sender and receiver are within ``r`` of each other when they are sent (Section III-A).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..agent import (
    Observation,
    PlanStatus,
    Stepper,
    StepResult,
    agents_from_scenario,
)
from ..agent.events import message_dropped
from ..agent.messages import Message
from ..agent.transport import Transport
from ..control.robots import SingleIntegrator, Unicycle
from ..run.record import FormationRow, RunRecord, TrajectoryRow, file_time
from ..run.summary import Summary
from ..scenario import Scenario

__all__ = ["World", "RunResult", "simulate", "Transport", "LoopbackTransport"]

log = logging.getLogger(__name__)


@dataclass
class LoopbackTransport:
    """In-memory delivery within the communication radius (the simulator's radio, a
    :class:`~mascot.agent.transport.Transport`)."""

    radius: float
    inboxes: dict[str, list[Message]] = field(default_factory=dict)

    def send(self, msg: Message, distance: float) -> bool:
        """Deliver ``msg`` if ``distance`` is within the radius.

        Parameters
        ----------
        msg
            The message.
        distance
            Sender-receiver distance (m).
        """
        if distance > self.radius:
            return False
        self.inboxes.setdefault(msg.receiver, []).append(msg)
        return True

    def receive(self, agent: str) -> tuple[Message, ...]:
        """Messages delivered to ``agent`` since the last call.

        Parameters
        ----------
        agent
            The receiver.
        """
        msgs = self.inboxes.pop(agent, [])
        return tuple(msgs)


_Samples = tuple[list[float], list[float], list[str], list["str | None"], list["float | None"]]

RunResult = RunRecord
"""What :func:`simulate` returns: the run's :class:`~mascot.run.record.RunRecord` (the same
class; the name says where it comes from)."""


class World:
    """The simulated world of one scenario.

    Parameters
    ----------
    scenario
        The validated scenario: the agents' ids, starts and neighbours come from it.
    agents
        What :meth:`step` steps, one per scenario agent (default: the scenario's
        :class:`~mascot.agent.Agent` s). A world whose agents step elsewhere (the runtime's
        world process) passes ``()`` and calls :meth:`advance` with their results.
    transport
        The radio (default: :class:`LoopbackTransport` with the scenario's radius).
    """

    def __init__(
        self,
        scenario: Scenario,
        agents: Sequence[Stepper] | None = None,
        transport: Transport | None = None,
    ) -> None:
        self.scenario = scenario
        self.agents: list[Stepper] = (
            list(agents) if agents is not None else list(agents_from_scenario(scenario))
        )
        self.ids = [a.id for a in scenario.agents]
        self.workspace = scenario.workspace_geometry()
        self.models: dict[str, SingleIntegrator | Unicycle] = {}
        self.states: dict[str, tuple[float, ...]] = {}
        for a in scenario.agents:
            self.models[a.id] = a.robot.robot_model()
            self.states[a.id] = a.robot.initial_state(a.start)
        self.points = {a: self.models[a].control_point(st) for a, st in self.states.items()}
        self._unicycles = any(isinstance(m, Unicycle) for m in self.models.values())
        """Control points (what the controllers steer)."""
        self.neighbors = {a.id: tuple(a.neighbors) for a in scenario.agents}
        self.radius = scenario.comm_radius
        self._r2_inside = self.radius * self.radius * (1.0 - 1e-12)
        self._r2_outside = self.radius * self.radius * (1.0 + 1e-12)
        self.dt = scenario.controller.dt
        self.transport: Transport = (
            transport if transport is not None else LoopbackTransport(self.radius)
        )
        self.plans: dict[str, PlanStatus | None] = {a: None for a in self.ids}
        self.k = 0
        self.sample_times: list[float] = []
        """The time of each recorded period (each agent has one sample a period)."""
        self._samples: dict[str, _Samples] = {a: ([], [], [], [], []) for a in self.ids}
        """Each agent's samples as columns: x, y, mode, goal, heading (None when none)."""
        self.events: list[dict[str, Any]] = []
        self.formation: list[FormationRow] = []
        self.max_mu_hat: dict[str, float] = {}
        self._index = {a: i for i, a in enumerate(self.ids)}
        self._near = {a: tuple((b, self._index[b]) for b in self.neighbors[a]) for a in self.ids}
        self._bodies_now: list[tuple[float, float]] = []
        self._bodies_k = -1

    @property
    def positions(self) -> dict[str, np.ndarray]:
        """Body positions (regions and ranges refer to them), from the robot states."""
        return {a: np.array(st[:2], dtype=float) for a, st in self.states.items()}

    @property
    def trajectory(self) -> list[TrajectoryRow]:
        """The recorded samples as rows ``(t, agent, x, y, mode, goal, theta)``, by time,
        then agent in scenario order."""
        cols = [(a, *self._samples[a]) for a in self.ids]
        return [
            (t, a, xs[k], ys[k], modes[k], goals[k], ths[k])
            for k, t in enumerate(self.sample_times)
            for a, xs, ys, modes, goals, ths in cols
        ]

    @property
    def t(self) -> float:
        """Current time ``k * dt`` (products, not sums, so no drift)."""
        return self.k * self.dt

    def in_range(self, a: str) -> dict[str, tuple[float, float]]:
        """Body positions of ``a``'s neighbours within the communication radius (nothing of
        a neighbour beyond ``r`` reaches ``a``).

        Parameters
        ----------
        a
            The agent id.
        """
        return self._in_range(a, self._bodies())

    def _in_range(self, a: str, pts: list[tuple[float, float]]) -> dict[str, tuple[float, float]]:
        xi, yi = pts[self._index[a]]
        r, inside, outside = self.radius, self._r2_inside, self._r2_outside
        out = {}
        for b, j in self._near[a]:
            xj, yj = pts[j]
            d2 = (xi - xj) * (xi - xj) + (yi - yj) * (yi - yj)
            # sqrt(d2) <= r, the square root taken only within 1e-12 of the radius: below
            # r^2 (1 - 1e-12) it is at most r, above r^2 (1 + 1e-12) more (it is rounded
            # correctly, and the bounds' own rounding is some 1e-16)
            if d2 <= inside or (d2 <= outside and math.sqrt(d2) <= r):
                out[b] = (xj, yj)
        return out

    def distance(self, a: str, b: str) -> float:
        """Distance between two agents now.

        Parameters
        ----------
        a, b
            The two agent ids (the distance is between their bodies, in m).
        """
        pts = self._bodies()
        xi, yi = pts[self._index[a]]
        xj, yj = pts[self._index[b]]
        return math.sqrt((xi - xj) * (xi - xj) + (yi - yj) * (yi - yj))

    def _bodies(self) -> list[tuple[float, float]]:
        # the bodies as plain floats, once per period (states change only in advance());
        # a period reads the distances of neighbour pairs and of messages' ends only, so
        # the cost grows with N times the neighbours, not with N^2
        if self._bodies_k != self.k:
            states = self.states
            self._bodies_now = [
                (float(st[0]), float(st[1])) for st in (states[a] for a in self.ids)
            ]
            self._bodies_k = self.k
        return self._bodies_now

    def observe(self, agent_id: str) -> Observation:
        """What ``agent_id`` senses now: its position, neighbours within ``r``, its inbox.

        Parameters
        ----------
        agent_id
            The agent id.
        """
        cp = self.points
        q = cp[agent_id]
        bodies = self._bodies()
        body = bodies[self._index[agent_id]]
        near = self._in_range(agent_id, bodies)
        points = None
        if near and self._unicycles:  # a single integrator's control point is its body
            points = {b: cp[b] for b, pb in near.items() if cp[b] != pb} or None
        return Observation(
            self.k * self.dt,  # t
            q,
            near,
            self.transport.receive(agent_id),
            None if body == q else body,
            points,
        )

    def step(self) -> None:
        """One control period: sense, step every agent, deliver, integrate, record."""
        results = {agent.id: agent.step(self.observe(agent.id)) for agent in self.agents}
        self.advance(results)

    def advance(self, results: dict[str, StepResult]) -> None:
        """Record the agents' results for this period, deliver their messages within ``r``,
        integrate the dynamics (1) over one period, and move the clock.

        The distributed runtime's world process calls this with the results its agent
        processes sent back.

        Parameters
        ----------
        results
            Each agent's :class:`~mascot.agent.StepResult` of this period, by agent id.
        """
        t = self.t
        self.sample_times.append(t)
        samples = self._samples
        for aid, (x, y) in zip(self.ids, self._bodies(), strict=True):
            res = results[aid]
            if res.events:
                self.events.extend(e.to_dict() for e in res.events)
            if res.plan is not None:
                self.plans[aid] = res.plan
            st = self.states[aid]
            xs, ys, modes, goals, thetas = samples[aid]
            xs.append(x)
            ys.append(y)
            modes.append(res.mode)
            goals.append(res.goal)
            thetas.append(float(st[2]) if len(st) > 2 else None)
        for aid in self.ids:
            status = results[aid].formation
            if status is not None:
                self.record_formation(t, aid, status.law, status.request)
        for aid in self.ids:
            for msg in results[aid].outbox:
                d = self.distance(msg.sender, msg.receiver)
                if not self.transport.send(msg, d):
                    self.events.append(message_dropped(t, msg, d, "out of range").to_dict())
        self._integrate(results)
        self.k += 1

    def _integrate(self, results: dict[str, StepResult]) -> None:
        """Every agent's velocity command through its robot model over one period."""
        dt = self.dt
        for aid in self.ids:
            step = self.models[aid].step(self.states[aid], results[aid].control.u, dt)
            self.states[aid] = step.state
            self.points[aid] = step.point

    def record_formation(self, t: float, follower: str, law: Any, request: str) -> None:
        """One formation.csv row: ``mu`` and ``rho`` of the confirmed funnel (Eq. (3)-(5))
        from the true control points (the one place ``mu/rho`` of a run is computed; the
        summary's ``max_normalised_error`` is its maximum).

        Parameters
        ----------
        t
            The sample time (s).
        follower
            The follower's id.
        law
            The confirmed :class:`~mascot.control.formation.FormationLaw`.
        request
            The request's name.
        """
        mu = float(law.mu(self.points[law.leader], self.points[follower]))
        rho = float(law.rho(t))
        self.formation.append((t, law.leader, follower, mu, rho, mu < rho, request))
        key = f"{law.leader}->{follower}"
        self.max_mu_hat[key] = max(self.max_mu_hat.get(key, 0.0), mu / rho)

    def result(self, horizon: float, *, runtime: dict[str, Any] | None = None) -> RunRecord:
        """The :class:`~mascot.run.record.RunRecord` of the run so far, with its
        :class:`~mascot.run.summary.Summary` (the one place both are built).

        Parameters
        ----------
        horizon
            The horizon the run is recorded with (s).
        runtime
            The distributed runtime's part of the summary (docs/runtime.md), if any.
        """
        events = sorted(self.events, key=lambda e: e["t"])  # stable: late results, rejoins
        summary = Summary.build(
            self.scenario,
            events,
            self.plans,
            dt=self.dt,
            horizon=horizon,
            max_normalised_error=self.max_mu_hat,
            runtime=runtime,
        )
        stamps = [file_time(t) for t in self.sample_times]
        nan = math.nan
        columns = {}
        for a in self.ids:
            xs, ys, modes, goals, ths = self._samples[a]
            columns[a] = (
                stamps,
                xs,
                ys,
                modes,
                ["" if g is None else g for g in goals],
                [nan if h is None else h for h in ths],
            )
        return RunRecord.from_columns(summary, columns, events, self.formation)


def simulate(
    scenario: Scenario,
    *,
    horizon: float | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> RunRecord:
    """Run a scenario to its horizon (or ``horizon``) in the in-process world.

    Parameters
    ----------
    scenario
        The validated scenario.
    horizon
        The end time (s); the scenario's ``horizon`` when None.
    on_progress
        Called with the simulated time (s) every 50 periods, for a progress bar.
    """
    world = World(scenario)
    end = scenario.horizon if horizon is None else horizon
    steps = int(round(end / world.dt))
    for _ in range(steps + 1):
        world.step()
        if on_progress is not None and world.k % 50 == 0:
            on_progress(world.t)
    return world.result(end)
