"""The team's rules on the wire: the second gate of every payload (:class:`Team`).

The first gate, :func:`mascot.runtime.wire.decode`, checks a payload against its schema;
this one checks it against the scenario every process of the team runs: the sender id is
the id in the key the payload arrived on, both ends of a message are agents of the team
and neighbours in the scenario's graph, a message concerns a request of the scenario
between those two agents, a request carries that request's kind and task, and a result's
velocity keeps within the controller's speeds. A failure raises
:class:`~mascot.runtime.wire.WireError` with a one-line reason.
"""

from __future__ import annotations

import math

from ..scenario import Scenario
from .keys import check_segment
from .wire import MessageWire, RequestBody, ResultWire, TickWire, WireError

__all__ = ["Team"]


class Team:
    """What the scenario allows on the wire: the second gate of every payload.

    Parameters
    ----------
    scenario
        The validated scenario every process of the team runs.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.ids = tuple(a.id for a in scenario.agents)
        for a in self.ids:
            check_segment("agent id", a)
        self.neighbors = {a.id: frozenset(a.neighbors) for a in scenario.agents}
        self.requests = {r.name: r for r in scenario.requests}
        self.regions = tuple(r.name for r in scenario.regions)
        self.max_speed = 1.5 * scenario.controller.speed + 1e-6
        fs = scenario.controller.follower_speed
        self.max_follow_speed = math.inf if fs is None else 1.5 * fs + 1e-6

    def _member(self, what: str, a: str) -> None:
        if a not in self.neighbors:
            raise WireError(f"{what} {a!r} is not an agent of the team")

    def check_message(self, w: MessageWire, *, sender: str, receiver: str | None = None) -> None:
        """A message that arrived on a key of ``sender`` (and, for an inbox, ``receiver``).

        Parameters
        ----------
        w
            The validated message payload.
        sender
            The agent whose key the message arrived on.
        receiver
            The agent whose inbox key it arrived on, or None for an ``out`` key.

        Raises
        ------
        WireError
            Spoofed sender, unknown agents, not neighbours, unknown request, or a request
            that does not match the scenario's.
        """
        if w.sender != sender:
            raise WireError(
                f"message {w.msg_id}: sender {w.sender!r} does not match the key's {sender!r}"
            )
        if not w.msg_id.startswith(f"{w.sender}:"):
            raise WireError(f"message {w.msg_id}: id is not one of sender {w.sender!r}")
        if receiver is not None and w.receiver != receiver:
            raise WireError(
                f"message {w.msg_id}: receiver {w.receiver!r} does not match the key's {receiver!r}"
            )
        self._member("sender", w.sender)
        self._member("receiver", w.receiver)
        if w.receiver not in self.neighbors[w.sender]:
            raise WireError(f"message {w.msg_id}: {w.sender} and {w.receiver} are not neighbours")
        spec = self.requests.get(w.request)
        if spec is None:
            raise WireError(f"message {w.msg_id}: no request {w.request!r} in the scenario")
        if {spec.from_, spec.to} != {w.sender, w.receiver}:
            raise WireError(
                f"message {w.msg_id}: request {spec.name} is not between "
                f"{w.sender} and {w.receiver}"
            )
        if w.type == "request":
            body = w.body_model
            assert isinstance(body, RequestBody)
            if w.sender != spec.from_ or body.kind != spec.kind or body.task != spec.task:
                raise WireError(
                    f"message {w.msg_id}: does not match request {spec.name} of the scenario"
                )

    def check_result(self, w: ResultWire, *, agent: str) -> None:
        """A result that arrived on ``agent``'s ``out`` key.

        Parameters
        ----------
        w
            The validated result payload.
        agent
            The agent whose ``out`` key the result arrived on.

        Raises
        ------
        WireError
            Spoofed agent, a message or event of another agent, an impossible control.
        """
        if w.agent != agent:
            raise WireError(f"result of {w.agent!r} arrived on the key of {agent!r}")
        self._member("agent", agent)
        for m in w.outbox:
            self.check_message(m, sender=agent)
        for e in w.events:
            if e.agent != agent:
                raise WireError(f"result of {agent}: event of agent {e.agent!r}")
        c = w.control
        cap = self.max_speed if w.mode == "nav" else self.max_follow_speed
        if math.hypot(*c.u) > cap:
            raise WireError(f"result of {agent}: speed {math.hypot(*c.u):.3g} m/s exceeds the cap")
        f = w.formation
        if f is not None:
            leader = f.law.get("leader")
            if (
                not isinstance(leader, str)
                or leader == agent
                or leader not in self.neighbors[agent]
            ):
                raise WireError(f"result of {agent}: cannot follow {leader!r}")
            if f.law.get("follower") != agent:
                raise WireError(f"result of {agent}: formation law is not {leader}->{agent}")
        if w.goal is not None and w.goal not in self.regions:
            raise WireError(f"result of {agent}: unknown goal region {w.goal!r}")

    def check_tick(self, w: TickWire, *, agent: str) -> None:
        """A tick for ``agent``: its neighbours must be scenario neighbours.

        Parameters
        ----------
        w
            The validated tick.
        agent
            The agent the tick is for.
        """
        extra = (set(w.neighbors) | set(w.points or ())) - self.neighbors[agent]
        if extra:
            raise WireError(f"tick for {agent}: {sorted(extra)} are not its neighbours")
