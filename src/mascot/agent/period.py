"""One control period of one agent: what it observes, and what it does (Figure 1).

:class:`Period` is the context every part of the agent's period reads (time, position,
neighbours in range) and the record of what the period does (messages sent, events
logged). The protocol's transitions (:mod:`mascot.agent.protocol`) return :data:`Action` lists;
the agent (:mod:`mascot.agent`) carries them out in order against its planner, its event
monitor and its hybrid controller.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from ..control.formation import FormationLaw
from .events import Event, make_event
from .messages import FormationRequest, Message

__all__ = [
    "Period",
    "Send",
    "Log",
    "AddTask",
    "DropTask",
    "StartFollowing",
    "StopFollowing",
    "Action",
]


@dataclass(frozen=True)
class Send:
    """Send ``msg``."""

    msg: Message


@dataclass(frozen=True)
class Log:
    """Record ``event``."""

    event: Event


@dataclass(frozen=True)
class AddTask:
    """Planner: add the confirmed task of round ``key`` (Section IV-D2, Defs. 4-5)."""

    key: str
    name: str
    kind: Literal["service", "formation"]
    peer: str
    task: str


@dataclass(frozen=True)
class DropTask:
    """Planner: drop the task of round ``key`` (its partner was given up)."""

    key: str


@dataclass(frozen=True)
class StartFollowing:
    """Hybrid controller: ``o2``, follow ``law`` for round ``key`` (Figure 2)."""

    key: str
    law: FormationLaw
    request: str


@dataclass(frozen=True)
class StopFollowing:
    """Hybrid controller: ``o3``, back to navigation, then the planner replans (Figure 2)."""

    reason: str


Action = Send | Log | AddTask | DropTask | StartFollowing | StopFollowing


@dataclass(slots=True)
class Period:
    """The context of one control period of agent ``agent``.

    Attributes
    ----------
    agent
        The agent's id.
    t
        Simulated time (s).
    position
        The agent's position.
    neighbors
        Positions of the neighbours within the communication radius.
    feasible
        The planner's feasibility check of a service task at this position (Section IV-C).
    forbidden
        The regions the agent's tasks forbid now (names), for a formation confirmation.
    lead_goals
        The regions the agent's plan would visit while it leads a formation of this task
        (until the task is done), for its formation request.
    formation_check
        Why the agent cannot follow the sender of a formation request along the path the
        request describes (the confirm check, docs/control.md section 9.11), or ``None``.
    outbox, events
        What the period has sent and logged so far.
    """

    agent: str
    t: float
    position: tuple[float, float]
    neighbors: Mapping[str, tuple[float, float]]
    feasible: Callable[[str], bool] = lambda task: True
    forbidden: Callable[[], tuple[str, ...]] = lambda: ()
    lead_goals: Callable[[str], tuple[str, ...]] = lambda task: ()
    formation_check: Callable[[str, FormationRequest], str | None] = lambda sender, body: None
    outbox: list[Message] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)

    def event(self, type_: str, /, **data: Any) -> Log:
        """A :class:`Log` action of an event of this agent now (``None`` values left out).

        Parameters
        ----------
        type_
            The event type.
        **data
            Its payload.
        """
        return Log(make_event(self.t, type_, self.agent, **data))

    def receipt(self, type_: str, msg: Message, kind: str, /, **extra: Any) -> Log:
        """The record of a reply's arrival (``confirm_received``, ``deny_received``,
        ``done_received``, ``release_received``): who sent it, for which round, and how far
        away the sender is now.

        Parameters
        ----------
        type_
            The event type.
        msg
            The message received.
        kind
            The round's kind (``service`` or ``formation``).
        **extra
            Further payload (``reason``).
        """
        return self.event(
            type_,
            peer=msg.sender,
            request=msg.request,
            round=msg.key,
            kind=kind,
            **extra,
            distance=self.distance(msg.sender),
        )

    def distance(self, peer: str) -> float | None:
        """Distance to ``peer`` if it is in range, else ``None``.

        Parameters
        ----------
        peer
            A neighbour's id.
        """
        q = self.neighbors.get(peer)
        return None if q is None else math.dist(self.position, q)

    def in_range(self, peer: str) -> bool:
        """Whether ``peer`` is within the communication radius.

        Parameters
        ----------
        peer
            A neighbour's id.
        """
        return peer in self.neighbors
