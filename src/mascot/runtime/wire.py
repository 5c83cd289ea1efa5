"""The wire format of the runtime: JSON payloads validated with pydantic before anything
reaches an agent or the world.

Every payload is one UTF-8 JSON object (at most :data:`MAX_PAYLOAD` bytes; ``NaN`` and
``Infinity`` are refused). Decoding is two gates:

1. **schema** (:func:`decode`): the pydantic models below, ``extra="forbid"``, finite
   numbers, bounded strings and lists; a request body must have the fields of its kind;
2. **team** (:class:`Team`): what the scenario allows. The sender id must be the id in the
   key the payload arrived on, both ends of a message must be agents of the team and
   neighbours in the scenario's graph, a message must concern a request of the scenario
   between those two agents, and a request must carry that request's kind and task.

Failing either raises :class:`WireError` (a :class:`~mascot.errors.ProtocolError`) with a
one-line reason; the nodes log it, count it and drop the payload. Nothing here touches the
network.

Models (one per key kind of :mod:`mascot.runtime.keys`): :class:`MessageWire` (a
:class:`~mascot.agent.protocol.Message` plus the radio's delivery number ``seq``),
:class:`TickWire` (an :class:`~mascot.agent.Observation` without the messages, which
travel on the inbox keys and are listed by ``seq``), :class:`ResultWire` (a
:class:`~mascot.agent.StepResult`: control incl. the :class:`FormationLaw` fields, outbox,
events, mode, goal, and the plan still to go), :class:`StateWire`, :class:`StatusWire`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Literal, TypeVar

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    create_model,
    model_validator,
)

from .. import safe_input
from ..agent import FormationStatus, Observation, StepResult, Velocity
from ..agent.events import EVENT_FIELDS, RESERVED, Event
from ..agent.messages import (
    NO_BODY,
    Confirmation,
    Denial,
    FormationRequest,
    Message,
    MessageBody,
    ServiceRequest,
)
from ..errors import ProtocolError
from ..runfiles import json_default
from ..safe_input import InputError
from ..scenario import Scenario
from .keys import check_segment

__all__ = [
    "MAX_PAYLOAD",
    "WireError",
    "MessageWire",
    "EventWire",
    "VelocityWire",
    "FormationWire",
    "ConfirmBody",
    "ResultWire",
    "TickWire",
    "StateWire",
    "StatusWire",
    "Team",
    "should_log",
    "decode",
    "parse_json",
    "validate",
    "encode",
    "message_payload",
    "to_message",
    "result_payload",
    "to_step_result",
    "observation_dict",
    "observation_from_dict",
]

MAX_PAYLOAD = 256 * 1024
"""Largest accepted payload (bytes)."""


class WireError(ProtocolError):
    """A payload that is not valid JSON, breaks its schema, or is not allowed for the team."""


# ------------------------------------------------------------------------- schema

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Time = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Id = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.\-]{1,64}$")]
Point = tuple[Finite, Finite]
Text = Annotated[str, Field(max_length=2000)]


class _Wire(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RequestBody(_Wire):
    """Body of a ``request`` (Section III-B): kind and task, and for a formation the data
    of Eq. (3), (5), (13)."""

    kind: Literal["service", "formation"]
    task: Text
    offset: Point | None = None
    rho0: Positive | None = None
    rho_inf: Positive | None = None
    rate: Positive | None = None
    gain: Positive | None = None

    @model_validator(mode="after")
    def _formation_fields(self) -> RequestBody:
        extra = ("offset", "rho0", "rho_inf", "rate", "gain")
        if self.kind == "formation":
            missing = [f for f in extra if getattr(self, f) is None]
            if missing:
                raise ValueError(f"a formation request needs {', '.join(missing)}")
            assert self.rho0 is not None and self.rho_inf is not None
            if not self.rho_inf < self.rho0:
                raise ValueError("rho_inf must be < rho0 (Eq. (5))")
        elif any(getattr(self, f) is not None for f in extra):
            raise ValueError("a service request has only kind and task")
        return self


class DenyBody(_Wire):
    """Body of a ``deny``."""

    reason: Text


class EmptyBody(_Wire):
    """Body of ``done``, ``release``, ``ack``."""


class ConfirmBody(_Wire):
    """Body of a ``confirm``: empty for a service, the follower's forbidden regions (names)
    for a formation."""

    forbidden: tuple[Annotated[str, Field(max_length=100)], ...] | None = Field(
        default=None, max_length=1024
    )


_BODIES: dict[str, type[_Wire]] = {
    "request": RequestBody,
    "deny": DenyBody,
    "confirm": ConfirmBody,
    "done": EmptyBody,
    "release": EmptyBody,
    "ack": EmptyBody,
}


class MessageWire(_Wire):
    """A :class:`~mascot.agent.messages.Message` on ``agent/<receiver>/inbox/<sender>`` (and in
    a result's ``outbox``); ``seq`` is the world radio's delivery number. The body is
    validated with the model of the message's type, kept as :attr:`body_model`."""

    msg_id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.\-]{1,64}:[0-9]{1,18}$")]
    sender: Id
    receiver: Id
    type: Literal["request", "confirm", "deny", "done", "release", "ack"]
    key: Annotated[str, Field(pattern=r"^[^\s#]{1,100}#[0-9]{1,9}$")]
    t: Time
    ref: Annotated[str, Field(max_length=90)] = ""
    body: dict[str, Any] = Field(default_factory=dict)
    seq: Annotated[int, Field(ge=0)] | None = None
    _body_model: _Wire = PrivateAttr()

    @model_validator(mode="after")
    def _body(self) -> MessageWire:
        self._body_model = _BODIES[self.type].model_validate(self.body)
        if self.type in ("confirm", "deny", "ack") and not self.ref:
            raise ValueError(f"a {self.type} must name the message it answers (ref)")
        return self

    @property
    def body_model(self) -> _Wire:
        """The validated body (:class:`RequestBody`, :class:`DenyBody` or
        :class:`EmptyBody`)."""
        return self._body_model

    @property
    def request(self) -> str:
        """The request's name (the key without its round)."""
        return self.key.rsplit("#", 1)[0]


