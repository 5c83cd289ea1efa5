"""A release that reaches its follower late (docs/deviations.md #30).

In field mode a message is taken in the first period that starts after it arrives, so a
release may reach its follower a period or more after it was sent; the follower keeps to
``q_form`` until then. Here the simulator's radio holds every message back ``late``
periods, and the world (which holds no controller) judges the funnels from the true
control points: every formation of the case study and its unicycle team keeps
``mu/rho < 1`` and no funnel is restarted. A leader that did not keep (A2) until its
release is acknowledged would lose F43's funnel with one period of lateness (``mu/rho``
2.5 in the case study, 2.2 in the unicycle team): it turns to its next goal in the period
of the release.
"""

from __future__ import annotations

from collections import deque

import pytest

from mascot.agent.messages import Message
from mascot.scenario import load_scenario
from mascot.sim.world import LoopbackTransport, World

from .conftest import CASE_STUDY

UNICYCLE = CASE_STUDY.with_name("paper_case_study_unicycle.toml")


class LateRadio(LoopbackTransport):
    """The simulator's radio, every message held back ``late`` periods more (the world
    asks for each agent's inbox once a period)."""

    def __init__(self, radius: float, late: int) -> None:
        super().__init__(radius)
        self.late = late
        self.held: dict[str, deque[tuple[Message, ...]]] = {}

    def receive(self, agent: str) -> tuple[Message, ...]:
        queue = self.held.setdefault(agent, deque([()] * self.late))
        queue.append(super().receive(agent))
        return queue.popleft()


def late_run(path, late):
    sc = load_scenario(path)
    world = World(sc, transport=LateRadio(sc.comm_radius, late))
    for _ in range(int(round(sc.horizon / world.dt)) + 1):
        world.step()
    return world


@pytest.mark.parametrize("late", [1, 2])
@pytest.mark.parametrize("path", [CASE_STUDY, UNICYCLE], ids=["case_study", "unicycle"])
def test_every_funnel_holds_when_messages_come_late(path, late):
    world = late_run(path, late)
    worst: dict[str, float] = {}
    for _t, _leader, _follower, mu, rho, _h, request in world.formation:
        worst[request] = max(worst.get(request, 0.0), mu / rho)
    assert set(worst) == {"F43", "F31", "F24"}
    assert all(v < 1.0 for v in worst.values()), worst
    types = [e["type"] for e in world.events]
    assert "funnel_restarted" not in types
    # the releases did come late, and each formation ended by its release
    assert types.count("release_received") == 3
    sent = {e["round"]: e["t"] for e in world.events if e["type"] == "release_sent"}
    for e in world.events:
        if e["type"] == "release_received":
            assert e["t"] == pytest.approx(sent[e["round"]] + (late + 1) * world.dt)


def test_the_radio_holds_messages_back():
    """The judge's radio: a message sent in a period arrives ``late`` periods after the
    next one."""
    radio = LateRadio(1.0, 2)
    msg = Message("1:1", "1", "2", "ack", "S12#1", 0.0)
    assert radio.send(msg, 0.5)
    assert [radio.receive("2") for _ in range(4)] == [(), (), (msg,), ()]
