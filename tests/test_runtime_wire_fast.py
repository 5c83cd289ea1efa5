"""The wire's fast path against its judge.

:func:`mascot.runtime.wire.decode` lets pydantic parse and validate a *plain* payload in
one pass; its strict path (``wire._decode_strict``: mascot's strict JSON parse, then
pydantic on the value) is the path every other payload takes and the judge here: for the
case study's own payloads (the lockstep runtime's and the field runtime's), and for
hypothesis' mutations of them (values replaced by any
JSON value, keys dropped or added, numbers rewritten as overflowing, long, non-finite or
other-typed literals, text escaped or not, duplicated keys), both paths must give the same
answer: the same model, value for value and type for type, or the same error message.
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot.field.wire import FieldMessageWire, LogWire, PoseWire
from mascot.runtime import wire
from mascot.runtime.payloads import message_payload, result_payload
from mascot.runtime.wire import (
    MessageWire,
    ResultWire,
    StateWire,
    StatusWire,
    TickWire,
    WireError,
    decode,
    encode,
)
from mascot.sim.world import World


@pytest.fixture(scope="module")
def real(case_study) -> dict[type, list[dict[str, Any]]]:
    """Payloads of the case study's 20 s as the runtime makes them: every tick and result
    with something in it (messages, events, a plan, a formation) and every 50th other, and
    every message, state and status shape."""
    world = World(case_study)
    out: dict[type, list[dict[str, Any]]] = {TickWire: [], ResultWire: [], MessageWire: []}
    for _ in range(int(round(case_study.horizon / world.dt))):
        results = {}
        for agent in world.agents:
            obs = world.observe(agent.id)
            res = agent.step(obs)
            results[agent.id] = res
            busy = bool(obs.inbox or res.outbox or res.events or res.plan or res.formation)
            if busy or world.k % 50 == 0:
                out[TickWire].append(
                    {
                        "run": "3c8732652a82",
                        "k": world.k,
                        "t": obs.t,
                        "position": list(obs.position),
                        "neighbors": {b: list(q) for b, q in obs.neighbors.items()},
                        "inbox": list(range(1, 1 + len(obs.inbox))),
                        "acked": world.k - 1,
                        "ticked": world.k - 1,
                        "instance": f"{agent.id}bdc9f47ba-ad44f781fc5a7696c202bd2de8d65a66",
                    }
                )
                plan = res.plan.remaining() if res.plan is not None else None
                out[ResultWire].append(
                    result_payload(world.k, agent.id, obs.t, res, plan=plan, replans=0)
                )
            out[MessageWire] += [message_payload(m, seq=world.k) for m in res.outbox]
        world.advance(results)
    out[StateWire] = [
        {"agent": "3", "k": 7, "t": 0.07, "position": [1.5, -2.25], "mode": "form", "goal": "R2"}
    ]
    out[StatusWire] = [
        {
            "run": "3c8732652a82",
            "state": "running",
            "k": 10,
            "t": 0.1,
            "alive": ["1", "2"],
            "admitted": {"1": "abc", "2": "def"},
        }
    ]
    # the field runtime's payloads (docs/runtime.md): poses, messages with the sender's
    # body, and journal lines, whose head and line are JSON of any shape
    ticks = out[TickWire]
    out[PoseWire] = [
        {
            "agent": "2",
            "k": t["k"],
            "t": t["t"] + 0.0031,
            "point": t["position"],
            "body": t["position"],
            "theta": -2.356194490192345,
            "u": [0.25, -0.125],
        }
        for t in ticks[:: max(1, len(ticks) // 20)]
    ]
    out[FieldMessageWire] = [
        {"message": m, "sender_body": [0.5, -1.75]} for m in out[MessageWire][:20]
    ]
    head = {"agent": "3", "run": "3c8732652a82", "dt": 0.01, "t0": 1766674800.125}
    out[LogWire] = [{"head": head}] + [
        {"head": head, "line": {"k": t["k"], "t": t["t"], "obs": t, "result": r}}
        for t, r in zip(ticks[:20], out[ResultWire][:20], strict=True)
    ]
    assert all(out.values()) and any(r["outbox"] for r in out[ResultWire])
    return out


def _answer(fn, model: type, payload: bytes) -> tuple[str, ...]:
    """What ``fn`` (a decoder) makes of ``payload``: the error, or the model in full (its
    repr shows every value with its type, and a message's validated body)."""
    try:
        m = fn(model, payload)
    except WireError as err:
        return ("error", str(err))
    bodies = [m] if isinstance(m, MessageWire) else getattr(m, "outbox", [])
    return ("ok", repr(m), repr([b.body_model for b in bodies]))


def _same(model: type, payload: bytes) -> tuple[str, ...]:
    fast, strict = _answer(decode, model, payload), _answer(wire._decode_strict, model, payload)
    assert fast == strict, payload
    return fast


def test_every_payload_of_the_case_study_takes_the_fast_path(real, monkeypatch):
    """The runtime's own payloads are plain: none of them reaches the strict parser (which
    is made to fail here), and each decodes to what the strict path makes of it."""
    answers = {}
    for model, items in real.items():
        answers[model] = [_same(model, encode(p)) for p in items]

    def no(*a, **k):
        raise AssertionError("the strict parser was called")

    monkeypatch.setattr(wire, "parse_json", no)
    for model, items in real.items():
        for p, before in zip(items, answers[model], strict=True):
            assert before[0] == "ok"
            assert _answer(decode, model, encode(p)) == before


@pytest.mark.parametrize(
    "text, plain",
    [
        (b'{"t":1e400}', False),
        (b'{"u":[1, -2.5E+123]}', False),
        (b'{"u":[1,\n 1e0400]}', False),
        (b'{"t":1.5e99}', True),
        (b'{"k":1234567890123456789}', False),
        (b'{"k":123456789012345678}', True),
        (b'{"k":-1234567890123456789}', False),
        (b'{"u":[0.0021264158924278864]}', True),  # a fraction's digits are no integer
        (b'{"u":[1234567890123456789.5]}', False),
        (b'{"t":NaN}', False),
        (b'{"t":-Infinity}', False),
        (b'{"s":"x\\u00e9"}', False),
        (b'{"s":"x\\n\\"y"}', True),
        (b'{"instance":"5e123abc-e999"}', True),  # hex in a string is not a number
    ],
)
def test_what_is_plain(text, plain):
    assert (wire._NOT_PLAIN.search(text) is None) is plain
    assert wire._plain(text) is plain


@settings(max_examples=300, deadline=None)
@given(
    st.binary(max_size=40) | st.text('0123456789eE+-.:,[ \\uNaIfity"', max_size=40).map(str.encode)
)
def test_the_quick_screen_is_the_rule(text):
    """The substring screen answers as the regular expression does, on any bytes."""
    assert wire._plain(text) is (wire._NOT_PLAIN.search(text) is None)


# ------------------------------------------------------------------ mutations

_LITERALS = [
    "1e400",
    "-1e400",
    "1e-400",
    "2e308",
    "1.7976931348623157e308",
    "1E+2",
    "0.5e99",
    "9" * 18,
    "9" * 19,
    "-" + "9" * 25,
    "1.0",
    "-0",
    "-0.0",
    "0.1e1",
    "1" + "0" * 400 + ".0",
    "NaN",
    "Infinity",
    "-Infinity",
    "true",
    "false",
    "null",
    '"1"',
    '"\\ud800"',
    '"\\u00e9"',
    '"\\u0000"',
    "[]",
    "{}",
    '{"kind":"velocity"}',
]

_NUMBER = re.compile(rb"(?<=[:\[,])-?[0-9]+(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?")

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**25), 10**25)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(st.characters(codec=None, exclude_categories=()), max_size=6),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)


