"""The runtime's pieces without processes: key expressions, the wire format and its two
gates, the journal, the Zenoh transport's receiving side (with a fake bus)."""

from __future__ import annotations

import json

import pytest

from mascot.agent import Event, FormationStatus, Observation, StepResult, Velocity
from mascot.agent.messages import Confirmation, Denial, FormationRequest, Message, ServiceRequest
from mascot.control.formation import FormationLaw
from mascot.runtime.journal import Journal
from mascot.runtime.keys import KeyExprError, Keys, check_segment, parse_key
from mascot.runtime.payloads import (
    message_payload,
    observation_dict,
    observation_from_dict,
    result_payload,
    to_message,
    to_step_result,
)
from mascot.runtime.team import Team
from mascot.runtime.transport import ZenohTransport
from mascot.runtime.wire import (
    MAX_PAYLOAD,
    MessageWire,
    ResultWire,
    StatusWire,
    TickWire,
    WireError,
    decode,
    encode,
)

KEYS = Keys("t1")


def _request(sender="1", receiver="2", **kw) -> Message:
    base = dict(
        msg_id=f"{sender}:3",
        sender=sender,
        receiver=receiver,
        type="request",
        key="S12#1",
        t=1.5,
        body=ServiceRequest("F R6"),
    )
    base.update(kw)
    return Message(**base)


def _formation_request() -> Message:
    body = FormationRequest("F R3", (0.3, 0.0), 7.0, 0.0001, 10.0, 2.0)
    return Message("4:1", "4", "3", "request", "F43#1", 0.74, "", body)


@pytest.fixture(scope="module")
def team(case_study):
    return Team(case_study)


# ----------------------------------------------------------------------------- keys


def test_keys_and_parse():
    assert KEYS.tick("3") == "mascot/t1/agent/3/tick"
    assert KEYS.inbox("1", "2") == "mascot/t1/agent/1/inbox/2"
    info = parse_key("t1", "mascot/t1/agent/1/inbox/2")
    assert (info.scope, info.agent, info.channel, info.sender) == ("agent", "1", "inbox", "2")
    assert parse_key("t1", "mascot/t1/world/status").channel == "status"
    assert parse_key("t1", KEYS.out("4")).agent == "4"


@pytest.mark.parametrize(
    "key",
    [
        "mascot/other/agent/1/inbox/2",  # another team
        "ros/t1/agent/1/tick",  # another root
        "mascot/t1/agent/1/bogus",
        "mascot/t1/agent/1/inbox",
        "mascot/t1/agent/1/inbox/2/3",
        "mascot/t1/world/tick",
        "mascot/t1",
    ],
)
def test_keys_outside_the_namespace_are_rejected(key):
    with pytest.raises(KeyExprError):
        parse_key("t1", key)


def test_parsed_keys_are_kept_and_refused_keys_refused_each_time(monkeypatch):
    from mascot.runtime import keys as keys_module

    monkeypatch.setattr(keys_module, "_PARSED", {})
    monkeypatch.setattr(keys_module, "_PARSED_MAX", 3)
    first = KEYS.parse(KEYS.tick("1"))
    assert KEYS.parse(KEYS.tick("1")) is first == parse_key("t1", KEYS.tick("1"))
    for _ in range(2):
        with pytest.raises(KeyExprError, match="outside the team namespace"):
            KEYS.parse("mascot/t2/agent/1/tick")
    assert Keys("t2").parse("mascot/t2/agent/1/tick").agent == "1"  # per team
    for a in "234":
        KEYS.parse(KEYS.tick(a))
    assert len(keys_module._PARSED) <= 3


@pytest.mark.parametrize("bad", ["", "a/b", "*", "a*", "$x", "a b", "..", "x" * 65, "#"])
def test_segments(bad):
    with pytest.raises(KeyExprError):
        check_segment("agent id", bad)
    with pytest.raises(KeyExprError):
        Keys(bad)


# ----------------------------------------------------------------------------- codec


