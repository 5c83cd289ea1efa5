"""The in-process world (sim/world.py): what it reads from the scenario, how it steps
anything with an ``id`` and a ``step``, delivery within the radius, and the one RunRecord."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from mascot.agent import Observation, PlanStatus, Stepper, StepResult, Velocity
from mascot.agent.messages import Message
from mascot.agent.transport import Transport
from mascot.scenario import parse_scenario
from mascot.sim.world import LoopbackTransport, World

from .conftest import two_agents

BASE = two_agents(starts=((0.0, 0.0), (0.5, 0.0)), horizon=1.0, controller={"k": 4.0, "dt": 0.01})


class Walker:
    """A stand-in agent: constant velocity; sends ``to_send`` in its first period."""

    def __init__(self, id: str, u: tuple[float, float], to_send: tuple[Message, ...] = ()):
        self.id = id
        self.u = u
        self.to_send = to_send
        self.seen: list[Observation] = []

    def step(self, obs: Observation) -> StepResult:
        self.seen.append(obs)
        out, self.to_send = self.to_send, ()
        return StepResult(Velocity(self.u), out, (), "nav", None, PlanStatus(("A",), ("A",), 0))


def scenario(**changes):
    data = copy.deepcopy(BASE)
    data.update(changes)
    return parse_scenario(data)


def test_anything_with_id_and_step_is_stepped():
    a, b = Walker("1", (1.0, 0.0)), Walker("2", (0.0, 0.0))
    stepper: Stepper = a  # structurally an agent
    assert stepper.id == "1"
    w = World(scenario(), [a, b])
    w.step()
    w.step()
    assert np.allclose(w.positions["1"], (0.02, 0.0)) and np.allclose(w.positions["2"], (0.5, 0.0))
    assert [o.t for o in a.seen] == [0.0, pytest.approx(0.01)]
    assert a.seen[0].neighbors == {"2": (0.5, 0.0)}


def test_starts_and_neighbours_come_from_the_scenario():
    w = World(scenario(), agents=())
    assert w.ids == ["1", "2"]
    assert w.positions["2"].tolist() == [0.5, 0.0]
    assert w.neighbors == {"1": ("2",), "2": ("1",)}


def test_messages_arrive_next_period_within_the_radius():
    msg = Message("1:1", "1", "2", "ack", "X#1", 0.0, "2:1")
    a, b = Walker("1", (0.0, 0.0), (msg,)), Walker("2", (0.0, 0.0))
    w = World(scenario(), [a, b])
    w.step()
    assert b.seen[0].inbox == ()
    w.step()
    assert b.seen[1].inbox == (msg,)
    assert not [e for e in w.events if e["type"] == "message_dropped"]


def test_a_message_out_of_range_is_dropped_and_recorded():
    msg = Message("1:1", "1", "2", "ack", "X#1", 0.0, "2:1")
    sc = scenario(comm_radius=0.4)
    w = World(sc, [Walker("1", (0.0, 0.0), (msg,)), Walker("2", (0.0, 0.0))])
    w.step()
    (ev,) = [e for e in w.events if e["type"] == "message_dropped"]
    assert ev == {
        "t": 0.0,
        "type": "message_dropped",
        "agent": "1",
        "peer": "2",
        "request": "X",
        "msg_type": "ack",
        "msg_id": "1:1",
        "distance": 0.5,
        "reason": "out of range",
    }


def test_the_run_record_carries_the_reported_plans():
    w = World(scenario(), [Walker("1", (0.0, 0.0)), Walker("2", (0.0, 0.0))])
    assert [a["final_plan"] for a in w.result(1.0).summary.agents] == [None, None]
    w.step()
    res = w.result(1.0)
    assert res.summary.agents[0]["final_plan"] == PlanStatus(("A",), ("A",), 0).remaining()
    assert res.summary.horizon == 1.0 and res.dt == pytest.approx(0.01)
    assert [len(tr) for tr in res.trajectories.values()] == [1, 1]


def test_loopback_is_a_transport():
    t: Transport = LoopbackTransport(1.0)
    msg = Message("1:1", "1", "2", "ack", "X#1", 0.0, "2:1")
    assert t.send(msg, 0.5) and not t.send(msg, 1.5)
    assert t.receive("2") == (msg,) and t.receive("2") == ()