def _paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, prefix + (i,))
    return out


def _text(obj: Any, ensure_ascii: bool, spaced: bool) -> bytes:
    sep = (", ", ": ") if spaced else (",", ":")
    return json.dumps(obj, ensure_ascii=ensure_ascii, separators=sep).encode(
        "utf-8", "surrogatepass"
    )


def _samples(real) -> list[tuple[type, dict[str, Any]]]:
    """One payload of each shape: a tick with neighbours, results in formation, with
    messages, with events and with a plan, each message type, a state, a status."""
    out = [(TickWire, next(p for p in real[TickWire] if p["neighbors"]))]
    for has in ("formation", "outbox", "events", "plan"):
        out.append((ResultWire, next(p for p in real[ResultWire] if p.get(has))))
    types = {m["type"]: m for m in real[MessageWire]}
    out += [(MessageWire, m) for _, m in sorted(types.items())]
    out += [(StateWire, real[StateWire][0]), (StatusWire, real[StatusWire][0])]
    return out + [(m, real[m][1]) for m in (PoseWire, FieldMessageWire, LogWire)]


def test_every_number_rewritten_gets_the_strict_answer(real):
    """Each number of each shape of payload, rewritten as each literal of the list (an
    overflow, a long integer, NaN, another type, ...): the fast path answers as the strict
    path does, and those the strict path refuses are refused."""
    refused = 0
    for model, obj in _samples(real):
        text = encode(obj)
        for m in _NUMBER.finditer(text):
            for lit in _LITERALS:
                answer = _same(model, text[: m.start()] + lit.encode() + text[m.end() :])
                refused += answer[0] == "error"
    assert refused > 100


@settings(
    max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_mutated_payloads_get_the_strict_paths_answer(real, data):
    model = data.draw(st.sampled_from(sorted(real, key=lambda m: m.__name__)))
    obj = copy.deepcopy(data.draw(st.sampled_from(real[model])))
    for _ in range(data.draw(st.integers(0, 3))):
        path = data.draw(st.sampled_from(_paths(obj)))
        op = data.draw(st.sampled_from(["set", "drop", "add"]))
        if not path:
            if op == "set":
                obj = data.draw(json_values)
            continue
        parent = obj
        for p in path[:-1]:
            parent = parent[p]
        if op == "set":
            parent[path[-1]] = data.draw(json_values)
        elif op == "drop":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[data.draw(st.text(max_size=6))] = data.draw(json_values)
        else:
            parent.append(data.draw(json_values))
    text = _text(obj, data.draw(st.booleans()), data.draw(st.booleans()))
    numbers = list(_NUMBER.finditer(text))
    if numbers and data.draw(st.booleans()):
        m = data.draw(st.sampled_from(numbers))
        text = text[: m.start()] + data.draw(st.sampled_from(_LITERALS)).encode() + text[m.end() :]
    if data.draw(st.booleans()) and text.startswith(b"{") and len(text) > 2:
        # a duplicated key: the first field again, with another value, at the end
        first = re.match(rb'\{("(?:[^"\\]|\\.)*"):', text)
        if first:
            other = _text(data.draw(json_values), True, False)
            text = text[:-1] + b"," + first.group(1) + b":" + other + b"}"
    _same(model, text)