Name = Annotated[str, Field(max_length=100)]

_EVENT_FIELD_TYPES: dict[str, Any] = {
    "plan": "PlanWire",
    "reason": Annotated[str, Field(max_length=20_000)],  # e.g. a planner's explanation
    "region": Name,
    "peer": Id,
    "request": Name,
    "round": Annotated[str, Field(max_length=110)],
    "kind": Literal["service", "formation"],
    "distance": Annotated[float, Field(ge=0, allow_inf_nan=False)],
    "mode": Literal["nav", "form"],
    "msg_type": Literal["request", "confirm", "deny", "done", "release", "ack"],
    "msg_id": Annotated[str, Field(max_length=90)],
    "rho0": Positive,
}
"""The value of each event payload field on the wire."""


class EventWire(_Wire):
    """An :class:`~mascot.agent.events.Event`: the payload ``data`` is validated with the model of
    its type (:data:`~mascot.agent.events.EVENT_FIELDS`); it may not carry ``t``, ``type`` or
    ``agent``."""

    t: Time
    type: Annotated[str, Field(pattern=r"^[a-z_]{1,40}$")]
    agent: Id
    data: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _payload(self) -> EventWire:
        bad = RESERVED.intersection(self.data)
        if bad:
            raise ValueError(f"event data may not carry {sorted(bad)[0]!r}")
        model = _EVENT_MODELS.get(self.type)
        if model is None:
            raise ValueError(f"unknown event type {self.type!r}")
        model.model_validate(self.data)
        return self


class VelocityWire(_Wire):
    """The control in every mode: the control point's velocity ``u`` held over the
    period."""

    kind: Literal["velocity"] = "velocity"
    u: Point


class FormationWire(_Wire):
    """In ``form``, for the record: the confirmed formation (the fields of
    :class:`~mascot.control.formation.FormationLaw`) the world logs to formation.csv."""

    law: dict[str, Any]
    request: Annotated[str, Field(max_length=100)] = ""


class PlanWire(_Wire):
    """``{"prefix": [...], "suffix": [...]}`` in region names."""

    prefix: list[Annotated[str, Field(max_length=100)]]
    suffix: list[Annotated[str, Field(max_length=100)]]


_EVENT_MODELS: dict[str, type[_Wire]] = {
    kind: create_model(  # type: ignore[call-overload]
        f"{kind.title().replace('_', '')}Data",
        __base__=_Wire,
        **{
            f: (PlanWire if _EVENT_FIELD_TYPES[f] == "PlanWire" else _EVENT_FIELD_TYPES[f], None)
            for f in fields
        },
    )
    for kind, fields in EVENT_FIELDS.items()
}
"""One payload model per event type."""