def test_message_round_trip(team):
    for msg in (
        _request(),
        _formation_request(),
        Message("2:9", "2", "1", "deny", "S12#1", 2.0, "1:3", Denial("busy")),
    ):
        w = decode(MessageWire, encode(message_payload(msg, seq=5)))
        assert w.seq == 5
        assert to_message(w) == msg
        team.check_message(w, sender=msg.sender, receiver=msg.receiver)


@pytest.mark.parametrize(
    "payload, fragment",
    [
        (b"{not json", "not valid JSON"),
        (b"\xff\xfe\x00", "not valid JSON"),
        (b"[1, 2]", "expected a JSON object"),
        (b'{"msg_id": "1:1", "t": NaN}', "not valid JSON"),
        (b" " * (MAX_PAYLOAD + 1), "exceeds"),
    ],
)
def test_malformed_payloads(payload, fragment):
    with pytest.raises(WireError, match=fragment):
        decode(MessageWire, payload)


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"type": "shout"}, "type"),
        ({"t": -1.0}, "t"),
        ({"body": {"kind": "service"}}, "task"),
        ({"body": {"kind": "formation", "task": "F R3"}}, "formation request needs"),
        ({"body": {"kind": "service", "task": "F R6", "evil": 1}}, "evil"),
        ({"extra": 1}, "extra"),
        ({"sender": "a/b"}, "sender"),
        ({"key": "S12"}, "key"),
        ({"type": "confirm", "body": {}}, "ref"),
    ],
)
def test_schema_errors(change, fragment):
    d = message_payload(_request())
    d.update(change)
    with pytest.raises(WireError, match=fragment):
        decode(MessageWire, json.dumps(d))


@pytest.mark.parametrize(
    "msg, sender, receiver, fragment",
    [
        (_request(), "3", "2", "does not match the key"),  # spoofed sender
        (_request(), "1", "4", "receiver"),  # not for this inbox
        (_request(sender="9", msg_id="9:1"), "9", "2", "not an agent of the team"),
        (
            _request(receiver="3", key="S13#1", body=ServiceRequest("F(R2 & F R5)")),
            "1",
            "3",
            None,
        ),
        (_request(sender="1", receiver="4", key="S12#1"), "1", "4", "not neighbours"),
        (_request(key="EVIL#1"), "1", "2", "no request"),
        (_request(body=ServiceRequest("G !R6")), "1", "2", "does not match request"),
        (_request(msg_id="2:3"), "1", "2", "id is not one of sender"),
        (_request(sender="2", receiver="1", msg_id="2:1"), "2", "1", "does not match request"),
    ],
)
def test_team_rules(team, msg, sender, receiver, fragment):
    w = decode(MessageWire, encode(message_payload(msg)))
    if fragment is None:
        team.check_message(w, sender=sender, receiver=receiver)
        return
    with pytest.raises(WireError, match=fragment):
        team.check_message(w, sender=sender, receiver=receiver)


def _follow_result() -> StepResult:
    law = FormationLaw("4", "3", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, t0=0.75)
    ev = Event(0.8, "plan_changed", "3", {"plan": {"prefix": ["R3"], "suffix": ("R5",)}})
    reply = Message("3:2", "3", "4", "confirm", "F43#1", 0.75, "4:1", Confirmation(("R0",)))
    return StepResult(
        Velocity((6.5, -0.5)), (reply,), (ev,), "form", None, None, FormationStatus(law, "F43")
    )


