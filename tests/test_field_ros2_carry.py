"""The ros2 port's latency compensation (``carry_forward``): a pose sample is carried to the
period's time with every command sent since it, each held from when it was sent (from the
sample's time, the newest one sent by then), judged against the displacement integrated
on a fine grid of the Twist a robot base would hold. With odometry at half the control
rate two commands follow a sample, and both count: carrying only the newest one would
hold the first one's interval at another Twist. The rule is the same at every
instant, so carrying a sample to one time and the result on to a later one is carrying
it to the later one: two poses read from one sample are the commanded motion apart,
which the port's pose corrections (and verify's speed bound) rest on."""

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


def test_before_any_command_the_sample_stays_and_one_after_now_is_not_held():
    s = P(0.0, 0.0, twist=(1.0, 0.0, 0.0))
    p = carry_forward(s, 0.0, 0.01, [(0.02, (0.0, 9.0, 0.0))], holonomic)
    assert (p.x, p.y) == (0.0, 0.0)


def _held(t: float, sent) -> tuple[float, float]:
    """The Twist a base holds at ``t`` (the judge's rule, stated on its own): the newest
    command sent by then; before any, none."""
    by_then = [tw for tc, tw in sent if tc <= t]
    return by_then[-1][:2] if by_then else (0.0, 0.0)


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
    v = np.array([_held(t, sent) for t in mids])
    want = v.sum(axis=0) * h
    tol = (len(sent) + 1) * h * 2.0
    assert p.x == pytest.approx(want[0], abs=tol)
    assert p.y == pytest.approx(want[1], abs=tol)


@settings(max_examples=100, deadline=None)
@given(
    times=st.lists(st.floats(-0.05, 0.05), max_size=6),
    twists=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.just(0.0)), min_size=6),
    t1=st.floats(0.0, 0.05),
    t2=st.floats(0.0, 0.05),
)
def test_carrying_on_from_a_pose_read_is_carrying_the_sample(times, twists, t1, t2):
    t1, t2 = sorted((t1, t2))
    sent = list(zip(sorted(times), twists, strict=False))
    s = P(0.1, -0.2, twist=(0.3, 0.3, 0.0))
    read = carry_forward(s, 0.0, t1, sent, holonomic)
    direct = carry_forward(s, 0.0, t2, sent, holonomic)
    on = carry_forward(read, t1, t2, sent, holonomic)
    assert (on.x, on.y) == pytest.approx((direct.x, direct.y), abs=1e-12)
