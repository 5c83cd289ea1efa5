"""The request protocol of Section IV-C: the bookkeeping and the rules, as transitions.

Each transition is a method that takes the message or the moment it reacts to and the
period's context (:class:`~mascot.agent.period.Period`), updates the protocol's own bookkeeping
and returns what the agent must do, in order (:data:`~mascot.agent.period.Action`: messages to
send, events to log, planner calls, hybrid-controller events). Nothing here reads a clock,
touches a network, the planner or the controller; the agent (:mod:`mascot.agent`) carries
the actions out.

Variables of Section IV-C, for agent ``i``:

* ``r^s_ji`` -- ``i`` serves a service request of ``j``: :attr:`Protocol.served`;
* ``r^f_ji`` -- ``i`` holds a formation for ``j`` (``i`` is the follower): the key of the
  hybrid state in ``q_form`` (:class:`~mascot.control.hybrid.HybridState`), passed to the
  transitions as ``following``;
* ``r^f_ii`` -- ``i`` executes its own formation task (it leads): :attr:`Protocol.leading`.

Sending (requester ``i`` to ``j``): a service only if ``j`` is not still serving ``i``'s
previous service; a formation only if ``i`` follows nobody and ``j`` is not still serving
``i``'s previous formation. Receiving: deny everything while leading or following,
otherwise confirm (services after the planner's feasibility check, an extension of the
paper). Requests that arrive together are answered formations first, then the larger
sender id first; formation requests over time first come, first served.

Messages carry ids; a duplicate is answered with the reply already given (idempotent).
Messages that must arrive (a service's finish, a release) are resent until acknowledged.

Public API
----------
Protocol (receive, finished, check_partners, send_requests, resend_unacked), Timing;
formation_law; re-exported: RequestRound (from :mod:`mascot.agent.rounds`), reply_order and
Message (from :mod:`mascot.agent.messages`)
"""

from __future__ import annotations

import math
from collections.abc import MutableMapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

from .. import defaults
from ..control.formation import FormationLaw
from ..control.hybrid import HybridState
from ..epsilons import TIME_EPS
from ..planning.adaptation import Finished
from ..scenario import RequestSpec, agent_order_key
from .messages import (
    NO_BODY,
    Confirmation,
    Denial,
    FormationRequest,
    Message,
    MessageBody,
    MessageType,
    RoundKey,
    ServiceRequest,
    formation_law,
    reply_order,
    request_body,
)
from .period import (
    Action,
    AddTask,
    DropTask,
    Period,
    Send,
    StartFollowing,
    StopFollowing,
)
from .rounds import Pending, RequestRound, Trigger, in_flight_reason, stale_goals_reason

Engagement = Literal["literal", "exclusive"]
"""How the receiving rule of Section IV-C is read (:class:`Protocol`)."""

__all__ = [
    "Engagement",
    "Message",
    "MessageType",
    "RequestRound",
    "Timing",
    "Protocol",
    "reply_order",
    "formation_law",
]


@dataclass(frozen=True)
class Timing:
    """The protocol's times (s).

    Attributes
    ----------
    dwell
        ``delta_d``: the least time between two sendings of one message.
    formation_timeout
        Seconds without a partner's state before a formation is abandoned.
    retry_after_denial
        Seconds before a denied request is sent again while the two stay in range (at a
        later meeting it is sent again at once).
    remeet_after
        Seconds out of range after which coming back in range is "a later meeting"
        (trigger ``repeat``).
    """

    dwell: float = 0.0
    formation_timeout: float = defaults.FORMATION_TIMEOUT
    retry_after_denial: float = defaults.RETRY_AFTER_DENIAL
    remeet_after: float = defaults.REMEET_AFTER


