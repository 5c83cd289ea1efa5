"""Event records (events.py) and their validation on the wire: a payload is typed per
event type and can never overwrite ``t``, ``type`` or ``agent``."""

from __future__ import annotations

import json

import pytest

from mascot.agent.events import EVENT_FIELDS, Event, make_event, message_dropped
from mascot.agent.messages import Message
from mascot.runtime.wire import EventWire, ResultWire, WireError, decode


@pytest.mark.parametrize("key", ["t", "type", "agent"])
def test_a_payload_may_not_carry_a_reserved_key(key):
    with pytest.raises(ValueError, match=f"may not carry '{key}'"):
        Event(1.0, "task_violated", "1", {key: "ghost"})


def test_unknown_types_and_fields_are_refused():
    with pytest.raises(ValueError, match="unknown event type"):
        Event(1.0, "made_up", "1")
    with pytest.raises(ValueError, match="no field 'evil'"):
        Event(1.0, "task_violated", "1", {"evil": 1})


def test_make_event_leaves_out_none_and_keeps_the_field_order():
    e = make_event(0.5, "request_confirmed", "2", peer="1", request="S", round="S#1", reason=None)
    assert list(e.to_dict()) == ["t", "type", "agent", "peer", "request", "round"]


def test_message_dropped_is_built_in_one_place():
    msg = Message("1:1", "1", "2", "ack", "X#1", 0.0, "2:1")
    assert "distance" not in message_dropped(1.0, msg, float("nan"), "agent down").data
    assert message_dropped(1.0, msg, 0.5, "out of range").data["distance"] == 0.5


def _event(**kw):
    base = {"t": 1.0, "type": "task_violated", "agent": "3", "data": {"reason": "x"}}
    base.update(kw)
    return json.dumps(base).encode()


@pytest.mark.parametrize(
    "data, fragment",
    [
        ({"t": "not-a-time"}, "may not carry 't'"),
        ({"agent": "ghost"}, "may not carry 'agent'"),
        ({"type": "region_enter"}, "may not carry 'type'"),
        ({"reason": "x", "evil": 1}, "evil"),
        ({"reason": 7}, "reason"),
    ],
)
def test_the_wire_rejects_a_doctored_payload(data, fragment):
    with pytest.raises(WireError, match=fragment):
        decode(EventWire, _event(data=data))


def test_the_wire_checks_field_values_per_type():
    bad = {"peer": "1", "request": "S", "round": "S#1", "kind": "service", "distance": -1}
    with pytest.raises(WireError, match="distance"):
        decode(EventWire, _event(type="request_sent", data=bad))
    with pytest.raises(WireError, match="unknown event type"):
        decode(EventWire, _event(type="made_up"))
    ok = decode(EventWire, _event(type="region_enter", data={"region": "R1"}))
    assert ok.data == {"region": "R1"}


def test_a_result_with_an_event_carrying_t_is_rejected_whole():
    """A result whose event's ``data`` carries a ``t`` (a field the event itself owns) is
    rejected whole when decoded, naming the event."""
    payload = {
        "k": 0,
        "agent": "3",
        "t": 0.0,
        "control": {"kind": "velocity", "u": [0.0, 0.0]},
        "events": [{"t": 0.0, "type": "task_violated", "agent": "3", "data": {"t": "x"}}],
        "mode": "nav",
    }
    with pytest.raises(WireError, match="events.0"):
        decode(ResultWire, json.dumps(payload).encode())


def test_every_event_type_has_a_wire_model():
    from mascot.runtime.wire import _EVENT_MODELS

    assert set(_EVENT_MODELS) == set(EVENT_FIELDS)