class ResultWire(_Wire):
    """What agent ``agent`` did in period ``k`` (on ``agent/<id>/out``)."""

    k: Annotated[int, Field(ge=0)]
    agent: Id
    t: Time
    control: VelocityWire
    formation: FormationWire | None = None
    outbox: list[MessageWire] = Field(default_factory=list, max_length=256)
    events: list[EventWire] = Field(default_factory=list, max_length=1024)
    mode: Literal["nav", "form"]
    goal: Annotated[str, Field(max_length=100)] | None = None
    plan: PlanWire | None = None
    replans: Annotated[int, Field(ge=0)] | None = None


class TickWire(_Wire):
    """The world's observation for one agent in period ``k`` (on ``agent/<id>/tick``).

    ``inbox`` lists the ``seq`` of the messages delivered this period, published on the
    agent's inbox keys before the tick (``None``: take every message that arrived).
    ``neighbors`` are the neighbours within ``r`` that are up (their bodies), ``points``
    the control points of those that are unicycles; ``position`` is the agent's control
    point and ``body`` its body position when that differs (a unicycle). After a restart: ``acked``
    is the last period whose result the world has from this agent, ``ticked`` the last
    period before this one in which the world ticked it, i.e. in which the others last
    saw it (-1: none).
    """

    run: Annotated[str, Field(max_length=64)]
    k: Annotated[int, Field(ge=0)]
    t: Time
    position: Point
    body: Point | None = None
    neighbors: dict[Id, Point] = Field(max_length=1024)
    points: dict[Id, Point] | None = Field(default=None, max_length=1024)
    inbox: list[Annotated[int, Field(ge=0)]] | None = Field(default=None, max_length=4096)
    acked: Annotated[int, Field(ge=-1)] = -1
    ticked: Annotated[int, Field(ge=-1)] = -1
    instance: Id | None = None
    """The agent process the world admitted for this id (``agent/<id>/alive/<instance>``)."""


class StateWire(_Wire):
    """An agent's state after a step (on ``agent/<id>/state``), for monitors and peers."""

    agent: Id
    k: Annotated[int, Field(ge=0)]
    t: Time
    position: Point
    mode: Literal["nav", "form"]
    goal: Annotated[str, Field(max_length=100)] | None = None


class StatusWire(_Wire):
    """The world's run status (on ``world/status``); ``alive`` lists the agents whose
    process is on the network (liveliness token seen), ``admitted`` which process of each
    id the world admitted (one per id, the first whose token it saw)."""

    run: Annotated[str, Field(max_length=64)]
    state: Literal["waiting", "running", "finished", "stopped"]
    k: Annotated[int, Field(ge=0)] = 0
    t: Time = 0.0
    alive: list[Id] = Field(default_factory=list)
    admitted: dict[Id, Id] = Field(default_factory=dict, max_length=1024)
    """Agent id -> the instance of the process the world admitted for it."""


# ------------------------------------------------------------------------- codec

W = TypeVar("W", bound=_Wire)


MAX_INT_DIGITS = 18
"""Longest integer accepted in a payload (decimal digits): every integer of the wire
format (periods, delivery numbers, region indices) fits in a signed 64-bit word."""


def _lone_surrogate(obj: Any) -> bool:
    """Whether a parsed JSON value holds a string with a lone surrogate (``"\\ud800"``):
    valid JSON, but not text; it would fail when the world writes its files."""
    stack = [obj]
    while stack:
        x = stack.pop()
        if isinstance(x, str):
            try:
                x.encode("utf-8")
            except UnicodeEncodeError:
                return True
        elif isinstance(x, dict):
            stack.extend(x.keys())
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x)
    return False


