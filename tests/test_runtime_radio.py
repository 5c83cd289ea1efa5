"""The runtime world's radio (range, seeded drops, delay, agents down), alone and in the
in-process world: the protocol survives message loss, in process, before any Zenoh."""

from __future__ import annotations

from collections import Counter

import pytest

from mascot.messages import Message, ServiceRequest
from mascot.runtime.radio import DROP_DOWN, DROP_FAULT, RadioTransport
from mascot.sim.run import request_timeline
from mascot.sim.world import World


class _Clock:
    def __init__(self):
        self.k = 0

    def __call__(self):
        return self.k * 0.01


def _msg(i: int, to: str = "2") -> Message:
    return Message(f"1:{i}", "1", to, "request", "S12#1", 0.0, "", ServiceRequest("F R6"))


def test_range_delay_and_order():
    clock = _Clock()
    radio = RadioTransport(1.0, clock, 0.01, delay=0.025)
    assert not radio.send(_msg(0), 1.01)  # out of range: the world records it
    assert radio.send(_msg(1), 0.5) and radio.send(_msg(2), 0.5)
    for k in (1, 2, 3):
        clock.k = k
        assert radio.receive("2") == ()  # 0.025 s = 3 periods late
    clock.k = 4
    assert [m.msg_id for m in radio.receive("2")] == ["1:1", "1:2"]
    assert radio.receive("2") == () and radio.take_dropped() == []


def test_no_delay_is_the_next_period_like_the_loopback():
    clock = _Clock()
    radio = RadioTransport(1.0, clock, 0.01)
    radio.send(_msg(1), 0.1)
    assert radio.receive("2") == ()
    clock.k = 1
    assert len(radio.receive("2")) == 1


def test_drops_are_seeded():
    def drops(seed):
        clock = _Clock()
        radio = RadioTransport(1.0, clock, 0.01, drop_rate=0.3, seed=seed)
        for i in range(200):
            radio.send(_msg(i), 0.1)
        clock.k = 1
        got = {m.msg_id for m in radio.receive("2")}
        dropped = radio.take_dropped()
        assert all(e["reason"] == DROP_FAULT and e["type"] == "message_dropped" for e in dropped)
        assert len(got) + len(dropped) == 200
        return got

    a, b = drops(1), drops(1)
    assert a == b and 100 < len(a) < 180 and drops(2) != a


def test_agents_down():
    clock = _Clock()
    radio = RadioTransport(1.0, clock, 0.01)
    radio.send(_msg(1), 0.1)  # in flight when 2 goes down
    radio.down.add("2")
    radio.send(_msg(2), 0.1)
    clock.k = 1
    assert radio.receive("2") == ()
    dropped = radio.take_dropped()
    assert [e["msg_id"] for e in dropped] == ["1:2", "1:1"] and {e["reason"] for e in dropped} == {
        DROP_DOWN
    }


@pytest.mark.parametrize("kw", [{"drop_rate": 1.0}, {"drop_rate": -0.1}, {"delay": -1.0}])
def test_bad_parameters(kw):
    with pytest.raises(ValueError):
        RadioTransport(1.0, _Clock(), 0.01, **kw)


def _faulty_run(case_study, drop_rate, delay, seed):
    w = World(case_study)
    w.transport = RadioTransport(case_study.comm_radius, lambda: w.t, w.dt, drop_rate, delay, seed)
    for _ in range(int(round(case_study.horizon / w.dt)) + 1):
        w.step()
        w.events.extend(w.transport.take_dropped())
    return w


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_case_study_survives_twenty_percent_loss_in_process(case_study, seed):
    w = _faulty_run(case_study, 0.2, 0.02, seed)
    faults = [e for e in w.events if e["type"] == "message_dropped" and e["reason"] == DROP_FAULT]
    assert faults, "the fault model dropped nothing"
    timeline = request_timeline(case_study, w.events)
    assert {r["name"] for r in timeline} == {r.name for r in case_study.requests}
    for r in timeline:
        assert r["confirmed_at"] is not None and r["finished_at"] is not None, r
    confirmed = Counter(e["round"] for e in w.events if e["type"] == "request_confirmed")
    assert max(confirmed.values()) == 1  # no request confirmed twice
    finished = Counter(
        e["round"] for e in w.events if e["type"] in ("service_done", "formation_done")
    )
    assert set(finished) == set(confirmed) and max(finished.values()) == 1
