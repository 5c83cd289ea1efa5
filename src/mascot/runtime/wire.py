"""The wire format of the runtime: JSON payloads validated with pydantic before anything
reaches an agent or the world.

Every payload is one UTF-8 JSON object (at most :data:`MAX_PAYLOAD` bytes; ``NaN`` and
``Infinity`` are refused). Decoding is two gates:

1. **schema** (:func:`decode`): the pydantic models below, ``extra="forbid"``, finite
   numbers, bounded strings and lists; a request body must have the fields of its kind;
2. **team** (:class:`~mascot.runtime.team.Team`): what the scenario allows. The sender
   id must be the id in the key the payload arrived on, both ends of a message must be
   agents of the team and neighbours in the scenario's graph, a message must concern a
   request of the scenario between those two agents, and a request must carry that
   request's kind and task.

Failing either raises :class:`WireError` (a :class:`~mascot.errors.ProtocolError`) with a
one-line reason; the nodes log it, count it and drop the payload. Nothing here touches the
network.

Models (one per key kind of :mod:`mascot.runtime.keys`): :class:`MessageWire` (a
:class:`~mascot.agent.protocol.Message` plus the radio's delivery number ``seq``),
:class:`TickWire` (an :class:`~mascot.agent.Observation` without the messages, which
travel on the inbox keys and are listed by ``seq``), :class:`ResultWire` (a
:class:`~mascot.agent.StepResult`: control incl. the :class:`FormationLaw` fields, outbox,
events, mode, goal, and the plan still to go), :class:`StateWire`, :class:`StatusWire`.
The agent's objects become payloads and back in :mod:`mascot.runtime.payloads`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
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
from ..agent.events import EVENT_FIELDS, RESERVED
from ..agent.messages import RoundKey
from ..errors import ProtocolError
from ..run.record import json_default
from ..safe_input import InputError

__all__ = [
    "MAX_PAYLOAD",
    "WireError",
    "WireModel",
    "MessageWire",
    "EventWire",
    "VelocityWire",
    "FormationWire",
    "ConfirmBody",
    "ResultWire",
    "TickWire",
    "StateWire",
    "StatusWire",
    "should_log",
    "decode",
    "parse_json",
    "validate",
    "encode",
    "encode_text",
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


class WireModel(BaseModel):
    """The base of every payload model: unknown fields refused, instances frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class RequestBody(WireModel):
    """Body of a ``request`` (Section III-B): kind and task, and for a formation the data
    of Eq. (3), (5), (13)."""

    kind: Literal["service", "formation"]
    task: Text
    offset: Point | None = None
    rho0: Positive | None = None
    rho_inf: Positive | None = None
    rate: Positive | None = None
    gain: Positive | None = None
    goals: tuple[Annotated[str, Field(max_length=100)], ...] = Field(default=(), max_length=1024)
    """A formation's: the regions the leader's plan visits until its task is done."""
    leader_margin: Time = 0.0
    """A formation's: the leader's body margin (its control point's regions grow by it)."""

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
        elif any(getattr(self, f) is not None for f in extra) or self.goals or self.leader_margin:
            raise ValueError("a service request has only kind and task")
        return self


class DenyBody(WireModel):
    """Body of a ``deny``."""

    reason: Text


class EmptyBody(WireModel):
    """Body of ``done``, ``release``, ``ack``."""


class ConfirmBody(WireModel):
    """Body of a ``confirm``: empty for a service, the follower's forbidden regions (names)
    for a formation."""

    forbidden: tuple[Annotated[str, Field(max_length=100)], ...] | None = Field(
        default=None, max_length=1024
    )


_BODIES: dict[str, type[WireModel]] = {
    "request": RequestBody,
    "deny": DenyBody,
    "confirm": ConfirmBody,
    "done": EmptyBody,
    "release": EmptyBody,
    "ack": EmptyBody,
}


class MessageWire(WireModel):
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
    _body_model: WireModel = PrivateAttr()

    @model_validator(mode="after")
    def _body(self) -> MessageWire:
        self._body_model = _BODIES[self.type].model_validate(self.body)
        if self.type in ("confirm", "deny", "ack") and not self.ref:
            raise ValueError(f"a {self.type} must name the message it answers (ref)")
        return self

    @property
    def body_model(self) -> WireModel:
        """The validated body (:class:`RequestBody`, :class:`DenyBody` or
        :class:`EmptyBody`)."""
        return self._body_model

    @property
    def request(self) -> str:
        """The request's name (the key without its round)."""
        return RoundKey.parse(self.key).request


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


class EventWire(WireModel):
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


class VelocityWire(WireModel):
    """The control in every mode: the control point's velocity ``u`` held over the
    period."""

    kind: Literal["velocity"] = "velocity"
    u: Point


class FormationWire(WireModel):
    """In ``form``, for the record: the confirmed formation (the fields of
    :class:`~mascot.control.formation.FormationLaw`) the world logs to formation.csv."""

    law: dict[str, Any]
    request: Annotated[str, Field(max_length=100)] = ""


