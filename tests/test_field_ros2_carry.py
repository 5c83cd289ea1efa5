"""The ros2 port's latency compensation (``carry_forward``): a pose sample is carried to the
period's time with every command sent since it, each held from when it was sent, judged
against the displacement integrated on a fine grid of the Twist a robot base would hold
(the reported one until the first command after the sample, then the newest command sent).
With odometry at half the control rate two commands follow a sample; a prediction that
carried only the newest one moved the robot over the first one's hold at the reported
Twist, and the logged positions stepped faster than the robot's cap."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.field.ros2.port import carry_forward


@dataclass(frozen=True)
class P:
    x: float
    y: float
    twist: tuple[float, float, float] = (0.0, 0.0, 0.0)


def holonomic(p: P, h: float, twist: tuple[float, float, float]) -> P:
    return replace(p, x=p.x + h * twist[0], y=p.y + h * twist[1])


def test_two_commands_after_a_sample_are_each_held_from_when_they_were_sent():
    # odometry at 50 Hz, agent at 100 Hz: the sample at 0 s, commands at 5 and 15 ms
    s = P(0.0, 0.0, twist=(0.2, 0.0, 0.0))
    sent = [(-0.005, (0.2, 0.0, 0.0)), (0.005, (1.0, 0.0, 0.0)), (0.015, (0.0, 1.0, 0.0))]
    p = carry_forward(s, 0.0, 0.02, sent, holonomic)
    # 5 ms at the reported 0.2, 10 ms at (1, 0), 5 ms at (0, 1)
    assert p.x == pytest.approx(0.005 * 0.2 + 0.010 * 1.0)
    assert p.y == pytest.approx(0.005 * 1.0)
    # only the newest command, from 15 ms: 15 ms at 0.2, 5 ms at (0, 1)
    assert p.x != pytest.approx(0.015 * 0.2)


def test_with_no_command_after_the_sample_the_newest_is_held_from_it():
    s = P(1.0, 2.0, twist=(0.0, 0.0, 0.0))
    sent = [(-0.02, (0.5, 0.0, 0.0)), (-0.01, (0.0, -0.5, 0.0))]
    p = carry_forward(s, 0.0, 0.01, sent, holonomic)
    assert (p.x, p.y) == pytest.approx((1.0, 2.0 - 0.005))


def test_with_no_command_ever_sent_the_sample_stays():
    s = P(1.0, 2.0, twist=(3.0, 0.0, 0.0))
    assert carry_forward(s, 0.0, 0.05, [], holonomic) == s


def test_a_command_stamped_after_now_is_held_from_now_for_nothing():
    s = P(0.0, 0.0, twist=(1.0, 0.0, 0.0))
    p = carry_forward(s, 0.0, 0.01, [(0.02, (0.0, 9.0, 0.0))], holonomic)
    assert (p.x, p.y) == pytest.approx((0.01, 0.0))


def _held(t: float, ts: float, reported, sent) -> tuple[float, float]:
    """The Twist a base holds at ``t`` (the judge's rule, stated on its own)."""
    since = [tw for tc, tw in sent if ts < tc <= t]
    if since:
        return since[-1][:2]
    if any(tc > ts for tc, _ in sent):
        return reported[:2]
    return sent[-1][1][:2] if sent else (0.0, 0.0)


@settings(max_examples=60, deadline=None)
@given(
    reported=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.just(0.0)),
    times=st.lists(st.floats(-0.05, 0.05), max_size=5),
    twists=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.just(0.0)), min_size=5),
    now=st.floats(0.001, 0.05),
)
def test_the_carry_is_the_integral_of_the_held_twist(reported, times, twists, now):
    sent = list(zip(sorted(times), twists, strict=False))
    s = P(0.0, 0.0, twist=reported)
    p = carry_forward(s, 0.0, now, sent, holonomic)
    # midpoint rule on a fine grid; the held Twist is piecewise constant, so the error is
    # at most one cell per breakpoint
    n = 4000
    h = now / n
    mids = (np.arange(n) + 0.5) * h
    v = np.array([_held(t, 0.0, reported, sent) for t in mids])
    want = v.sum(axis=0) * h
    tol = (len(sent) + 1) * h * 2.0
    assert p.x == pytest.approx(want[0], abs=tol)
    assert p.y == pytest.approx(want[1], abs=tol)
