"""Typed message bodies (messages.py) and their JSON form on the wire."""

from __future__ import annotations

import pytest

from mascot.agent.messages import (
    NO_BODY,
    Denial,
    FormationRequest,
    Message,
    RoundKey,
    ServiceRequest,
    body_dict,
    request_body,
)
from mascot.scenario import parse_scenario

from .conftest import two_agents


def test_body_dicts_are_the_wire_format():
    assert body_dict(ServiceRequest("F A")) == {"kind": "service", "task": "F A"}
    f = FormationRequest("F B", (0.3, 0.0), 5.0, 0.01, 1.0, 2.0)
    assert body_dict(f) == {
        "kind": "formation",
        "task": "F B",
        "offset": [0.3, 0.0],
        "rho0": 5.0,
        "rho_inf": 0.01,
        "rate": 1.0,
        "gain": 2.0,
        "goals": [],
        "leader_margin": 0.0,
    }
    led = FormationRequest("F B", (0.3, 0.0), 5.0, 0.01, 1.0, 2.0, ("A", "B"), 0.05)
    assert body_dict(led)["goals"] == ["A", "B"] and body_dict(led)["leader_margin"] == 0.05
    assert body_dict(Denial("busy")) == {"reason": "busy"} and body_dict(NO_BODY) == {}


def test_a_plain_dict_is_not_a_body():
    msg = Message("1:1", "1", "2", "request", "S#1", 0.0, body={"kind": "service"})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="not a message body"):
        msg.to_dict()


def test_the_formation_request_takes_the_controller_gain_when_it_names_none():
    sc = parse_scenario(
        two_agents(
            requests=[
                {"name": "S12", "from": "1", "to": "2", "kind": "service", "task": "F A"},
                {
                    **{"name": "F12", "from": "1", "to": "2", "kind": "formation", "task": "F B"},
                    **{"offset": [0.3, 0.0], "rho0": 5.0, "rho_inf": 0.01, "rate": 1.0},
                },
            ]
        )
    )
    spec = next(r for r in sc.requests if r.kind == "formation")
    assert request_body(spec, 3.5) == FormationRequest("F B", (0.3, 0.0), 5.0, 0.01, 1.0, 3.5)
    svc = next(r for r in sc.requests if r.kind == "service")
    assert request_body(svc, 3.5) == ServiceRequest("F A")


def test_again_keeps_the_id_and_moves_the_time():
    m = Message("1:1", "1", "2", "done", "S#1", 0.0)
    assert m.again(0.5) == Message("1:1", "1", "2", "done", "S#1", 0.5)


@pytest.mark.parametrize("key", [RoundKey("F12", 1), RoundKey("S_a-b", 17), RoundKey("x", 0)])
def test_round_keys_round_trip_through_their_string(key):
    assert RoundKey.parse(str(key)) == key
    assert str(key) == f"{key.request}#{key.number}"


def test_a_round_key_is_the_string_messages_carry():
    msg = Message("1:1", "1", "2", "request", str(RoundKey("F12", 3)), 0.0)
    assert msg.key == "F12#3"
    assert msg.request == "F12"
    assert RoundKey.parse(msg.key).number == 3


@pytest.mark.parametrize(
    ("key", "reason"),
    [
        ("F12", "round key 'F12': no '#' (expected '<request>#<round>')"),
        ("#3", "round key '#3': no request name before '#'"),
        ("F12#", "round key 'F12#': round '' is not a decimal number"),
        ("F12#x", "round key 'F12#x': round 'x' is not a decimal number"),
        ("F12#-1", "round key 'F12#-1': round '-1' is not a decimal number"),
        ("F12#\u0663", "round key 'F12#\u0663': round '\u0663' is not a decimal number"),
    ],
)
def test_bad_round_keys_are_refused_with_the_reason(key, reason):
    with pytest.raises(ValueError) as err:
        RoundKey.parse(key)
    assert str(err.value) == reason