def test_result_round_trip_keeps_the_formation_law(team):
    res = _follow_result()
    w = decode(
        ResultWire,
        encode(
            result_payload(75, "3", 0.75, res, plan={"prefix": ["R3"], "suffix": ["R5"]}, replans=2)
        ),
    )
    team.check_result(w, agent="3")
    back = to_step_result(w)
    assert back.control == res.control and back.formation == res.formation
    assert back.formation is not None and isinstance(back.formation.law, FormationLaw)
    assert back.outbox == res.outbox and back.mode == "form" and back.goal is None
    assert back.events[0].to_dict() == {
        **res.events[0].to_dict(),
        "plan": {"prefix": ["R3"], "suffix": ["R5"]},
    }
    assert w.plan.prefix == ["R3"] and w.replans == 2
    nav = StepResult(Velocity((0.5, -0.25)), (), (), "nav", "R2")
    back = to_step_result(decode(ResultWire, encode(result_payload(3, "1", 0.03, nav))))
    assert back == nav


@pytest.mark.parametrize(
    "mutate, agent, fragment",
    [
        (lambda d: d, "2", "arrived on the key of"),  # spoofed result
        (lambda d: d["outbox"][0].update(sender="1", msg_id="1:2"), "3", "does not match the key"),
        (lambda d: d["events"][0].update(agent="1"), "3", "event of agent"),
        (lambda d: d["formation"]["law"].update(leader="2"), "3", "cannot follow"),
        (lambda d: d["formation"]["law"].update(follower="1"), "3", "not 4->3"),
        (
            lambda d: d.update(mode="nav", control={"kind": "velocity", "u": [30.0, 0.0]}),
            "3",
            "exceeds the cap",
        ),
        (lambda d: d.update(goal="R99"), "3", "unknown goal"),
    ],
)
def test_result_rules(team, mutate, agent, fragment):
    d = result_payload(75, "3", 0.75, _follow_result())
    mutate(d)
    w = decode(ResultWire, encode(d))
    with pytest.raises(WireError, match=fragment):
        team.check_result(w, agent=agent)


def test_invalid_formation_law_is_a_wire_error():
    d = result_payload(75, "3", 0.75, _follow_result())
    d["formation"]["law"]["rho_inf"] = 9.0  # > rho0
    with pytest.raises(WireError, match="FormationLaw"):
        to_step_result(decode(ResultWire, encode(d)))
    d["formation"]["law"] = {"leader": "4"}
    with pytest.raises(WireError, match="FormationLaw"):
        to_step_result(decode(ResultWire, encode(d)))


def test_tick_and_status(team):
    tick = decode(
        TickWire,
        encode(
            {
                "run": "r",
                "k": 3,
                "t": 0.03,
                "position": [1.0, 2.0],
                "neighbors": {"2": [1.5, 2.0]},
                "inbox": [4, 5],
                "acked": 2,
            }
        ),
    )
    team.check_tick(tick, agent="1")
    bad = decode(
        TickWire,
        encode({"run": "r", "k": 3, "t": 0.03, "position": [1.0, 2.0], "neighbors": {"4": [0, 0]}}),
    )
    with pytest.raises(WireError, match="not its neighbours"):
        team.check_tick(bad, agent="1")
    with pytest.raises(WireError):
        decode(StatusWire, b'{"run": "r", "state": "exploded"}')


def test_observation_round_trip():
    obs = Observation(1.25, (0.1, 0.2), {"2": (0.5, 0.25)}, (_request(), _formation_request()))
    assert observation_from_dict(json.loads(json.dumps(observation_dict(obs)))) == obs


# --------------------------------------------------------------------------- journal


def test_journal_replays_its_run_only(tmp_path):
    j = Journal(tmp_path / "j" / "a.jsonl", "1")
    assert list(j.replay("run1")) == []
    j.open("run1", keep=False)
    obs = [Observation(0.01 * k, (k, 0.0), {}, (_request(),) if k == 1 else ()) for k in range(3)]
    for k, o in enumerate(obs):
        j.append(k, o)
    j.close()
    assert list(j.replay("run1")) == list(enumerate(obs))
    assert list(j.replay("run2")) == []
    assert list(Journal(j.path, "2").replay("run1")) == []
    # a torn last line (the process died while writing) ends the replay and is cut off
    with open(j.path, "a") as fh:
        fh.write('{"k": 3, "obs": {"t"')
    assert len(list(j.replay("run1"))) == 3
    j.open("run1", keep=True)
    j.append(3, obs[0])
    j.close()
    assert [k for k, _ in j.replay("run1")] == [0, 1, 2, 3]


