"""The deterministic in-process world: single integrators (1), a radio with range ``r``,
and a recorder.

:class:`World` owns the only mutable world state (positions, inboxes, the clock) and
advances it one control period at a time (:meth:`World.step`): sense, let every agent
step, deliver messages within the communication radius, integrate. :func:`simulate`
loops it to the horizon and returns a :class:`RunResult` of plain records. There is no
randomness; the same scenario gives the same run.

Messages sent in period ``k`` are in their receiver's inbox in period ``k + 1``, and only
if sender and receiver are within ``r`` of each other when they are sent (Section III-A).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..agent import Agent, Follow, Observation, StepResult, Velocity, agents_from_scenario
from ..protocol import Message
from ..scenario import Scenario

__all__ = ["World", "RunResult", "simulate", "Transport", "LoopbackTransport"]

log = logging.getLogger(__name__)


class Transport:
    """Where an agent's messages go: the interface shared with the Zenoh runtime."""

    def send(self, msg: Message, distance: float) -> bool:  # pragma: no cover - interface
        """Deliver ``msg`` (sent across ``distance``); return whether it was delivered."""
        raise NotImplementedError

    def receive(self, agent: str) -> tuple[Message, ...]:  # pragma: no cover - interface
        """Messages delivered to ``agent`` since the last call."""
        raise NotImplementedError


@dataclass
class LoopbackTransport(Transport):
    """In-memory delivery within the communication radius (the simulator's radio)."""

    radius: float
    inboxes: dict[str, list[Message]] = field(default_factory=dict)

    def send(self, msg: Message, distance: float) -> bool:
        if distance > self.radius:
            return False
        self.inboxes.setdefault(msg.receiver, []).append(msg)
        return True

    def receive(self, agent: str) -> tuple[Message, ...]:
        msgs = self.inboxes.pop(agent, [])
        return tuple(msgs)


@dataclass
class RunResult:
    """Everything a run records, as plain data (files are written by :mod:`mascot.sim.run`)."""

    scenario: Scenario
    trajectory: list[tuple[float, str, float, float, str, str | None]]
    events: list[dict[str, Any]]
    formation: list[tuple[float, str, str, float, float, bool, str]]
    agents: list[Agent]
    dt: float
    horizon: float
    max_mu_hat: dict[str, float]


