"""mascot.verify.delays and mascot.verify.rounds: a run's claimed message delay and
jitter, judged against its events; which round an entry or an event concerns."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import pytest

from mascot.verify.delays import plausible_delay, plausible_jitter, reply_gaps, transits
from mascot.verify.rounds import round_key, same_round


def ev(t: float, type_: str, agent: str, peer: str, **kw: Any) -> dict[str, Any]:
    return {"t": t, "type": type_, "agent": agent, "peer": peer, "request": "q", **kw}


@pytest.mark.parametrize(
    ("claimed", "gaps", "expected"),
    [
        (None, [0.01], 0.0),
        (0.02, [0.03, 0.05], 0.02),
        (0.02, [], 0.02),
        (0.05, [0.03], None),  # a reply sooner than the delay
        (True, [0.03], None),
        ("0.02", [0.03], None),
        (math.inf, [0.03], None),
        (-0.01, [0.03], None),
    ],
)
def test_plausible_delay(claimed, gaps, expected):
    assert plausible_delay(claimed, gaps, 1e-6) == expected


@pytest.mark.parametrize(
    ("claimed", "gaps", "expected"),
    [
        (None, [0.01], 0.0),
        (0.0, [0.01, 0.01], 0.0),
        (0.1, [0.01, 0.04], 0.1),
        (0.1, [0.01, 0.01], None),  # equal transit times: a fixed delay
        (0.1, [], None),
        (math.nan, [0.01, 0.04], None),
        (False, [0.01, 0.04], None),
    ],
)
def test_plausible_jitter(claimed, gaps, expected):
    assert plausible_jitter(claimed, gaps, 1e-6) == expected


def test_transits_pair_sends_with_receipts_and_skip_dropped_copies():
    events = [
        ev(1.0, "request_sent", "1", "2", round="q#1"),
        ev(1.01, "request_confirmed", "2", "1", round="q#1"),
        ev(1.03, "confirm_received", "1", "2", round="q#1"),
        ev(2.0, "release_sent", "1", "2", round="q#1"),
        ev(2.01, "message_dropped", "1", "2", msg_type="release"),
        ev(2.05, "release_received", "2", "1", round="q#1"),
        ev(3.0, "done_received", "1", "2", round="q#1"),  # no service_done sent: no pair
    ]
    run = SimpleNamespace(events=events)
    got = [(e["type"], t0) for e, t0 in transits(run)]
    assert got == [("confirm_received", 1.01)]
    assert reply_gaps(run) == [pytest.approx(0.01)]


def test_round_key_and_same_round():
    assert round_key({"round": "q#2", "request": "q"}) == "q#2"
    assert round_key({"request": "q"}) == "q"
    assert round_key({"name": "q", "round": None}) == "q"
    assert same_round({"name": "q", "round": "q#1"}, {"request": "q", "round": "q#1"})
    assert not same_round({"name": "q", "round": "q#1"}, {"request": "q", "round": "q#2"})
    assert same_round({"name": "q"}, {"request": "q", "round": "q#2"})
