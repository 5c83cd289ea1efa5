"""The protocol variables of Section IV-C, rebuilt from events.jsonl for check 4.

The three protocol checks (:mod:`~mascot.verify.messages`,
:mod:`~mascot.verify.requests_sent`, :mod:`~mascot.verify.replies`) share what the run's
events fix before the walk (:class:`EventIndex`: the messages recorded as dropped, when
each requester heard its replies, when each leader executes its own formation task) and
the variables the walk updates event by event (:class:`ProtocolState`: ``r^s``, ``r^f``,
the requests in flight); their findings go to one :class:`Findings`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

from .context import RunContext
from .report import Violation
from .rounds import round_key

__all__ = ["LoggedEvent", "Follow", "OwnRequest", "ProtocolState", "EventIndex", "Findings"]


@dataclass(frozen=True)
class LoggedEvent:
    """The fields of one event the protocol rules read (``raw``: the event itself)."""

    t: float
    type: str
    agent: str
    peer: str | None
    key: str
    kind: str | None
    raw: dict[str, Any]

    @classmethod
    def of(cls, e: dict[str, Any]) -> LoggedEvent:
        """The fields of the event record ``e`` of events.jsonl.

        Parameters
        ----------
        e
            An event record.
        """
        peer = e.get("peer")
        kind = e.get("kind")
        return cls(
            t=float(e["t"]),
            type=str(e["type"]),
            agent=str(e["agent"]),
            peer=None if peer is None else str(peer),
            key=round_key(e),
            kind=None if kind is None else str(kind),
            raw=e,
        )


@dataclass(frozen=True)
class Follow:
    """A follower's current formation: the round and its leader (``r^f`` of the follower)."""

    round: str
    leader: str


@dataclass
class OwnRequest:
    """One of an agent's own formation requests: to whom, when sent, when answered."""

    peer: str
    sent: float
    answered: float | None = None