class PlanWire(WireModel):
    """``{"prefix": [...], "suffix": [...]}`` in region names."""

    prefix: list[Annotated[str, Field(max_length=100)]]
    suffix: list[Annotated[str, Field(max_length=100)]]


_EVENT_MODELS: dict[str, type[WireModel]] = {
    kind: create_model(  # type: ignore[call-overload]
        f"{kind.title().replace('_', '')}Data",
        __base__=WireModel,
        **{
            f: (PlanWire if _EVENT_FIELD_TYPES[f] == "PlanWire" else _EVENT_FIELD_TYPES[f], None)
            for f in fields
        },
    )
    for kind, fields in EVENT_FIELDS.items()
}
"""One payload model per event type."""


class ResultWire(WireModel):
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


class TickWire(WireModel):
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


class StateWire(WireModel):
    """An agent's state after a step (on ``agent/<id>/state``), for monitors and peers."""

    agent: Id
    k: Annotated[int, Field(ge=0)]
    t: Time
    position: Point
    mode: Literal["nav", "form"]
    goal: Annotated[str, Field(max_length=100)] | None = None


class StatusWire(WireModel):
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

W = TypeVar("W", bound=WireModel)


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


def encode(obj: Mapping[str, Any] | WireModel) -> bytes:
    """One payload: compact JSON, no NaN (:func:`encode_text`, as UTF-8).

    Parameters
    ----------
    obj
        A JSON object, or a wire model (dumped with its ``None`` fields).
    """
    return encode_text(obj).encode()


def encode_text(obj: Mapping[str, Any] | WireModel) -> str:
    """The text of :func:`encode`: compact JSON, no NaN (also a field journal's line).

    Parameters
    ----------
    obj
        A JSON object, or a wire model (dumped with its ``None`` fields).
    """
    if isinstance(obj, BaseModel):
        obj = obj.model_dump(mode="json", exclude_none=False)
    return _ENCODER.encode(obj)


_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"), default=json_default)
"""The encoder of :func:`encode_text`, built once (``json.dumps`` with these arguments
builds one on every call; the text is the same)."""

_NOT_PLAIN = re.compile(
    rb"\\u|NaN|Infinity|(?<![0-9.])[0-9]{%d}|[:\[,]\s*-?[0-9]+(?:\.[0-9]+)?[eE][+-]?[0-9]{3}"
    % (MAX_INT_DIGITS + 1)
)
"""What only :func:`parse_json`'s own checks judge: a ``\\u`` escape (it may be a lone
surrogate), ``NaN`` or ``Infinity``, a run of more digits than :data:`MAX_INT_DIGITS` that is not a
fraction's (an integer too long), a number with an exponent of three digits (``1e400``
overflows; with at most 18 digits before the point and an exponent of two, no number
does). A payload with none of them is
*plain* (one whose text merely looks like them, in a string, is judged by the strict path)."""


_SCREEN = bytes.maketrans(b"123456789E", b"000000000e")
_LONG = b"0" * (MAX_INT_DIGITS + 1)


def _plain(payload: bytes) -> bool:
    """Whether :data:`_NOT_PLAIN` finds nothing in ``payload``.

    Substring searches decide where they suffice: in the payload with its digits made
    ``0``, ``E`` made ``e`` and its signs dropped, each match of the rule leaves one of
    five substrings, so a payload with none of them is plain. The regular expression
    (several times slower than pydantic's whole parse) runs only on one that holds one.
    """
    d = payload.translate(_SCREEN, b"+-")
    if b"\\u" in d or b"NaN" in d or b"Infinity" in d or _LONG in d or b"e000" in d:
        return _NOT_PLAIN.search(payload) is None
    return True


def decode(model: type[W], payload: bytes | str) -> W:
    """Parse and validate one payload.

    A plain payload (:func:`_plain`: every payload the runtime makes) is parsed and
    validated by pydantic in one pass; any other, and any the fast path refuses, by the
    strict path (:func:`parse_json`, then :func:`validate`), whose answer it is in either
    case.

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
    if isinstance(payload, bytes) and len(payload) <= MAX_PAYLOAD and _plain(payload):
        # The fast path: pydantic parses and validates a plain payload in one pass. On a
        # plain payload it reads the same values as parse_json (strict UTF-8 JSON,
        # correctly rounded floats, the last of duplicate keys), so what it accepts the
        # path below accepts as the same model; whatever it refuses goes the path below,
        # whose verdict and message stand (tests/test_runtime_wire_fast.py holds the
        # two paths to the same answers).
        try:
            return model.model_validate_json(payload)
        except Exception:  # ValidationError, or worse: the strict path decides
            pass
    return _decode_strict(model, payload)


def _decode_strict(model: type[W], payload: bytes | str) -> W:
    """:func:`decode`'s strict path: the fast path's judge, and the answer for every
    payload the fast path does not take or refuses."""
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


def should_log(count: int) -> bool:
    """Log the first 20 rejections of a kind, then every 1000th (a flood must not fill
    the disk; every one is counted).

    Parameters
    ----------
    count
        The number of rejections of this kind so far, this one included.
    """
    return count <= 20 or count % 1000 == 0
