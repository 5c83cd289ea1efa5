"""One robot's period in field mode, without clocks or sockets: what it senses of its
neighbours, which messages reach it, and the step of its unchanged agent.

:class:`RobotLoop` holds what arrived on the network and nothing else: the newest pose
broadcast of each neighbour (:class:`~mascot.field.wire.PoseWire`) and the messages sent
to this robot since its last period. Each period (:meth:`RobotLoop.period`) it builds the
agent's :class:`~mascot.agent.Observation` (Section III-A) from

* its own pose, read from its port;
* the newest broadcast of each neighbour of the scenario's graph that is younger than
  ``max_age`` (default ``3 dt``) at the time of its own pose sample, predicted to that
  time with the velocity command it carries (the command is held over the period, so
  the prediction is exact for a single integrator that is not saturated; for a unicycle
  the body is moved with its control point), and whose body is then within ``r`` of its
  own body; a neighbour that stops broadcasting leaves the set once its last pose is
  ``max_age`` old;
* the messages that arrived, in arrival order: a message whose sender was beyond ``r`` of
  this robot's pose at the send time is dropped and recorded (``message_dropped``,
  ``out of range``) instead;

then steps the agent (any :class:`~mascot.agent.Stepper`) and returns what the shell
must do: the command for the port, the pose to broadcast, the messages to send and the
period's journal entry. A step that raises is logged as ``agent_error`` and holds still.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

from ..agent import Observation, Stepper, StepResult, Velocity
from ..agent.events import Event, make_event, message_dropped
from ..agent.messages import Message
from ..runtime.payloads import message_payload, observation_dict
from ..scenario import Scenario
from ..verify.field import STALE_BROADCAST
from .ports import Pose
from .wire import PoseWire

__all__ = ["RobotLoop", "PeriodOutput", "DEFAULT_AGE_PERIODS"]

log = logging.getLogger(__name__)

DEFAULT_AGE_PERIODS = 3
"""The default age bound of a neighbour's pose, in control periods."""

_HISTORY = 256
UNSENSED_DENIAL = "leader not in range"
"""The agent's reason for denying a formation whose leader it does not sense."""
"""Own pose samples kept to judge the range of a message at its send time."""


@dataclass(frozen=True)
class PeriodOutput:
    """What one period produced.

    Attributes
    ----------
    observation
        What the agent stepped on.
    result
        The agent's step result.
    pose
        The robot's broadcast of the period.
    dropped
        ``message_dropped`` records of messages from beyond ``r``.
    entry
        The period's journal entry (JSON data).
    """

    observation: Observation
    result: StepResult
    pose: PoseWire
    dropped: tuple[Event, ...]
    entry: dict[str, Any]


@dataclass
class _Pending:
    msg: Message
    sender_body: tuple[float, float]