@dataclass
class ProtocolState:
    """The protocol variables of every agent, rebuilt event by event (Section IV-C).

    Attributes
    ----------
    serving
        ``server -> round -> requester`` of services confirmed and not yet done (``r^s``).
    following
        ``agent -> Follow`` of the formation it follows, or ``None``.
    last_request
        ``(requester, receiver, round) -> t`` of the latest ``request_sent``.
    unanswered
        Requests delivered (not recorded as dropped) and not answered yet.
    together
        ``(receiver, t) -> replies`` given at one time stamp (for the priority rule).
    form_replies
        ``receiver -> [(t reply, t sent, round)]`` of formation replies (first come, first
        served).
    own
        ``requester -> round -> OwnRequest`` of its own formation requests.
    rounds_sent
        ``request name -> rounds sent`` (for the trigger rule).
    confirmed
        ``round -> t`` of its first confirmation.
    """

    serving: dict[str, dict[str, str]] = field(default_factory=lambda: defaultdict(dict))
    following: dict[str, Follow | None] = field(default_factory=dict)
    last_request: dict[tuple[str, str, str], float] = field(default_factory=dict)
    unanswered: list[LoggedEvent] = field(default_factory=list)
    together: dict[tuple[str, float], list[dict[str, Any]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    form_replies: dict[str, list[tuple[float, float, str]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    own: dict[str, dict[str, OwnRequest]] = field(default_factory=lambda: defaultdict(dict))
    rounds_sent: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    confirmed: dict[str, float] = field(default_factory=dict)


def _new_counts() -> dict[str, Any]:
    return {"messages": 0, "max_distance": 0.0, "dropped": 0, "requests": 0, "replies": 0}


@dataclass
class Findings:
    """What the three protocol checks found, per agent.

    Attributes
    ----------
    messages, sent, replies
        ``agent -> list[Violation]`` for the checks ``messages``, ``requests sent`` and
        ``replies``.
    counts
        ``agent -> dict`` of what was looked at (messages, requests, replies, drops).
    """

    messages: dict[str, list[Violation]] = field(default_factory=lambda: defaultdict(list))
    sent: dict[str, list[Violation]] = field(default_factory=lambda: defaultdict(list))
    replies: dict[str, list[Violation]] = field(default_factory=lambda: defaultdict(list))
    counts: dict[str, dict[str, Any]] = field(default_factory=lambda: defaultdict(_new_counts))


class EventIndex:
    """What the run's events fix before the walk: drops, receipts, leading intervals.

    Parameters
    ----------
    ctx
        The run files being judged, read, with their tolerances.
    """

    def __init__(self, ctx: RunContext) -> None:
        self.ctx = ctx
        self._drops = self._dropped()
        self._heard = self._receipts()
        self._leading = self._leading_intervals()

    def _dropped(self) -> set[tuple[float, str, str, str]]:
        out = set()
        for e in self.ctx.run.events:
            if e["type"] == "message_dropped":
                out.add(
                    (round(e["t"], 6), e["agent"], str(e.get("peer")), str(e.get("msg_type", "")))
                )
        return out

    def _receipts(self) -> dict[tuple[str, str], list[float]]:
        """``(requester, round) -> times`` of its ``confirm_received`` / ``deny_received``:
        when it heard the replies to its requests."""
        out: dict[tuple[str, str], list[float]] = defaultdict(list)
        for e in self.ctx.run.events:
            if e["type"] in ("confirm_received", "deny_received"):
                out[(str(e["agent"]), round_key(e))].append(float(e["t"]))
        return out

    def heard_at(self, agent: str, key: str, replied: float) -> float:
        """When ``agent`` heard the reply to its request ``key`` given at ``replied``: its
        first receipt of that round since, else (records without receipts) one latency
        after the reply.

        Parameters
        ----------
        agent
            The requester.
        key
            The request round.
        replied
            When the reply was given (s).
        """
        eps = self.ctx.tol.time_eps
        got = [t for t in self._heard.get((agent, key), ()) if t >= replied - eps]
        return min(got) if got else replied + self.ctx.tol.lat

    def was_dropped(self, t: float, sender: str, receiver: str, msg_type: str) -> bool:
        """Whether a ``message_dropped`` record says this message was not delivered.

        Parameters
        ----------
        t
            When it was sent (s).
        sender
            The sending agent.
        receiver
            The receiving agent.
        msg_type
            The ``msg_type`` of its ``message_dropped`` (``request``, ``confirm`` ...).
        """
        return (round(t, 6), sender, receiver, msg_type) in self._drops

    def _leading_intervals(self) -> dict[str, list[tuple[float, float, str]]]:
        """``leader -> [(from, until, round)]``: when it executes its own formation task
        (``r_ii^f``): from its receipt of the follower's confirmation (``confirm_received``;
        in records without it the confirmation plus one latency) until its
        ``formation_done`` / ``release_sent`` / ``formation_abandoned``."""
        ev = self.ctx.run.events
        out: dict[str, list[tuple[float, float, str]]] = defaultdict(list)
        for k, e in enumerate(ev):
            if e["type"] != "request_confirmed" or e.get("kind") != "formation":
                continue
            leader, key, name = str(e.get("peer")), round_key(e), e.get("request")
            until = math.inf
            for f in ev[k + 1 :]:
                if f["agent"] != leader:
                    continue
                ends = f["type"] in ("formation_done", "release_sent") and round_key(f) == key
                gone = f["type"] == "formation_abandoned" and f.get("request") == name
                if ends or gone:
                    until = f["t"]
                    break
            out[leader].append((self.heard_at(leader, key, e["t"]), until, key))
        return out

    def leads(self, agent: str, t: float) -> str | None:
        """The round of the formation ``agent`` leads at ``t``, or ``None``.

        Parameters
        ----------
        agent
            The agent id.
        t
            The time (s).
        """
        eps = self.ctx.tol.time_eps
        for start, until, key in self._leading[agent]:
            if start - eps <= t < until - eps:
                return key
        return None

    @property
    def exclusive(self) -> bool:
        """Whether the scenario's ``engagement`` is the ``exclusive`` reading."""
        return self.ctx.scenario.get("engagement", "literal") == "exclusive"

    def busy(self, st: ProtocolState, agent: str, t: float) -> str | None:
        """Why ``agent`` must deny at ``t``, or ``None``: it follows or leads a formation
        (Section IV-C); under the ``exclusive`` reading (the scenario's ``engagement``) also
        while it serves a service.

        Parameters
        ----------
        st
            The protocol variables at ``t``.
        agent
            The agent id.
        t
            The time (s).
        """
        cur = st.following.get(agent)
        if cur is not None:
            return f"follows formation {cur.round} of {cur.leader}"
        lead = self.leads(agent, t)
        if lead is not None:
            return f"leads its own formation {lead}"
        if self.exclusive and st.serving[agent]:
            return f"serves service {min(st.serving[agent])} (exclusive engagement)"
        return None
