"""The runtime's payloads of the agent's own objects, and back: a
:class:`~mascot.agent.messages.Message` (with its typed body), a
:class:`~mascot.agent.StepResult` and an :class:`~mascot.agent.Observation`, to the JSON
objects :mod:`mascot.runtime.wire` validates, and from validated payloads to them again.

Encoding then decoding gives the object back: the world and the agents' processes
exchange exactly what the in-process world hands an agent and takes from it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import (
    BaseModel,
)

from ..agent import FormationStatus, Observation, StepResult, Velocity
from ..agent.events import Event
from ..agent.messages import (
    NO_BODY,
    Confirmation,
    Denial,
    FormationRequest,
    Message,
    MessageBody,
    ServiceRequest,
)
from .wire import (
    ConfirmBody,
    DenyBody,
    MessageWire,
    RequestBody,
    ResultWire,
    WireError,
)

__all__ = [
    "message_payload",
    "to_message",
    "result_payload",
    "to_step_result",
    "observation_dict",
    "observation_from_dict",
]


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


def _typed_body(b: BaseModel) -> MessageBody:
    if isinstance(b, RequestBody):
        if b.kind == "service":
            return ServiceRequest(b.task)
        assert b.offset is not None and b.rho0 is not None and b.rho_inf is not None
        assert b.rate is not None and b.gain is not None
        return FormationRequest(
            b.task, b.offset, b.rho0, b.rho_inf, b.rate, b.gain, tuple(b.goals), b.leader_margin
        )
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