class World:
    """The simulated world of one scenario."""

    def __init__(self, scenario: Scenario, agents: Sequence[Agent] | None = None) -> None:
        self.scenario = scenario
        self.agents = list(agents) if agents is not None else agents_from_scenario(scenario)
        self.ids = [a.id for a in self.agents]
        self.workspace = scenario.workspace_geometry()
        self.positions = {a.id: np.array(a.cfg.start, dtype=float) for a in self.agents}
        self.neighbors = {a.id: tuple(a.cfg.neighbors) for a in self.agents}
        self.radius = scenario.comm_radius
        self.dt = scenario.controller.dt
        self.transport: Transport = LoopbackTransport(self.radius)
        self.k = 0
        self.trajectory: list[tuple[float, str, float, float, str, str | None]] = []
        self.events: list[dict[str, Any]] = []
        self.formation: list[tuple[float, str, str, float, float, bool, str]] = []
        self.max_mu_hat: dict[str, float] = {}
        self._follow: dict[str, tuple[Any, Any, float | None]] = {}
        self._index = {a: i for i, a in enumerate(self.ids)}
        self._dist = np.zeros((len(self.ids), len(self.ids)))
        self._dist_k = -1
        self._overridden: dict[str, bool] = {}

    @property
    def t(self) -> float:
        """Current time ``k * dt`` (products, not sums, so no drift)."""
        return self.k * self.dt

    def in_range(self, a: str) -> dict[str, tuple[float, float]]:
        """Positions of ``a``'s neighbours within the communication radius."""
        d = self._distances()
        i = self._index[a]
        out = {}
        for b in self.neighbors[a]:
            if d[i, self._index[b]] <= self.radius:
                pb = self.positions[b]
                out[b] = (float(pb[0]), float(pb[1]))
        return out

    def distance(self, a: str, b: str) -> float:
        """Distance between two agents now."""
        return float(self._distances()[self._index[a], self._index[b]])

    def _distances(self) -> np.ndarray:
        # all pairwise distances, once per period (positions change only in advance())
        if self._dist_k != self.k:
            p = np.array([self.positions[a] for a in self.ids])
            diff = p[:, None, :] - p[None, :, :]
            self._dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
            self._dist_k = self.k
        return self._dist

    def observe(self, agent_id: str) -> Observation:
        """What ``agent_id`` senses now: its position, neighbours within ``r``, its inbox."""
        p = self.positions[agent_id]
        return Observation(
            t=self.t,
            position=(float(p[0]), float(p[1])),
            neighbors=self.in_range(agent_id),
            inbox=self.transport.receive(agent_id),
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
        """
        t = self.t
        for aid in self.ids:
            self.events.extend(e.to_dict() for e in results[aid].events)
        for aid in self.ids:
            res = results[aid]
            p = self.positions[aid]
            self.trajectory.append((t, aid, float(p[0]), float(p[1]), res.mode, res.goal))
        for aid in self.ids:
            for msg in results[aid].outbox:
                d = self.distance(msg.sender, msg.receiver)
                if not self.transport.send(msg, d):
                    self.events.append(
                        {
                            "t": round(t, 6),
                            "type": "message_dropped",
                            "agent": msg.sender,
                            "peer": msg.receiver,
                            "request": msg.request,
                            "msg_type": msg.type,
                            "msg_id": msg.msg_id,
                            "distance": d,
                            "reason": "out of range",
                        }
                    )
        self._integrate(results, t)
        self.k += 1

    def _integrate(self, results: dict[str, StepResult], t: float) -> None:
        dt = self.dt
        velocity: dict[str, np.ndarray] = {}
        for aid, res in results.items():
            if isinstance(res.control, Velocity):
                velocity[aid] = np.asarray(res.control.u, dtype=float)
        new: dict[str, np.ndarray] = {}
        for aid, res in results.items():
            c = res.control
            if isinstance(c, Velocity):
                new[aid] = self.positions[aid] + dt * velocity[aid]
            elif isinstance(c, Follow):
                from ..control.integrate import integrate_follower

                agent_law = c.law
                leader = c.leader
                pl = self.positions[leader]
                ul = velocity.get(leader, np.zeros(2))
                # formation.csv logs the request's own funnel (rho from the confirmation),
                # so that h = false shows where the safety filter won
                self._record_formation(t, agent_law, pl, self.positions[aid], aid, c.request)
                prev = self._follow.get(aid)
                law, h_init = (
                    (prev[1], prev[2]) if prev and prev[0] == agent_law else (agent_law, None)
                )
                step = integrate_follower(
                    law,
                    t,
                    dt,
                    self.positions[aid],
                    pl,
                    ul,
                    workspace=self.workspace,
                    forbidden=c.forbidden if self.scenario.controller.follower_safety else (),
                    margin=self.scenario.controller.safety_margin,
                    h_init=h_init,
                )
                # the law in force from t + dt on: the agent's, or its restart after a
                # safety-caused break of the funnel (docs/control.md)
                self._follow[aid] = (agent_law, step.law, step.h_next)
                new[aid] = np.asarray(step.position, dtype=float)
                key = f"{agent_law.leader}->{agent_law.follower}"
                self.max_mu_hat[key] = max(self.max_mu_hat.get(key, 0.0), float(step.max_mu_hat))
                if step.safety_override and not self._overridden.get(aid):
                    self._event(
                        t,
                        "safety_override",
                        aid,
                        peer=leader,
                        request=c.request,
                        reason="follower safety filter changed the formation motion",
                    )
                self._overridden[aid] = step.safety_override
                if step.barrier_broken:
                    self._event(
                        t,
                        "funnel_restarted",
                        aid,
                        peer=leader,
                        request=c.request,
                        rho0=step.law.rho0,
                        reason="safety pushed the error out of the funnel",
                    )
            else:  # pragma: no cover
                raise TypeError(f"unknown control {c!r}")
        for aid, res in results.items():
            if not isinstance(res.control, Follow):
                self._follow.pop(aid, None)
                self._overridden.pop(aid, None)
        self.positions.update(new)

    def _event(self, t: float, type_: str, agent: str, **data: Any) -> None:
        self.events.append({"t": round(t, 6), "type": type_, "agent": agent, **data})

    def _record_formation(
        self, t: float, law: Any, pl: np.ndarray, pf: np.ndarray, follower: str, request: str
    ) -> None:
        from ..control.formation import performance

        e = pl - pf - np.asarray(law.offset)
        mu = float(e @ e)
        rho = float(performance(t, law))
        self.formation.append((t, law.leader, follower, mu, rho, mu < rho, request))


def simulate(
    scenario: Scenario,
    *,
    horizon: float | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run a scenario to its horizon (or ``horizon``) in the in-process world."""
    world = World(scenario)
    end = scenario.horizon if horizon is None else horizon
    steps = int(round(end / world.dt))
    for _ in range(steps + 1):
        world.step()
        if on_progress is not None and world.k % 50 == 0:
            on_progress(world.t)
    return RunResult(
        scenario=scenario,
        trajectory=world.trajectory,
        events=world.events,
        formation=world.formation,
        agents=world.agents,
        dt=world.dt,
        horizon=end,
        max_mu_hat=world.max_mu_hat,
    )