@dataclass
class Protocol:
    """The request protocol of one agent (Section IV-C).

    Parameters
    ----------
    agent
        The agent's id.
    requests
        The predefined requests this agent sends.
    timing
        The protocol's times.
    formation_gain, body_margin
        The controller's formation gain, for formation requests that name none, and the
        agent's body margin, sent in its formation requests (docs/control.md 9.11).
    engagement
        How the receiving rule is read. ``literal`` (the default) follows the text of
        Section IV-C: an agent denies every request while it leads or follows, and "may
        confirm and serve multiple service requests simultaneously". ``exclusive`` reads
        it as the paper's case study behaves: an agent that serves, follows or leads
        takes no other contingent engagement (it denies every request) and sends no
        formation request while so engaged (docs/case-study.md).
    """

    agent: str
    requests: tuple[RequestSpec, ...] = ()
    timing: Timing = field(default_factory=Timing)
    formation_gain: float = defaults.FORMATION_GAIN
    engagement: Engagement = defaults.ENGAGEMENT
    body_margin: float = 0.0
    rounds: dict[str, RequestRound] = field(default_factory=dict)
    """Rounds this agent requested, by key."""
    replies: dict[str, Message] = field(default_factory=dict)
    """The reply given to each request received, by the request's msg_id."""
    served: dict[str, tuple[str, str]] = field(default_factory=dict)
    """Confirmed requests this agent serves: key -> (requester, kind)."""
    leading: set[str] = field(default_factory=set)
    """Keys of confirmed formations this agent leads (``r^f_ii``)."""
    follower_forbidden: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Per formation round led: the follower's forbidden regions from its confirmation."""
    _seq: int = 0
    _triggers: list[Trigger] = field(init=False)
    """The triggers that may still send, in the order of ``requests``."""
    _confirmed: bool = False
    """A round was confirmed since :meth:`send_requests` last dropped spent triggers."""
    _unacked: dict[str, Pending] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        self._triggers = [Trigger(r) for r in self.requests]

    # ------------------------------------------------------------------ ids
    def new_id(self) -> str:
        """A fresh message id."""
        self._seq += 1
        return f"{self.agent}:{self._seq}"

    def _msg(
        self,
        to: str,
        type_: MessageType,
        key: str,
        t: float,
        *,
        ref: str = "",
        body: MessageBody = NO_BODY,
        msg_id: str | None = None,
    ) -> Message:
        return Message(msg_id or self.new_id(), self.agent, to, type_, key, t, ref, body)

    # -------------------------------------------------------------- queries
    def may_send(self, kind: str, peer: str, following: str | None = None) -> bool:
        """Section IV-C: may this agent send a request of ``kind`` to ``peer`` now?

        Parameters
        ----------
        kind
            ``service`` or ``formation``.
        peer
            The receiver.
        following
            Key of the formation this agent follows, if any.
        """
        if any(r.peer == peer and r.kind == kind and r.outstanding for r in self.rounds.values()):
            return False  # peer still serves our previous request of this kind
        if kind == "formation" and following is not None:
            return False  # we serve somebody's formation
        if kind == "formation" and self.engagement == "exclusive" and self._engaged():
            return False  # exclusive: no formation request while engaged
        return True

    def _engaged(self) -> bool:
        """Serving a request (a service, or a formation as follower) or leading one."""
        return bool(self.served) or bool(self.leading)

    def awaiting_reply(self, key: str) -> bool:
        """Sent, and neither confirmed nor denied yet.

        Parameters
        ----------
        key
            A round's key.
        """
        r = self.rounds.get(key)
        return (
            r is not None
            and r.msg_id is not None
            and r.confirmed_at is None
            and r.denied_at is None
        )

    def busy_reason(self, following: str | None = None) -> str | None:
        """Why every request is denied now (Section IV-C), or ``None``.

        Parameters
        ----------
        following
            Key of the formation this agent follows, if any.
        """
        if following is not None:
            return f"serving formation {following}"
        if self.leading:
            return f"executing own formation task {sorted(self.leading)[0]}"
        if self.engagement == "exclusive" and self.served:
            return f"serving {min(self.served)} (exclusive engagement)"
        return None

    def _spec(self, name: str) -> RequestSpec:
        for r in self.requests:
            if r.name == name:
                return r
        raise KeyError(name)

    # ------------------------------------------------------------ receiving
    def receive(self, msg: Message, ctx: Period, hybrid: HybridState) -> list[Action]:
        """The transition on one received message (in :func:`reply_order`).

        Parameters
        ----------
        msg
            A message addressed to this agent.
        ctx
            The period.
        hybrid
            The agent's hybrid state (whom it follows).
        """
        following = hybrid.key
        match msg.type:
            case "request":
                return self._on_request(msg, ctx, following)
            case "confirm":
                return self._on_confirm(msg, ctx, following)
            case "deny":
                return self._on_deny(msg, ctx)
            case "done":
                return self._on_done(msg, ctx)
            case "release":
                return self._on_release(msg, ctx, following)
            case "ack":
                return self._on_ack(msg, ctx)

    def _on_request(self, msg: Message, ctx: Period, following: str | None) -> list[Action]:
        old = self.replies.get(msg.msg_id)
        if old is not None:  # a retry of a request we answered: answer the same
            return [Send(old.again(ctx.t))]
        body = msg.body
        if not isinstance(body, ServiceRequest | FormationRequest):
            return []  # the wire lets no such request through
        reason = self.busy_reason(following)
        own, dwell = self.rounds.values(), self.timing.dwell
        if reason is None and isinstance(body, ServiceRequest):
            reason = in_flight_reason(own, ctx, dwell, "formation", msg.sender, to_peer=False)
        if reason is None and isinstance(body, ServiceRequest) and not ctx.feasible(body.task):
            reason = "infeasible with the local task and the services already confirmed"
        if reason is None and isinstance(body, FormationRequest):
            leader = ctx.neighbors.get(msg.sender)
            reason = self._awaiting_own_formation(msg) or body.infeasible(ctx.position, leader)
            reason = reason or in_flight_reason(
                own, ctx, dwell, "service", msg.sender, to_peer=True
            )
            reason = reason or stale_goals_reason(own, msg.sender, msg.t)
            reason = reason or ctx.formation_check(msg.sender, body)  # docs/control.md 9.11
        acts = self._reply(msg, body, ctx, reason)
        if reason is not None:
            return acts
        self.served[msg.key] = (msg.sender, body.kind)
        if isinstance(body, ServiceRequest):
            acts.append(AddTask(msg.key, msg.request, "service", msg.sender, body.task))
        else:
            acts.append(StartFollowing(msg.key, _law(msg, body, self.agent, ctx.t), msg.request))
        return acts

    def _reply(
        self, msg: Message, body: ServiceRequest | FormationRequest, ctx: Period, reason: str | None
    ) -> list[Action]:
        """Confirm ``msg`` (``reason`` is ``None``) or deny it, remembering the reply so a
        duplicate of the request gets the same answer."""
        if reason is None:
            conf = Confirmation(ctx.forbidden()) if isinstance(body, FormationRequest) else NO_BODY
            reply = self._msg(msg.sender, "confirm", msg.key, ctx.t, ref=msg.msg_id, body=conf)
        else:
            reply = self._msg(
                msg.sender, "deny", msg.key, ctx.t, ref=msg.msg_id, body=Denial(reason)
            )
        self.replies[msg.msg_id] = reply
        return [
            Send(reply),
            ctx.event(
                "request_confirmed" if reason is None else "request_denied",
                peer=msg.sender,
                request=msg.request,
                round=msg.key,
                kind=body.kind,
                reason=reason,
                distance=ctx.distance(msg.sender),
            ),
        ]

    def _awaiting_own_formation(self, msg: Message) -> str | None:
        """Replies take one period, so two agents can ask each other for a formation before
        either hears the other; with the paper's instantaneous replies one of them would
        already lead. While its own formation request awaits a reply an agent therefore
        denies formation requests, except that of the very peer it asked when that peer
        has the larger id (Section IV-C: larger ids are answered first): it yields, and the
        peer denies the crossing request by the same rule."""
        waiting = [
            r for r in self.rounds.values() if r.kind == "formation" and self.awaiting_reply(r.key)
        ]
        if not waiting:
            return None
        if any(r.peer == msg.sender for r in waiting) and agent_order_key(
            msg.sender
        ) > agent_order_key(self.agent):
            return None
        return f"awaiting the reply to its own formation request {waiting[0].key}"

    def _on_confirm(self, msg: Message, ctx: Period, following: str | None) -> list[Action]:
        rnd = self.rounds.get(msg.key)
        if rnd is None or rnd.confirmed_at is not None or rnd.msg_id != msg.ref:
            return []  # duplicate or stale
        rnd.confirmed_at = ctx.t
        rnd.confirm_stamp = msg.t
        self._confirmed = True
        # o_ji at the requester: the moment it learns of the confirmation (t_0 of (8)/(9))
        received = ctx.receipt("confirm_received", msg, rnd.kind)
        if rnd.kind != "formation":
            return [received]
        if following is not None:
            # We yielded to a crossing request meanwhile: we cannot lead while we follow.
            rnd.finished_at = None
            self.leading.discard(msg.key)
            release = self._release(msg.sender, msg.key, rnd.name, ctx, reason="already following")
            return [received, *release]
        self.leading.add(msg.key)
        if isinstance(msg.body, Confirmation):
            self.follower_forbidden[msg.key] = msg.body.forbidden
        task = self._spec(rnd.name).task
        return [received, AddTask(msg.key, rnd.name, "formation", msg.sender, task)]

    def _on_deny(self, msg: Message, ctx: Period) -> list[Action]:
        rnd = self.rounds.get(msg.key)
        if rnd is None or rnd.msg_id != msg.ref or rnd.confirmed_at is not None:
            return []  # duplicate or stale
        first = rnd.denied_at is None  # a duplicate of the reply is not logged again
        rnd.denied_at = ctx.t  # retried at a later meeting with a fresh message
        if not first:
            return []
        reason = msg.body.reason if isinstance(msg.body, Denial) else None
        return [ctx.receipt("deny_received", msg, rnd.kind, reason=reason)]

    def _on_done(self, msg: Message, ctx: Period) -> list[Action]:
        acts: list[Action] = [Send(self._msg(msg.sender, "ack", msg.key, ctx.t, ref=msg.msg_id))]
        rnd = self.rounds.get(msg.key)
        if rnd is not None and rnd.finished_at is None:
            rnd.confirmed_at = rnd.confirmed_at if rnd.confirmed_at is not None else ctx.t
            self._confirmed = True
            rnd.finished_at = ctx.t
            acts.append(ctx.receipt("done_received", msg, "service"))
        return acts

    def _on_release(self, msg: Message, ctx: Period, following: str | None) -> list[Action]:
        acts: list[Action] = [Send(self._msg(msg.sender, "ack", msg.key, ctx.t, ref=msg.msg_id))]
        if following != msg.key:
            return acts  # duplicate
        self.served.pop(msg.key, None)
        acts += [
            ctx.receipt("release_received", msg, "formation"),
            StopFollowing(f"released from {msg.request}"),
        ]
        return acts

    def _on_ack(self, msg: Message, ctx: Period) -> list[Action]:
        pending = self._unacked.pop(msg.ref, None)
        if pending is not None and pending.msg.type == "release":
            # Only now do we know the follower is free (Section IV-C: j no longer serves our
            # previous formation); a release lost on the way is resent until acknowledged.
            rnd = self.rounds.get(pending.msg.key)
            if rnd is not None and rnd.finished_at is None:
                rnd.finished_at = ctx.t
        return []

    # ------------------------------------------------------------ finishing
    def finished(self, done: Sequence[Finished], ctx: Period) -> list[Action]:
        """The transition on tasks the planner reports finished (events (c) and (d)).

        Parameters
        ----------
        done
            Finished services (this agent served them) and formation tasks (it led them).
        ctx
            The period.
        """
        acts: list[Action] = []
        for f in done:
            if f.kind == "service":
                self.served.pop(f.key, None)
                acts.append(
                    ctx.event(
                        "service_done", peer=f.peer, request=f.name, round=f.key, kind="service"
                    )
                )
                acts += self._send_reliably(self._msg(f.peer, "done", f.key, ctx.t), ctx.t)
            else:
                self.leading.discard(f.key)
                acts.append(
                    ctx.event(
                        "formation_done",
                        peer=f.peer,
                        request=f.name,
                        round=f.key,
                        kind="formation",
                    )
                )
                acts += self._release(f.peer, f.key, f.name, ctx)
        return acts

    def _release(
        self, peer: str, key: str, name: str, ctx: Period, reason: str | None = None
    ) -> list[Action]:
        """Send the release ``z`` of formation ``key`` to its follower (resent until acked)."""
        acts = self._send_reliably(self._msg(peer, "release", key, ctx.t), ctx.t)
        acts.append(
            ctx.event(
                "release_sent", peer=peer, request=name, round=key, kind="formation", reason=reason
            )
        )
        return acts

    def _send_reliably(self, msg: Message, t: float) -> list[Action]:
        self._unacked[msg.msg_id] = Pending(msg, t)
        return [Send(msg)]

    def releasing(self, ctx: Period) -> bool:
        """Whether a follower in range may still follow this agent: a release it sent is
        not acknowledged yet. Until the follower has taken the release it keeps to ``q_form``
        behind this agent, so the agent keeps to assumption (A2) meanwhile (the leader's
        velocity changes by at most ``delta_L`` a period; docs/deviations.md). A follower
        out of range does not sense this agent, so it cannot follow it.

        Parameters
        ----------
        ctx
            The period.
        """
        for p in self._unacked.values() if self._unacked else ():
            if p.msg.type == "release" and ctx.in_range(p.msg.receiver):
                return True
        return False

    def resend_unacked(self, ctx: Period) -> list[Action]:
        """Resend, every ``delta_d`` while the receiver is in range, each message that must
        arrive and is not acknowledged yet.

        Parameters
        ----------
        ctx
            The period.
        """
        acts: list[Action] = []
        for p in self._unacked.values():
            if ctx.in_range(p.msg.receiver) and ctx.t - p.last_sent >= self.timing.dwell - TIME_EPS:
                p.last_sent = ctx.t
                acts.append(Send(p.msg.again(ctx.t)))
        return acts

    # ------------------------------------------------------------- partners
    def check_partners(
        self, ctx: Period, hybrid: HybridState, last_seen: MutableMapping[str, float]
    ) -> list[Action]:
        """Give up a formation partner silent for longer than the timeout (faults).

        Called every period; it notes in ``last_seen`` the partners in range now.

        Parameters
        ----------
        ctx
            The period.
        hybrid
            The agent's hybrid state (the leader it follows, if any).
        last_seen
            When each formation partner was last in range (since the formation started:
            a sighting before it is never read, as the timeout counts from its start).
        """
        t, limit = ctx.t, self.timing.formation_timeout
        acts: list[Action] = []
        law = hybrid.law
        near = ctx.neighbors
        if law is not None:
            if law.leader in near:
                last_seen[law.leader] = t
            seen = last_seen.get(law.leader, law.t0)
            if t - max(seen, law.t0) > limit:
                if hybrid.key is not None:
                    self.served.pop(hybrid.key, None)
                acts += [
                    ctx.event(
                        "formation_abandoned",
                        peer=law.leader,
                        request=_name(hybrid.key),
                        reason="leader silent",
                    ),
                    StopFollowing("leader silent"),
                ]
        for key in sorted(self.leading) if self.leading else ():
            rnd = self.rounds[key]
            if rnd.peer in near:
                last_seen[rnd.peer] = t
            seen = max(last_seen.get(rnd.peer, -math.inf), rnd.confirmed_at or t)
            if t - seen > limit:
                self.leading.discard(key)
                rnd.finished_at = None
                acts += [
                    ctx.event(
                        "formation_abandoned",
                        peer=rnd.peer,
                        request=rnd.name,
                        reason="follower silent",
                    ),
                    DropTask(key),
                ]
        return acts

    # --------------------------------------------------------------- sending
    def send_requests(self, ctx: Period, hybrid: HybridState) -> list[Action]:
        """The request triggers: send each predefined request that is due (Section IV-C).

        Parameters
        ----------
        ctx
            The period.
        hybrid
            The agent's hybrid state (whom it follows).
        """
        if self._confirmed:
            # a spent trigger's poll changes nothing that is read again, so it is not
            # polled (in a large team most triggers are spent early in the run)
            self._confirmed = False
            self._triggers = [trg for trg in self._triggers if not trg.spent]
        acts: list[Action] = []
        for trg in self._triggers:
            if trg.poll(ctx, self.timing):
                acts += self._try(trg, ctx, hybrid.key)
        return acts

    def _try(self, trg: Trigger, ctx: Period, following: str | None) -> list[Action]:
        """Send the trigger's request now: a new round, the same message again (no reply
        yet), or a fresh message (first try, or a retry after a denial)."""
        spec, cur = trg.spec, trg.current
        if cur is not None and cur.confirmed_at is not None:
            repeat = spec.trigger == "repeat" and cur.finished_at is not None
            if not (repeat and trg.apart_since_finish):
                return []
            cur = None  # Case III: a new round after the previous one finished
        if cur is None:
            if not self.may_send(spec.kind, spec.to, following):
                return []
            cur = self._new_round(trg)
        elif self.awaiting_reply(cur.key):
            if spec.kind == "formation" and following is not None:
                return []  # we follow someone now: we may not ask for a formation
            return [self._resend_request(trg, cur, ctx)]  # lost or out of range
        elif not self.may_send(spec.kind, spec.to, following):
            return []
        return self._send_fresh(trg, cur, ctx)

    def _new_round(self, trg: Trigger) -> RequestRound:
        cur = trg.new_round()
        self.rounds[cur.key] = cur
        return cur

    def _request(self, trg: Trigger, cur: RequestRound, ctx: Period) -> Message:
        assert cur.msg_id is not None
        trg.last_try = cur.last_try = ctx.t
        goals = ctx.lead_goals(trg.spec.task) if trg.spec.kind == "formation" else ()
        body = request_body(trg.spec, self.formation_gain, goals, self.body_margin)
        return self._msg(trg.spec.to, "request", cur.key, ctx.t, body=body, msg_id=cur.msg_id)

    def _resend_request(self, trg: Trigger, cur: RequestRound, ctx: Period) -> Send:
        return Send(self._request(trg, cur, ctx))

    def _send_fresh(self, trg: Trigger, cur: RequestRound, ctx: Period) -> list[Action]:
        trg.apart_since_denial = False
        cur.msg_id = self.new_id()
        cur.denied_at = None
        cur.sent_at = cur.sent_at if cur.sent_at is not None else ctx.t
        spec = trg.spec
        return [
            Send(self._request(trg, cur, ctx)),
            ctx.event(
                "request_sent",
                peer=spec.to,
                request=spec.name,
                round=cur.key,
                kind=spec.kind,
                distance=ctx.distance(spec.to),
            ),
        ]


def _law(msg: Message, body: FormationRequest, follower: str, t0: float) -> FormationLaw:
    """The follower law (13) of a confirmed formation request, its funnel starting at ``t0``."""
    return formation_law(msg.sender, follower, body, t0)


def _name(key: str | None) -> str | None:
    return RoundKey.parse(key).request if key else key
