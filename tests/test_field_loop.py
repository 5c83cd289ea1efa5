"""The field robot's period without clocks or sockets (mascot.field.loop, .schedule):
what it senses of its neighbours comes only from their broadcasts, within the age bound
and the radius; a message from beyond r is dropped and recorded; the schedule counts a
late period and never bunches the ones it passed over."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from mascot.agent import Observation, StepResult, Velocity
from mascot.agent.events import make_event
from mascot.agent.messages import Message, ServiceRequest
from mascot.field.loop import RobotLoop
from mascot.field.ports import Pose
from mascot.field.schedule import Schedule
from mascot.field.wire import FieldKeys, FieldMessageWire, PoseWire
from mascot.runtime.keys import KeyExprError
from mascot.runtime.wire import WireError, decode, encode
from mascot.scenario import load_scenario
from mascot.verify.field import STALE_BROADCAST

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"


@dataclass
class Recorder:
    """A Stepper that holds still and keeps what it observed."""

    id: str
    seen: list[Observation] = field(default_factory=list)

    def step(self, obs: Observation) -> StepResult:
        self.seen.append(obs)
        return StepResult(Velocity((0.0, 0.0)), (), (), "nav", None)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(CASE)


def pose(t: float, x: float, y: float) -> Pose:
    return Pose(t, (x, y), (x, y))


def bcast(agent: str, k: int, t: float, x: float, y: float) -> PoseWire:
    return PoseWire(agent=agent, k=k, t=t, point=(x, y), body=(x, y))


def test_a_silent_neighbour_leaves_the_set_after_the_age_bound(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)  # neighbours 2 and 3; max_age 3 dt = 0.03 s
    assert loop.max_age == pytest.approx(0.03)
    loop.hear_pose(bcast("2", 0, 0.0, 0.5, 0.5))
    for k in range(6):
        loop.period(k, k * 0.01, pose(k * 0.01, 0.3, 0.5))
    near = [set(o.neighbors) for o in rec.seen]
    assert near == [{"2"}, {"2"}, {"2"}, {"2"}, set(), set()]
    loop.hear_pose(bcast("2", 6, 0.06, 0.5, 0.5))  # it speaks again
    loop.period(6, 0.06, pose(0.06, 0.3, 0.5))
    assert set(rec.seen[-1].neighbors) == {"2"}


def test_only_neighbours_within_r_and_of_the_graph_are_sensed(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    loop.hear_pose(bcast("2", 0, 0.0, 2.0, 0.5))  # 1.7 m away: beyond r = 1
    loop.hear_pose(bcast("3", 0, 0.0, 0.3, 1.4))  # 0.9 m: within r
    loop.hear_pose(bcast("4", 0, 0.0, 0.3, 0.6))  # not a neighbour of 1 in the graph
    loop.period(0, 0.0, pose(0.0, 0.3, 0.5))
    assert rec.seen[0].neighbors == {"3": (0.3, 1.4)}


def test_an_older_broadcast_does_not_replace_a_newer_one(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    loop.hear_pose(bcast("2", 5, 0.05, 0.5, 0.5))
    loop.hear_pose(bcast("2", 4, 0.04, 0.9, 0.9))  # arrived late
    loop.period(5, 0.05, pose(0.05, 0.3, 0.5))
    assert rec.seen[0].neighbors == {"2": (0.5, 0.5)}


def test_a_neighbour_is_predicted_to_the_period_time_with_its_command(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    w = PoseWire(agent="2", k=0, t=0.0, point=(0.5, 0.5), body=(0.5, 0.5), u=(1.0, -0.5))
    loop.hear_pose(w)
    loop.period(2, 0.02, pose(0.02, 0.3, 0.5))
    assert rec.seen[0].neighbors["2"] == pytest.approx((0.52, 0.49))


def _request(t: float) -> Message:
    return Message("2:1", "2", "1", "request", "S12#1", t, "", ServiceRequest("F R6"))


def test_a_message_from_beyond_r_at_the_send_time_is_dropped_and_recorded(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    loop.period(0, 0.0, pose(0.0, 0.3, 0.5))
    loop.hear_message(_request(0.0), (1.5, 0.5))  # 1.2 m from 1's pose at t = 0
    out = loop.period(1, 0.01, pose(0.01, 0.3, 0.5))
    assert rec.seen[-1].inbox == ()
    assert [e.type for e in out.dropped] == ["message_dropped"]
    ev = out.dropped[0].to_dict()
    assert ev["agent"] == "2" and ev["peer"] == "1" and ev["reason"] == "out of range"
    assert out.entry["events"][0]["type"] == "message_dropped"
    assert loop.dropped_total == 1
    loop.hear_message(_request(0.01), (0.9, 0.5))  # 0.6 m: delivered
    loop.period(2, 0.02, pose(0.02, 0.3, 0.5))
    assert [m.msg_id for m in rec.seen[-1].inbox] == ["2:1"]


def test_a_message_of_the_receivers_own_period_waits_for_the_next(scenario):
    """A late receiver may hear what a sender sent in the same period before it runs that
    period; it takes it in the period after, as a receiver on time would."""
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    loop.period(0, 0.0, pose(0.0, 0.3, 0.5))
    loop.hear_message(_request(0.01), (0.9, 0.5))  # sent in period 1, heard before it
    loop.period(1, 0.01, pose(0.01, 0.3, 0.5))
    assert rec.seen[-1].inbox == ()
    loop.period(2, 0.02, pose(0.02, 0.3, 0.5))
    assert [m.msg_id for m in rec.seen[-1].inbox] == ["2:1"]


def test_the_range_is_judged_at_the_send_time_not_at_arrival(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    loop.period(0, 0.0, pose(0.0, 0.3, 0.5))  # at the send time, 1 was at (0.3, 0.5)
    loop.period(1, 0.01, pose(0.01, 2.0, 0.5))  # it has moved on since
    loop.hear_message(_request(0.0), (0.9, 0.5))
    out = loop.period(2, 0.02, pose(0.02, 2.0, 0.5))
    assert out.dropped == () and len(rec.seen[-1].inbox) == 1


def test_the_period_entry_journals_the_pose_and_what_was_observed(scenario):
    rec = Recorder("1")
    loop = RobotLoop(scenario, "1", rec)
    out = loop.period(0, 0.0, Pose(0.0004, (0.3, 0.5), (0.3, 0.5)))
    assert out.entry["k"] == 0 and out.entry["pose"]["t"] == 0.0004
    assert out.entry["obs"]["t"] == 0.0 and out.entry["mode"] == "nav"
    assert out.pose.agent == "1" and out.pose.t == 0.0004


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.now += s


def test_the_schedule_is_drift_free_and_counts_a_late_period():
    c = FakeClock()
    s = Schedule(0.01, 0.0, c, c.sleep)
    ks = []
    for i in range(5):
        ks.append(s.wait())
        c.now += 0.002 if i != 2 else 0.016  # period 2's work overruns into period 3
    ks.append(s.wait())
    assert ks == [0, 1, 2, 3, 4, 5]
    assert s.late == 1 and s.missed == 0  # period 3 started 8 ms late (> dt / 2)
    assert s.due(1000) == pytest.approx(10.0)  # k dt, not a sum of sleeps


def test_the_schedule_never_bunches_passed_periods():
    c = FakeClock()
    s = Schedule(0.01, 0.0, c, c.sleep)
    assert s.wait() == 0
    c.now = 0.032  # stalled for three periods
    assert s.wait() == 3  # goes on with the period due now, counts 1 and 2 as missed
    assert s.missed == 2 and s.late == 0
    assert s.wait() == 4 and c.now == pytest.approx(0.04)


def test_field_payloads_pass_the_schema_gate():
    w = bcast("2", 3, 0.03, 0.5, 0.5)
    assert decode(PoseWire, encode(w)) == w
    with pytest.raises(WireError):
        decode(PoseWire, b'{"agent": "2", "k": 0, "t": 0, "point": [0, 0], "body": [0, 0], "x": 1}')
    with pytest.raises(WireError):
        decode(FieldMessageWire, b'{"message": {}, "sender_body": [0, 0]}')


def test_field_keys_parse_only_their_shapes():
    keys = FieldKeys("t")
    assert keys.parse(keys.pose("2")) == ("2", "pose", None)
    assert keys.parse(keys.message("1", "2")) == ("1", "msg", "2")
    for bad in ("mascot/other/field/1/pose", "mascot/t/field/1/tick", "mascot/t/field/*/pose"):
        with pytest.raises(KeyExprError):
            keys.parse(bad)


@dataclass
class Denier:
    """A Stepper that denies a formation as out of range every period."""

    id: str

    def step(self, obs: Observation) -> StepResult:
        ev = make_event(
            obs.t, "request_denied", self.id, peer="3", request="F31", kind="formation",
            reason="leader not in range",
        )  # fmt: skip
        return StepResult(Velocity((0.0, 0.0)), (), (ev,), "nav", None)


def test_a_denial_for_want_of_a_fresh_broadcast_says_so(scenario):
    loop = RobotLoop(scenario, "1", Denier("1"))  # max_age 0.03 s
    reasons = []
    loop.hear_pose(bcast("3", 0, 0.0, 5.0, 5.0))  # heard in time, but beyond r
    reasons.append(loop.period(0, 0.0, pose(0.0, 0.3, 0.5)).entry["events"][0]["reason"])
    reasons.append(loop.period(5, 0.05, pose(0.05, 0.3, 0.5)).entry["events"][0]["reason"])
    assert reasons[0] == "leader not in range"
    assert reasons[1] == (
        f"leader not in range ({STALE_BROADCAST} 0.03 s of 3: the newest 0.050 s old)"
    )
    other = RobotLoop(scenario, "1", Denier("1"))  # nothing heard of 3 at all
    entry = other.period(0, 0.0, pose(0.0, 0.3, 0.5)).entry
    assert entry["events"][0]["reason"].endswith(": none heard)")