def parse_json(payload: bytes | str) -> Any:
    """The JSON value of one payload, whatever the bytes.

    Parameters
    ----------
    payload
        The bytes (or text) received, at most :data:`MAX_PAYLOAD` bytes.

    Raises
    ------
    WireError
        Too large, not UTF-8, not JSON, nested too deeply (``RecursionError``), a number
        out of range (``1e400``, more than :data:`MAX_INT_DIGITS` digits), ``NaN`` /
        ``Infinity`` (:func:`mascot.safe_input.parse_json`, strict JSON), or a lone
        surrogate in a string. Every failure of the parser is
        turned into a ``WireError``: nothing a peer sends escapes as another exception.
    """
    if len(payload) > MAX_PAYLOAD:
        raise WireError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    try:
        data = safe_input.parse_json(payload, max_int_digits=MAX_INT_DIGITS)
    except InputError as err:  # not UTF-8 is not JSON either (RFC 8259: JSON is UTF-8)
        why = err.reason
        raise WireError(
            why if why.startswith("not valid JSON") else f"not valid JSON ({why})"
        ) from None
    escaped = b"\\u" in payload if isinstance(payload, bytes) else "\\u" in payload
    if escaped and _lone_surrogate(data):
        raise WireError("not valid JSON (a string holds a lone surrogate)")
    return data


def encode(obj: Mapping[str, Any] | _Wire) -> bytes:
    """One payload: compact JSON, no NaN.

    Parameters
    ----------
    obj
        A JSON object, or a wire model (dumped with its ``None`` fields).
    """
    if isinstance(obj, BaseModel):
        obj = obj.model_dump(mode="json", exclude_none=False)
    return json.dumps(obj, allow_nan=False, separators=(",", ":"), default=json_default).encode()


def decode(model: type[W], payload: bytes | str) -> W:
    """Parse and validate one payload.

    Parameters
    ----------
    model
        The wire model the payload must match.
    payload
        The bytes (or text) received.

    Raises
    ------
    WireError
        Too large, not UTF-8 JSON, not an object, NaN / Infinity, or a schema error (the
        first, as ``field: reason``).
    """
    data = parse_json(payload)
    if not isinstance(data, dict):
        raise WireError(f"expected a JSON object, got {type(data).__name__}")
    return validate(model, data)


def validate(model: type[W], data: Any) -> W:
    """Validate a parsed JSON value against ``model``.

    Parameters
    ----------
    model
        The wire model.
    data
        The parsed JSON value (e.g. from :func:`parse_json`).

    Raises
    ------
    WireError
        A schema error (the first, as ``field: reason``), or any other failure of the
        validator (e.g. a ``RecursionError``).
    """
    try:
        return model.model_validate(data)
    except ValidationError as err:
        e = err.errors()[0]
        where = ".".join(str(x) for x in e["loc"]) or "(payload)"
        raise WireError(f"{model.__name__}: {where}: {e['msg']}") from None
    except RecursionError:
        raise WireError(f"{model.__name__}: nested too deeply") from None
    except Exception as err:  # a validator must never take the process down
        raise WireError(f"{model.__name__}: {type(err).__name__}: {str(err)[:200]}") from None


# -------------------------------------------------------------- domain <-> wire


def message_payload(msg: Message, seq: int | None = None) -> dict[str, Any]:
    """The JSON object of ``msg`` (``Message.to_dict`` plus ``seq``).

    Parameters
    ----------
    msg
        The message.
    seq
        The radio's delivery number of the message (see :mod:`mascot.runtime.transport`),
        left out when None.
    """
    d = msg.to_dict()
    if seq is not None:
        d["seq"] = seq
    return d


def _typed_body(b: _Wire) -> MessageBody:
    if isinstance(b, RequestBody):
        if b.kind == "service":
            return ServiceRequest(b.task)
        assert b.offset is not None and b.rho0 is not None and b.rho_inf is not None
        assert b.rate is not None and b.gain is not None
        return FormationRequest(b.task, b.offset, b.rho0, b.rho_inf, b.rate, b.gain)
    if isinstance(b, DenyBody):
        return Denial(b.reason)
    if isinstance(b, ConfirmBody) and b.forbidden is not None:
        return Confirmation(tuple(b.forbidden))
    return NO_BODY


def to_message(w: MessageWire) -> Message:
    """The :class:`~mascot.agent.messages.Message` of a validated payload (typed body).

    Parameters
    ----------
    w
        The validated message payload.
    """
    return Message(
        w.msg_id, w.sender, w.receiver, w.type, w.key, w.t, w.ref, _typed_body(w.body_model)
    )


def _event_payload(e: Event) -> dict[str, Any]:
    return {"t": e.t, "type": e.type, "agent": e.agent, "data": dict(e.data)}


def _law_fields(law: Any) -> dict[str, Any]:
    if dataclasses.is_dataclass(law) and not isinstance(law, type):
        return {f.name: getattr(law, f.name) for f in dataclasses.fields(law)}
    raise WireError(f"a formation status needs a FormationLaw dataclass, got {type(law).__name__}")