# ------------------------------------------------------------------------- transport


class _FakeBus:
    def __init__(self):
        self.sent: list[tuple[str, bytes]] = []

    def put(self, key, payload):
        self.sent.append((key, payload))


def test_zenoh_transport_send_accept_take(team):
    bus = _FakeBus()
    world = ZenohTransport(bus, KEYS, team)
    a, b = _request(), _request(msg_id="1:4", t=1.6)
    assert world.send(a, 0.5, seq=7) and world.send(b, 0.5, seq=8)
    assert [k for k, _ in bus.sent] == ["mascot/t1/agent/2/inbox/1"] * 2
    agent = ZenohTransport(_FakeBus(), KEYS, team)
    for key, payload in bus.sent:
        agent.accept(key, payload, receiver="2")
    assert agent.has("2", [7, 8]) and not agent.has("2", [9])
    msgs, missing = agent.take("2", [8, 7, 9])
    assert msgs == (b, a) and missing == [9]
    assert agent.receive("2") == ()
    # spoofed, foreign and malformed samples are refused and nothing is kept
    for key, payload in [
        ("mascot/t1/agent/2/inbox/3", bus.sent[0][1]),
        ("mascot/t1/agent/1/inbox/1", bus.sent[0][1]),
        ("mascot/other/agent/2/inbox/1", bus.sent[0][1]),
        ("mascot/t1/agent/2/inbox/1", b'{"msg_id": 1}'),
    ]:
        with pytest.raises((WireError, KeyExprError)):
            agent.accept(key, payload, receiver="2")
    assert agent.receive("2") == ()
    radius = ZenohTransport(_FakeBus(), KEYS, team, radius=1.0)
    assert not radius.send(a, 1.5)


# ------------------------------------------------------------------------------ docs


def test_zenoh_configuration_examples_of_the_docs_load(tmp_path):
    """The JSON5 examples of docs/runtime.md are valid configurations of the installed
    Zenoh (unknown keys and values are errors there)."""
    import re
    from pathlib import Path

    from mascot.runtime.bus import BusConfig

    text = (Path(__file__).resolve().parents[1] / "docs" / "runtime.md").read_text()
    blocks = re.findall(r"```json5\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    for i, block in enumerate(blocks):
        path = tmp_path / f"example{i}.json5"
        path.write_text(block)
        BusConfig(connect=("tls/localhost:7447",), config_file=path).zenoh_config()


def test_replaying_the_journal_rebuilds_the_agent(tmp_path, case_study):
    """What a restarted process relies on: a fresh agent stepped through the journaled
    observations is the agent that wrote them (same outputs from then on)."""
    from mascot.agent import agents_from_scenario
    from mascot.sim.world import World

    world = World(case_study)
    journal = Journal(tmp_path / "agent-3.jsonl", "3")
    journal.open("run", keep=False)
    for k in range(120):  # past the confirmation of F43 (0.75 s): agent 3 follows 4
        results = {}
        for a in world.agents:
            obs = world.observe(a.id)
            if a.id == "3":
                journal.append(k, obs)
            results[a.id] = a.step(obs)
        world.advance(results)
    journal.close()
    original = next(a for a in world.agents if a.id == "3")
    assert original.mode == "form"
    twin = next(a for a in agents_from_scenario(case_study) if a.id == "3")
    for _, obs in journal.replay("run"):
        twin.step(obs)
    for _ in range(300):
        results = {}
        for a in world.agents:
            obs = world.observe(a.id)
            results[a.id] = a.step(obs)
            if a.id == "3":
                assert twin.step(obs) == results["3"]
        world.advance(results)
    assert twin.protocol.rounds.keys() == original.protocol.rounds.keys()
    assert twin.planner.cursor.remaining() == original.planner.cursor.remaining()