@dataclass
class RobotLoop:
    """The pure part of robot ``agent_id``'s process.

    Parameters
    ----------
    scenario
        The scenario (neighbours, radius ``r``, ``dt``).
    agent_id
        The robot's agent id.
    agent
        The agent it steps.
    max_age
        The age bound of a neighbour's pose (s); default ``3 dt``.
    """

    scenario: Scenario
    agent_id: str
    agent: Stepper
    max_age: float | None = None
    heard: dict[str, PoseWire] = field(default_factory=dict)
    pending: list[_Pending] = field(default_factory=list)
    dropped_total: int = 0

    def __post_init__(self) -> None:
        spec = next(a for a in self.scenario.agents if a.id == self.agent_id)
        self.neighbors = tuple(spec.neighbors)
        self.radius = float(self.scenario.comm_radius)
        self.dt = float(self.scenario.controller.dt)
        if self.max_age is None:
            self.max_age = DEFAULT_AGE_PERIODS * self.dt
        self._own: deque[tuple[float, tuple[float, float]]] = deque(maxlen=_HISTORY)
        self._plan: tuple[Any, ...] | None = None

    # ------------------------------------------------------------ network in
    def hear_pose(self, w: PoseWire) -> None:
        """Keep ``w`` if it is a neighbour's newest broadcast.

        Parameters
        ----------
        w
            A validated pose broadcast (its robot checked against its key).
        """
        if w.agent not in self.neighbors:
            return
        old = self.heard.get(w.agent)
        if old is None or w.t > old.t:
            self.heard[w.agent] = w

    def hear_message(self, msg: Message, sender_body: tuple[float, float]) -> None:
        """Queue ``msg`` (validated, addressed to this robot) for the next period.

        Parameters
        ----------
        msg
            The message.
        sender_body
            The sender's body position when it sent the message.
        """
        self.pending.append(_Pending(msg, (float(sender_body[0]), float(sender_body[1]))))

    # --------------------------------------------------------------- period
    def _own_body_at(self, t: float) -> tuple[float, float] | None:
        """This robot's body at time ``t``: its newest sample not after ``t`` (the oldest
        kept if all are later)."""
        best = None
        for ts, body in self._own:
            if ts <= t + 1e-9:
                best = body
            else:
                break
        if best is None and self._own:
            best = self._own[0][1]
        return best

    def neighbours_in_range(
        self, t: float, body: tuple[float, float]
    ) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
        """The neighbours the agent senses at ``t``, as ``(point, body)`` predicted to
        ``t`` from their newest broadcasts younger than the age bound, within ``r`` of
        ``body``.

        Parameters
        ----------
        t
            Now (s, the robot's clock).
        body
            This robot's body position.
        """
        assert self.max_age is not None
        out: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {}
        for b in self.neighbors:
            w = self.heard.get(b)
            if w is None or t - w.t > self.max_age + 1e-9:
                continue
            h = t - w.t
            dx, dy = h * w.u[0], h * w.u[1]
            nb = (w.body[0] + dx, w.body[1] + dy)
            if math.dist(nb, body) <= self.radius:
                out[b] = ((w.point[0] + dx, w.point[1] + dy), nb)
        return out

    def period(self, k: int, t: float, pose: Pose) -> PeriodOutput:
        """Period ``k`` at time ``t``: observe, step the agent, say what to do.

        Parameters
        ----------
        k
            The period's number.
        t
            Its time on the robot's clock (s since the run's start).
        pose
            The robot's pose, read from its port.
        """
        self._own.append((pose.t, pose.body))
        inbox: list[Message] = []
        dropped: list[Event] = []
        # a message sent in this period (or a later one) waits for the next: a sender's
        # period k may run before this robot's period k (this one late) and what it sent
        # arrive first; taking it now would answer within the period it was sent in,
        # which no robot on time could, and make the protocol's order depend on which
        # process the operating system ran first (Section III-B: a reply follows its
        # message; the simulator delivers in the next period, and so does this)
        held = [p for p in self.pending if p.msg.t > t - 0.5 * self.dt]
        for p in (p for p in self.pending if p.msg.t <= t - 0.5 * self.dt):
            own = self._own_body_at(p.msg.t) or pose.body
            d = math.dist(own, p.sender_body)
            if d > self.radius:
                dropped.append(message_dropped(p.msg.t, p.msg, d, "out of range"))
            else:
                inbox.append(p.msg)
        self.pending = held
        self.dropped_total += len(dropped)
        # the neighbours at the instant of this robot's own pose sample, so that the
        # relative positions the agent steps on are of one instant (a late period's
        # sample is later than k dt; docs/control.md 9.12 takes the age at the sample)
        near = self.neighbours_in_range(pose.t, pose.body)
        points = {b: pb[0] for b, pb in near.items() if pb[0] != pb[1]}
        obs = Observation(
            t,
            pose.point,
            {b: pb[1] for b, pb in near.items()},
            tuple(inbox),
            None if pose.body == pose.point else pose.body,
            points or None,
        )
        res = self.step(obs)
        if any(e.type == "request_denied" for e in res.events):
            res = replace(res, events=tuple(self._why_unsensed(e, pose.t) for e in res.events))
        u = res.control.u
        bcast = PoseWire(
            agent=self.agent_id,
            k=k,
            t=max(0.0, pose.t),
            point=pose.point,
            body=pose.body,
            theta=pose.theta,
            u=(float(u[0]), float(u[1])),
        )
        # how old each sensed neighbour's newest broadcast was (for the record: the
        # pose age the follower's guarantee allows for, docs/control.md)
        ages = {b: pose.t - self.heard[b].t for b in near}
        return PeriodOutput(
            obs, res, bcast, tuple(dropped), self._entry(k, obs, res, pose, dropped, ages)
        )

    def _why_unsensed(self, e: Event, t: float) -> Event:
        """``e``, a denial as out of range, with why the requester was not sensed when
        it was because no broadcast of its was younger than the age bound (a lost or late
        pose, not the distance): the record then says so, and verify judges the denial by
        what the robot could sense (docs/verification.md, "Field runs")."""
        reason = str(e.data.get("reason", ""))
        peer = str(e.data.get("peer", ""))
        if e.type != "request_denied" or not reason.startswith(UNSENSED_DENIAL):
            return e
        assert self.max_age is not None
        w = self.heard.get(peer)
        if w is not None and t - w.t <= self.max_age + 1e-9:
            return e  # heard in time: beyond r
        newest = "none heard" if w is None else f"the newest {t - w.t:.3f} s old"
        why = f"{reason} ({STALE_BROADCAST} {self.max_age:g} s of {peer}: {newest})"
        return Event(e.t, e.type, e.agent, {**e.data, "reason": why})

    def step(self, obs: Observation) -> StepResult:
        """Step the agent on ``obs`` (a failure is recorded, never raised).

        Parameters
        ----------
        obs
            The observation.
        """
        try:
            return self.agent.step(obs)
        except Exception as err:  # the agent must not take the process down
            log.exception("robot %s: step at t = %.3f failed", self.agent_id, obs.t)
            ev = make_event(
                obs.t, "agent_error", self.agent_id, reason=f"{type(err).__name__}: {err}"
            )
            return StepResult(Velocity((0.0, 0.0)), (), (ev,), "nav", None)

    def _entry(
        self,
        k: int,
        obs: Observation,
        res: StepResult,
        pose: Pose,
        dropped: list[Event],
        ages: dict[str, float],
    ) -> dict[str, Any]:
        """The journal line of a period: what was observed (received messages included,
        so a restart can replay it), the pose sample, and what the agent did."""
        entry: dict[str, Any] = {
            "k": k,
            "obs": observation_dict(obs),
            "pose": {
                "t": pose.t,
                "body": list(pose.body),
                "point": list(pose.point),
                "theta": pose.theta,
            },
            "mode": res.mode,
            "goal": res.goal,
            "u": [float(res.control.u[0]), float(res.control.u[1])],
            "events": [e.to_dict() for e in (*dropped, *res.events)],
            "sent": [message_payload(m) for m in res.outbox],
            "ages": ages,
        }
        if res.formation is not None:
            law = res.formation.law
            entry["formation"] = {
                "request": res.formation.request,
                "leader": law.leader,
                "law": {f: getattr(law, f) for f in law.__dataclass_fields__},
            }
        if res.plan is not None:
            plan = (tuple(res.plan.prefix), tuple(res.plan.suffix), res.plan.replans)
            if plan != self._plan:
                self._plan = plan
                entry["plan"] = {
                    "prefix": list(plan[0]),
                    "suffix": list(plan[1]),
                    "replans": plan[2],
                }
        return entry
