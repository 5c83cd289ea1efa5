"""The runtime world's radio (range, seeded drops, delay, agents down), alone and in the
in-process world: the protocol survives message loss, in process, before any Zenoh."""

from __future__ import annotations

import math
import random
from collections import Counter

import pytest

from mascot.agent.messages import Message, ServiceRequest
from mascot.run.summary import request_timeline
from mascot.runtime.radio import DROP_DOWN, DROP_FAULT, RadioTransport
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


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"drop_rate": 1.0}, "drop_rate"),
        ({"drop_rate": -0.1}, "drop_rate"),
        ({"delay": -1.0}, "delay"),
        ({"jitter": -0.01}, "jitter"),
        ({"jitter": math.nan}, "jitter"),
        ({"jitter": math.inf}, "jitter"),
    ],
)
def test_bad_parameters(kw, name):
    with pytest.raises(ValueError, match=f"`{name}` must be") as err:
        RadioTransport(1.0, _Clock(), 0.01, **kw)
    assert len(str(err.value).splitlines()) == 1


# ---------------------------------------------------------------------------- jitter


def _deliveries(radio, clock, sends, periods):
    """Run ``radio``: ``sends[k]`` is the list of (message, distance) sent in period ``k``;
    return ``msg_id -> (period sent, period received)`` and the order of receipt of each
    receiver."""
    sent_at, got, order = {}, {}, {}
    for k in range(periods):
        clock.k = k
        for to in sorted({m.receiver for ms in sends.values() for m, _ in ms}):
            for m in radio.receive(to):
                got[m.msg_id] = (sent_at[m.msg_id], k)
                order.setdefault((m.sender, m.receiver), []).append(m.msg_id)
        for m, d in sends.get(k, ()):
            sent_at[m.msg_id] = k
            radio.send(m, d)
    return got, order


def _from(sender: str, i: int, to: str = "2") -> Message:
    return Message(
        f"{sender}:{i}", sender, to, "request", f"S{sender}#1", 0.0, "", ServiceRequest("F R6")
    )


def _jittery(seed, jitter=0.05, delay=0.0, drop_rate=0.0):
    """One message from each of 300 senders to agent 2, three per period: each link carries
    one message, so each lag is the radio's draw alone."""
    clock = _Clock()
    radio = RadioTransport(1.0, clock, 0.01, drop_rate, delay, seed, jitter=jitter)
    sends = {k: [(_from(str(100 + 3 * k + j), 0), 0.1) for j in range(3)] for k in range(100)}
    got, _ = _deliveries(radio, clock, sends, 120)
    return {i: r - s for i, (s, r) in got.items()}, radio.take_dropped()


def test_jitter_is_seeded_and_spreads_lags_over_several_periods():
    lags, dropped = _jittery(3)
    assert len(lags) == 300 and dropped == []
    assert lags == _jittery(3)[0] and lags != _jittery(4)[0]
    # U[0, 0.05] s rounded up to 10 ms periods, on top of the next period: 1 + {0..5}
    assert set(lags.values()) <= {1, 2, 3, 4, 5, 6}
    spread = Counter(lags.values())
    assert len(spread) >= 5 and max(spread.values()) < 150, spread  # not one lag


def test_jitter_adds_to_delay_and_keeps_seeded_drops():
    lags, dropped = _jittery(5, jitter=0.03, delay=0.02, drop_rate=0.2)
    assert set(lags.values()) <= {3, 4, 5, 6} and len(set(lags.values())) >= 3
    assert len(lags) + len(dropped) == 300 and 20 < len(dropped) < 100
    assert (lags, dropped) == _jittery(5, jitter=0.03, delay=0.02, drop_rate=0.2)


def test_jitter_keeps_the_order_of_a_link():
    """Agent 1 sends to 2 in every period, 3 to 2 every other period: with lags of up to
    eight periods a later message is often drawn a shorter lag; it waits for the one before
    it on its link, so each link delivers in send order, and never sooner than its draw."""
    clock = _Clock()
    radio = RadioTransport(1.0, clock, 0.01, jitter=0.08, seed=7)
    sends = {
        k: [(_from("1", k), 0.1)] + ([(_from("3", k), 0.1)] if k % 2 == 0 else [])
        for k in range(200)
    }
    got, order = _deliveries(radio, clock, sends, 220)
    assert len(got) == 300
    for link, ids in order.items():
        assert ids == [
            m.msg_id for ms in sends.values() for m, _ in ms if (m.sender, m.receiver) == link
        ]
        received = [got[i][1] for i in ids]
        assert received == sorted(received)
    lags = Counter(r - s for s, r in got.values())
    assert min(lags) >= 1 and max(lags) <= 9 and len(lags) >= 5, lags
    # the links are independent: some message of 3 overtakes an earlier one of 1
    assert any(got[f"3:{k}"][1] < got[f"1:{j}"][1] for k in range(0, 200, 2) for j in range(k))


def test_no_jitter_draws_nothing_and_delivers_as_before():
    """jitter = 0: the generator serves the drops alone, one draw per message in range
    (same drops as a radio without the option), and every message is ``delay`` late."""
    clock = _Clock()
    radio = RadioTransport(1.0, clock, 0.01, drop_rate=0.3, delay=0.025, seed=11, jitter=0.0)
    sends = {k: [(_from(str(100 + k), 0), 0.1)] for k in range(200)}
    got, _ = _deliveries(radio, clock, sends, 210)
    judge = random.Random(11)
    kept = {f"{100 + k}:0" for k in range(200) if not judge.random() < 0.3}
    assert set(got) == kept
    assert {r - s for s, r in got.values()} == {4}  # the next period + 3 periods of delay
    assert radio._rng.getstate() == judge.getstate()  # nothing drawn beyond the drops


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


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2, 5, 7])
def test_case_study_under_jitter_verifies_in_process(case_study, seed, tmp_path):
    """The case study in process with 0.02 s delay and up to 0.3 s jitter, judged by
    ``mascot verify`` from the files: the protocol, the records and Eq. (9) from the
    logged receipts hold under variable delay. The one finding allowed is a funnel breach
    the follower itself logs as caused by its safety filter (the workspace boundary in
    F31; the timing under jitter moves the formation there, docs/runtime.md)."""
    from mascot.sim.run import write_outputs
    from mascot.verify import verify_run

    w = World(case_study)
    w.transport = RadioTransport(case_study.comm_radius, lambda: w.t, w.dt, 0.0, 0.02, seed, 0.3)
    for _ in range(int(round(case_study.horizon / w.dt)) + 1):
        w.step()
        w.events.extend(w.transport.take_dropped())
    out = tmp_path / "run"
    runtime = {"clock": "lockstep", "delay": 0.02, "jitter": 0.3, "seed": seed}
    write_outputs(w.result(case_study.horizon, runtime=runtime), out, figures=False)
    transit = {
        round(e["t"] - c["t"], 6)
        for c in w.events
        if c["type"] == "request_confirmed"
        for e in w.events
        if e["type"] == "confirm_received" and e["round"] == c["round"]
    }
    assert len(transit) >= 3  # the delay does vary
    report = verify_run(out)
    pushed = [
        e["t"]
        for e in w.events
        if e["type"] == "funnel_restarted" and e["reason"].startswith("safety pushed")
    ]
    for v in report.violations:
        assert v.what == "formation error outside the funnel", str(v)
        assert any(abs(v.t - t) <= 0.1 for t in pushed), str(v)
