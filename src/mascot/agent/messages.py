"""The messages of Section IV-C with typed, frozen bodies.

One :class:`Message` travels between two neighbours; its body depends on its type:

* ``request``: :class:`ServiceRequest` (``kind = "service"``, the task ``phi``) or
  :class:`FormationRequest` (``kind = "formation"``, the task and the data of Eq. (3),
  (5), (13): offset ``d_ij``, ``rho0``, ``rho_inf``, ``rate`` ``l``, gain);
* ``deny``: :class:`Denial` (the reason);
* ``confirm``, ``done`` (event (c), a service is finished), ``release`` (``z_ij``, event
  (d)) and ``ack`` (receipt of a ``done`` or ``release``): no data (:data:`NO_BODY`).

Inside the library bodies are these dataclasses; :meth:`Message.to_dict` and
:func:`body_dict` give the JSON objects written to the wire and to files.

A message names the request round it concerns by its key ``"<request name>#<round>"``
(the string on the wire and in ``events.jsonl``'s ``round``); :class:`RoundKey` is that key
typed: it builds it and reads it back.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

from ..control.formation import FormationLaw
from ..scenario import agent_order_key

if TYPE_CHECKING:
    from ..scenario import RequestSpec

__all__ = [
    "RoundKey",
    "Message",
    "MessageType",
    "ServiceRequest",
    "FormationRequest",
    "Denial",
    "Confirmation",
    "NoBody",
    "NO_BODY",
    "MessageBody",
    "RequestBody",
    "body_dict",
    "request_body",
    "reply_order",
    "formation_law",
]

MessageType = Literal["request", "confirm", "deny", "done", "release", "ack"]


class RoundKey(NamedTuple):
    """The key of one round of a predefined request (Section IV-C: a request is sent again,
    in a new round, by the trigger ``repeat``): ``str(key)`` is ``"<request>#<number>"``,
    the form messages and run files carry; :meth:`parse` reads it back.

    Attributes
    ----------
    request
        The request's name (the scenario's ``requests[].name``).
    number
        The round, counted from 1 per request by its requester.

    Examples
    --------
    >>> key = RoundKey("F12", 2)
    >>> str(key)
    'F12#2'
    >>> RoundKey.parse("F12#2") == key
    True
    """

    request: str
    number: int

    @classmethod
    def parse(cls, key: str) -> RoundKey:
        """The :class:`RoundKey` written as ``key``.

        Parameters
        ----------
        key
            ``"<request>#<number>"``: a non-empty name, ``#``, a decimal round number.

        Raises
        ------
        ValueError
            If ``key`` is not of that form (the message names the key and what is wrong).
        """
        name, sep, number = key.rpartition("#")
        if not sep:
            raise ValueError(f"round key {key!r}: no '#' (expected '<request>#<round>')")
        if not name:
            raise ValueError(f"round key {key!r}: no request name before '#'")
        if not (number.isascii() and number.isdigit()):
            raise ValueError(f"round key {key!r}: round {number!r} is not a decimal number")
        return cls(name, int(number))

    def __str__(self) -> str:
        return f"{self.request}#{self.number}"


@dataclass(frozen=True)
class ServiceRequest:
    """Body of a service request: the task ``phi`` the receiver is asked to serve."""

    task: str
    kind: Literal["service"] = "service"


@dataclass(frozen=True)
class FormationRequest:
    """Body of a formation request: the leader's task and the formation of Eq. (3), (5),
    (13) (the receiver is asked to follow the sender)."""

    task: str
    offset: tuple[float, float]
    rho0: float
    rho_inf: float
    rate: float
    gain: float
    goals: tuple[str, ...] = ()
    """The regions the leader's plan visits, in order, until the formation task is done
    (what the follower replays for the confirm check, docs/control.md section 9.11)."""
    leader_margin: float = 0.0
    """The leader's body margin (its control point keeps to regions grown by it)."""
    kind: Literal["formation"] = "formation"

    def infeasible(
        self, follower: tuple[float, float], leader: tuple[float, float] | None
    ) -> str | None:
        """Why a follower at ``follower`` cannot start in the funnel (Eq. (5):
        ``mu(0) < rho0``), or ``None`` when it can.

        Parameters
        ----------
        follower
            The receiver's position.
        leader
            The sender's position, ``None`` when it is not in range.
        """
        if leader is None:
            return "leader not in range"
        off = self.offset
        e = (leader[0] - follower[0] - off[0], leader[1] - follower[1] - off[1])
        mu = e[0] * e[0] + e[1] * e[1]
        if mu >= self.rho0:
            return f"initial formation error mu = {mu:.4g} >= rho0 = {self.rho0} (Eq. (5))"
        return None


@dataclass(frozen=True)
class Denial:
    """Body of a ``deny``: why the request was denied."""

    reason: str


@dataclass(frozen=True)
class Confirmation:
    """Body of the ``confirm`` of a formation request: the regions the follower's task
    forbids (names), so that the leader keeps the follower's slot clear of them at the
    formation start (Eq. (12) with leader-side inflation, docs/control.md section 11)."""

    forbidden: tuple[str, ...] = ()


@dataclass(frozen=True)
class NoBody:
    """Body of a service ``confirm``, ``done``, ``release`` and ``ack``."""


