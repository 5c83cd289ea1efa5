"""The records of ``events.jsonl`` (docs/outputs.md), typed per event type.

An :class:`Event` is one record: the time ``t``, the event ``type``, the ``agent`` it
concerns and a payload whose keys depend on the type (:data:`EVENT_FIELDS`). A payload may
never name one of the :data:`RESERVED` keys, and may only carry its type's fields:
constructing an :class:`Event` that breaks this raises :class:`ValueError`, so no event can
overwrite the time, type or agent of its record. The wire (:mod:`mascot.runtime.wire`)
checks the value of each field with the same table.

Events are plain records inside the library; :meth:`Event.to_dict` gives the JSON object
written to the file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .messages import Message

__all__ = [
    "RESERVED",
    "EVENT_FIELDS",
    "Event",
    "make_event",
    "message_dropped",
]

RESERVED = frozenset({"t", "type", "agent"})
"""Keys of the record itself; no payload may carry them."""

_ROUND = ("peer", "request", "round", "kind")

EVENT_FIELDS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        # the planner (Section IV-D)
        "plan_initial": ("plan",),
        "plan_changed": ("plan",),
        "task_violated": ("reason",),
        # the event monitor (Section IV-B (a))
        "region_enter": ("region",),
        "region_leave": ("region",),
        # the protocol (Section IV-C, events (b)-(d))
        "request_sent": (*_ROUND, "distance"),
        "request_confirmed": (*_ROUND, "reason", "distance"),
        "request_denied": (*_ROUND, "reason", "distance"),
        "confirm_received": (*_ROUND, "distance"),
        "deny_received": (*_ROUND, "reason", "distance"),
        "done_received": (*_ROUND, "distance"),
        "release_received": (*_ROUND, "distance"),
        "service_done": _ROUND,
        "formation_done": _ROUND,
        "release_sent": (*_ROUND, "reason"),
        "formation_abandoned": ("peer", "request", "reason"),
        # the hybrid controller (Figure 2)
        "mode_changed": ("mode", "request", "peer"),
        # the world and its radio
        "message_dropped": ("peer", "request", "msg_type", "msg_id", "distance", "reason"),
        "safety_override": ("peer", "request", "reason"),
        "funnel_restarted": ("peer", "request", "rho0", "reason"),
        "leader_unsensed": ("peer", "request", "reason"),
        # the runtime
        "agent_lost": ("reason",),
        "agent_rejoined": ("reason",),
        "agent_error": ("reason",),
    }
)
"""The payload fields each event type may carry (in the order they are written)."""


@dataclass(frozen=True)
class Event:
    """A record for ``events.jsonl``.

    Attributes
    ----------
    t
        Simulated time (s).
    type
        One of :data:`EVENT_FIELDS`.
    agent
        The agent the event concerns.
    data
        The payload: only the type's fields, never a :data:`RESERVED` key.

    Raises
    ------
    ValueError
        An unknown type, a reserved key or a field the type does not have.
    """

    t: float
    type: str
    agent: str
    data: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        allowed = EVENT_FIELDS.get(self.type)
        if allowed is None:
            raise ValueError(f"unknown event type {self.type!r}")
        bad = RESERVED.intersection(self.data)
        if bad:
            raise ValueError(f"event {self.type}: payload may not carry {sorted(bad)[0]!r}")
        extra = [k for k in self.data if k not in allowed]
        if extra:
            raise ValueError(f"event {self.type}: no field {extra[0]!r}")

    def to_dict(self) -> dict[str, Any]:
        """The JSON object written to ``events.jsonl`` (``t``, ``type``, ``agent`` first)."""
        return {"t": round(self.t, 6), "type": self.type, "agent": self.agent, **self.data}


def make_event(t: float, type_: str, agent: str, /, **data: Any) -> Event:
    """An :class:`Event` whose payload is ``data`` without its ``None`` values.

    Parameters
    ----------
    t
        Simulated time (s).
    type_
        The event type.
    agent
        The agent concerned.
    **data
        Payload fields; ``None`` means "not recorded".
    """
    return Event(t, type_, agent, {k: v for k, v in data.items() if v is not None})


def message_dropped(t: float, msg: Message, distance: float, reason: str) -> Event:
    """The ``message_dropped`` record of ``msg`` (the one place it is built).

    Parameters
    ----------
    t
        When the message was dropped (s).
    msg
        The message.
    distance
        Sender-receiver distance (m); NaN when unknown (not recorded).
    reason
        ``out of range``, ``agent down`` or ``fault: dropped``.
    """
    return make_event(
        t,
        "message_dropped",
        msg.sender,
        peer=msg.receiver,
        request=msg.request,
        msg_type=msg.type,
        msg_id=msg.msg_id,
        distance=distance if math.isfinite(distance) else None,
        reason=reason,
    )