def result_payload(
    k: int,
    agent: str,
    t: float,
    res: StepResult,
    *,
    plan: Mapping[str, Sequence[str]] | None = None,
    replans: int | None = None,
    extra_events: Sequence[Event] = (),
) -> dict[str, Any]:
    """The JSON object of agent ``agent``'s result of period ``k``.

    Parameters
    ----------
    k
        The period index.
    agent
        The agent id.
    t
        The period's time (s).
    res
        The agent's step result of the period.
    plan
        The plan's remaining ``prefix`` and ``suffix`` (region names), sent only when changed.
    replans
        The number of replans so far, sent only when changed.
    extra_events
        Events logged before ``res.events`` (e.g. those of the periods replayed on a rejoin).
    """
    c = res.control
    control: dict[str, Any] = {"kind": "velocity", "u": [float(c.u[0]), float(c.u[1])]}
    d: dict[str, Any] = {
        "k": k,
        "agent": agent,
        "t": t,
        "control": control,
        "outbox": [message_payload(m) for m in res.outbox],
        "events": [_event_payload(e) for e in (*extra_events, *res.events)],
        "mode": res.mode,
        "goal": res.goal,
    }
    if res.formation is not None:
        d["formation"] = {"law": _law_fields(res.formation.law), "request": res.formation.request}
    if plan is not None:
        d["plan"] = {"prefix": list(plan["prefix"]), "suffix": list(plan["suffix"])}
    if replans is not None:
        d["replans"] = replans
    return d


def to_step_result(w: ResultWire) -> StepResult:
    """The :class:`~mascot.agent.StepResult` of a validated result (a formation's law
    rebuilt as a :class:`~mascot.control.formation.FormationLaw`).

    Parameters
    ----------
    w
        The validated result payload.

    Raises
    ------
    WireError
        If the law's fields do not make a valid FormationLaw.
    """
    c = w.control
    control = Velocity((c.u[0], c.u[1]))
    status: FormationStatus | None = None
    if w.formation is not None:
        from ..control.formation import FormationLaw

        try:
            law = FormationLaw(**w.formation.law)
        except Exception as err:  # TypeError, ValueError, anything the fields provoke
            raise WireError(f"formation.law: not a FormationLaw ({err})") from None
        status = FormationStatus(law, w.formation.request)
    events = tuple(Event(e.t, e.type, e.agent, dict(e.data)) for e in w.events)
    return StepResult(
        control,
        tuple(to_message(m) for m in w.outbox),
        events,
        w.mode,
        w.goal,
        None,
        status,
    )


def observation_dict(obs: Observation) -> dict[str, Any]:
    """JSON object of an observation with its messages (the agent's journal).

    Parameters
    ----------
    obs
        The observation.
    """
    return {
        "t": obs.t,
        "position": list(obs.position),
        "neighbors": {k: list(v) for k, v in obs.neighbors.items()},
        "inbox": [message_payload(m) for m in obs.inbox],
        **({} if obs.body is None else {"body": list(obs.body)}),
        **({} if obs.points is None else {"points": {k: list(v) for k, v in obs.points.items()}}),
    }


def observation_from_dict(d: Mapping[str, Any]) -> Observation:
    """Inverse of :func:`observation_dict` (messages validated).

    Parameters
    ----------
    d
        A JSON object written by :func:`observation_dict`.
    """
    inbox = tuple(to_message(MessageWire.model_validate(m)) for m in d["inbox"])
    nb = {str(k): (float(v[0]), float(v[1])) for k, v in d["neighbors"].items()}
    p = d["position"]
    b = d.get("body")
    pts = d.get("points")
    return Observation(
        float(d["t"]),
        (float(p[0]), float(p[1])),
        nb,
        inbox,
        None if b is None else (float(b[0]), float(b[1])),
        None if pts is None else {str(k): (float(v[0]), float(v[1])) for k, v in pts.items()},
    )


def should_log(count: int) -> bool:
    """Log the first 20 rejections of a kind, then every 1000th (a flood must not fill
    the disk; every one is counted).

    Parameters
    ----------
    count
        The number of rejections of this kind so far, this one included.
    """
    return count <= 20 or count % 1000 == 0


# ------------------------------------------------------------------------- team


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