NO_BODY = NoBody()
"""The one empty body."""

RequestBody = ServiceRequest | FormationRequest
MessageBody = ServiceRequest | FormationRequest | Denial | Confirmation | NoBody


def reply_order(messages: Iterable[Message]) -> list[Message]:
    """Order of messages received together (Section IV-C): non-requests first, then
    formation requests before service requests, each from the larger sender id first.

    Parameters
    ----------
    messages
        The messages of one period, in arrival order.
    """
    msgs = list(messages)
    if not msgs:  # most periods
        return msgs
    reqs = sorted(
        (m for m in msgs if m.type == "request"),
        key=lambda m: agent_order_key(m.sender),
        reverse=True,
    )
    reqs.sort(key=lambda m: 0 if isinstance(m.body, FormationRequest) else 1)  # stable
    return [m for m in msgs if m.type != "request"] + reqs


def request_body(
    spec: RequestSpec,
    default_gain: float,
    goals: tuple[str, ...] = (),
    leader_margin: float = 0.0,
) -> RequestBody:
    """The body of a request of ``spec`` (the one place a formation request is built).

    Parameters
    ----------
    spec
        The predefined request of the scenario.
    default_gain
        The controller's formation gain, used when the request names none.
    goals, leader_margin
        For a formation: the regions the sender's plan visits until the formation task is
        done, and the sender's body margin (the follower's confirm check replays the path).
    """
    if spec.kind != "formation":
        return ServiceRequest(spec.task)
    off = spec.offset or (0.0, 0.0)
    assert spec.rho0 is not None and spec.rho_inf is not None and spec.rate is not None
    return FormationRequest(
        task=spec.task,
        offset=(off[0], off[1]),
        rho0=spec.rho0,
        rho_inf=spec.rho_inf,
        rate=spec.rate,
        gain=spec.gain if spec.gain is not None else default_gain,
        goals=goals,
        leader_margin=leader_margin,
    )


def body_dict(body: MessageBody) -> dict[str, Any]:
    """The JSON object of a body (the wire format, docs/runtime.md).

    Parameters
    ----------
    body
        A typed body.

    Raises
    ------
    TypeError
        If ``body`` is not one of the body types (e.g. a plain dict).
    """
    if isinstance(body, ServiceRequest):
        return {"kind": body.kind, "task": body.task}
    if isinstance(body, FormationRequest):
        return {
            "kind": body.kind,
            "task": body.task,
            "offset": list(body.offset),
            "rho0": body.rho0,
            "rho_inf": body.rho_inf,
            "rate": body.rate,
            "gain": body.gain,
            "goals": list(body.goals),
            "leader_margin": body.leader_margin,
        }
    if isinstance(body, Denial):
        return {"reason": body.reason}
    if isinstance(body, Confirmation):
        return {"forbidden": list(body.forbidden)}
    if isinstance(body, NoBody):
        return {}
    raise TypeError(f"not a message body: {body!r}")


@dataclass(frozen=True)
class Message:
    """One message between neighbours.

    Attributes
    ----------
    msg_id
        Unique per sender (``"<sender>:<seq>"``); a retry reuses it.
    type
        ``request`` (service or formation), ``confirm`` / ``deny`` (the reply, Section
        IV-C), ``done`` (a service is finished, event (c)), ``release`` (``z_ij``, the
        formation task is met, event (d)), ``ack`` (receipt of a ``done`` or ``release``).
    key
        The request round it concerns, ``"<request name>#<round>"``.
    ref
        For replies and acks: the ``msg_id`` answered.
    body
        The typed body of the message's type (module docstring).
    """

    msg_id: str
    sender: str
    receiver: str
    type: MessageType
    key: str
    t: float
    ref: str = ""
    body: MessageBody = NO_BODY

    @property
    def request(self) -> str:
        """The request's name (the key without its round)."""
        return RoundKey.parse(self.key).request

    def again(self, t: float) -> Message:
        """The same message (same id) sent again at ``t``.

        Parameters
        ----------
        t
            The time of the new sending.
        """
        return Message(
            self.msg_id, self.sender, self.receiver, self.type, self.key, t, self.ref, self.body
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the wire format of the distributed runtime)."""
        return {
            "msg_id": self.msg_id,
            "sender": self.sender,
            "receiver": self.receiver,
            "type": self.type,
            "key": self.key,
            "t": self.t,
            "ref": self.ref,
            "body": body_dict(self.body),
        }


def formation_law(leader: str, follower: str, body: FormationRequest, t0: float) -> FormationLaw:
    """The follower law (13) a formation request's body gives, its funnel (Eq. (5))
    starting at the confirmation time ``t0``: what the follower runs once it confirms.

    Parameters
    ----------
    leader, follower
        The requester ``i`` and the receiver ``j``.
    body
        The request's body (:func:`mascot.agent.messages.request_body` builds it from the
        scenario's request and the controller's default gain).
    t0
        ``t_0^f`` (s).
    """
    return FormationLaw(
        leader=leader,
        follower=follower,
        offset=(float(body.offset[0]), float(body.offset[1])),
        rho0=float(body.rho0),
        rho_inf=float(body.rho_inf),
        rate=float(body.rate),
        gain=float(body.gain),
        t0=t0,
    )
