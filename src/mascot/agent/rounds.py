"""The requester's side of a predefined request (Section IV-C): its rounds and its trigger.

A predefined request (the scenario's ``requests``) is sent in rounds: the first when its
trigger fires, a new one after a finished round when the trigger is ``repeat`` and the two
agents met again (Case III). :class:`RequestRound` is one round as its requester records
it (keyed by :class:`~mascot.agent.messages.RoundKey`); :class:`Trigger` is the request's
sending state and the rules of when it is due. The protocol
(:class:`~mascot.agent.protocol.Protocol`) decides what is sent.

Public API
----------
RequestRound, Trigger, Pending, in_flight_reason, stale_goals_reason, STALE_GOALS
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from ..epsilons import TIME_EPS
from ..scenario import RequestSpec, TriggerAt
from .messages import Message, RoundKey
from .period import Period

if TYPE_CHECKING:
    from .protocol import Timing

__all__ = [
    "RequestRound",
    "Trigger",
    "Pending",
    "in_flight_reason",
    "stale_goals_reason",
    "STALE_GOALS",
]


@dataclass
class RequestRound:
    """One round of a predefined request, as its requester sees it."""

    key: str
    name: str
    peer: str
    kind: Literal["service", "formation"]
    msg_id: str | None = None
    sent_at: float | None = None
    last_try: float | None = None
    confirmed_at: float | None = None
    confirm_stamp: float | None = None
    """The confirmation's own time (``Message.t``: the peer's clock, when it confirmed)."""
    denied_at: float | None = None
    finished_at: float | None = None

    @property
    def outstanding(self) -> bool:
        """Confirmed and not finished: the peer still serves it."""
        return self.confirmed_at is not None and self.finished_at is None

    def in_flight(self, ctx: Period, dwell: float) -> bool:
        """Sent within the last ``dwell`` to a peer in range, and neither confirmed nor
        denied: its reply may arrive in the next period (docs/control.md section 9.11).

        Parameters
        ----------
        ctx
            The period.
        dwell
            ``delta_d`` (s).
        """
        return (
            self.msg_id is not None
            and self.confirmed_at is None
            and self.denied_at is None
            and self.peer in ctx.neighbors
            and self.last_try is not None
            and ctx.t - self.last_try <= dwell + TIME_EPS
        )


@dataclass
class Trigger:
    """Sending state of one predefined request (Section IV-C, "request triggers")."""

    spec: RequestSpec
    rounds: int = 0
    current: RequestRound | None = None
    apart_since_finish: bool = False
    apart_since_denial: bool = False
    apart_from: float | None = None
    last_try: float = -math.inf

    @property
    def spent(self) -> bool:
        """Whether the trigger can never send again: its round was confirmed and the
        trigger is not ``repeat`` (a round's confirmation is never taken back, and only a
        ``repeat`` trigger starts a round after a confirmed one)."""
        cur = self.current
        return cur is not None and cur.confirmed_at is not None and self.spec.trigger != "repeat"

    def track_meeting(self, ctx: Period, timing: Timing) -> None:
        """Note when the two parted: a later meeting may repeat or retry the request.

        Parameters
        ----------
        ctx
            The period.
        timing
            The protocol's times (``remeet_after``).
        """
        cur = self.current
        if ctx.in_range(self.spec.to):
            self.apart_from = None
        elif cur is not None:
            self.apart_from = ctx.t if self.apart_from is None else self.apart_from
            if ctx.t - self.apart_from >= timing.remeet_after - TIME_EPS:
                # they parted: the next meeting is a new one
                self.apart_since_finish = cur.finished_at is not None
                self.apart_since_denial = cur.denied_at is not None

    def poll(self, ctx: Period, timing: Timing) -> bool:
        """:meth:`track_meeting`, then :meth:`due`: the period's look at the trigger, with
        the common cases short (peer in range: met; out of range with no round: nothing
        to note and not due).

        Parameters
        ----------
        ctx
            The period.
        timing
            The protocol's times.
        """
        if self.spec.to in ctx.neighbors:
            self.apart_from = None
            return self.due(ctx, timing)
        if self.current is not None:
            self.track_meeting(ctx, timing)
        return False

    def due(self, ctx: Period, timing: Timing) -> bool:
        """In range, ``delta_d`` after the last try, past a denial's wait and the trigger's
        time.

        Parameters
        ----------
        ctx
            The period.
        timing
            The protocol's times (``dwell``, ``retry_after_denial``).
        """
        t, spec, cur = ctx.t, self.spec, self.current
        if not ctx.in_range(spec.to) or t - self.last_try < timing.dwell - TIME_EPS:
            return False
        if cur is not None and cur.denied_at is not None and cur.confirmed_at is None:
            # denied: try again at a later meeting, or after retry_after_denial in this one
            wait = timing.retry_after_denial - TIME_EPS
            if not self.apart_since_denial and t - cur.denied_at < wait:
                return False
        return not (isinstance(spec.trigger, TriggerAt) and t < spec.trigger.at - TIME_EPS)

    def new_round(self) -> RequestRound:
        """Start the request's next round (keyed ``"<name>#<n>"``) and make it current."""
        spec = self.spec
        self.rounds += 1
        key = RoundKey(spec.name, self.rounds)
        cur = RequestRound(str(key), spec.name, spec.to, spec.kind)
        self.current = cur
        self.apart_since_finish = False
        return cur


@dataclass
class Pending:
    """A message resent until acknowledged (service finish, release)."""

    msg: Message
    last_sent: float


def in_flight_reason(
    rounds: Iterable[RequestRound],
    ctx: Period,
    dwell: float,
    kind: Literal["service", "formation"],
    peer: str,
    *,
    to_peer: bool,
) -> str | None:
    """The denial reason while an own request of ``kind`` is in flight to ``peer``
    (``to_peer``) or to anyone else (:meth:`RequestRound.in_flight`), or ``None``.

    A formation request's ``goals`` are the leader's path only if its plan does not change
    before it leads (docs/control.md section 9.11): while its formation request is in
    flight a leader denies a third agent's service, and a follower denies a formation
    request crossing its own service request to that leader.

    Parameters
    ----------
    rounds
        The agent's own rounds.
    ctx
        The period.
    dwell
        ``delta_d`` (s).
    kind
        The kind of own request looked for.
    peer
        The sender of the request being answered.
    to_peer
        Look for a request to ``peer`` (True) or to anyone else (False).
    """
    for r in rounds:
        if r.kind == kind and (r.peer == peer) == to_peer and r.in_flight(ctx, dwell):
            return f"awaiting the reply to its own {kind} request {r.key}"
    return None


STALE_GOALS = "confirmed after the formation request was sent"
"""The end of a follower's denial of a formation request whose goals may predate its
leader's plan (:func:`stale_goals_reason`); ``mascot verify`` recognises it."""


def stale_goals_reason(rounds: Iterable[RequestRound], leader: str, request_t: float) -> str | None:
    """The denial reason when the leader confirmed an own service request of this agent's
    after it sent the formation request sent at ``request_t``, or ``None``.

    The crossing rule (:func:`in_flight_reason`) assumes the formation request arrives
    while the service request is still unanswered: with replies one period long it does.
    A field network can deliver the leader's confirmation together with its formation
    request, or first (both then find the service answered); the request's ``goals`` are
    the leader's plan before that service was added to it (docs/control.md section 9.11,
    assumption (B1)), so the follower denies, and the leader asks again with its new plan.
    Both times are the leader's own (``Message.t``), so no two clocks are compared; a
    confirmation in the period the request was sent came before its goals were computed
    (the agent replies, then sends), so it does not count.

    Parameters
    ----------
    rounds
        The agent's own rounds.
    leader
        The sender of the formation request.
    request_t
        The formation request's ``t``.
    """
    for r in rounds:
        if (
            r.kind == "service"
            and r.peer == leader
            and r.confirm_stamp is not None
            and r.confirm_stamp > request_t + TIME_EPS
        ):
            return f"its own service request {r.key} was {STALE_GOALS}"
    return None
