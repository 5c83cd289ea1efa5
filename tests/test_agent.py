"""The agent of Figure 1 with its planner: the rules of Section IV-C as message sequences
between whole agents, and the Figure 2 mode they drive."""

from __future__ import annotations

import copy
import math

import pytest

from mascot.agent import Observation, Velocity, agents_from_scenario
from mascot.agent.messages import FormationRequest, Message, ServiceRequest
from mascot.agent.protocol import reply_order
from mascot.scenario import parse_scenario

from .conftest import two_agents

BASE = two_agents(
    regions=[
        {"name": "A", "center": [-2.0, 0.0], "radius": 0.3},
        {"name": "B", "center": [2.0, 0.0], "radius": 0.3},
        {"name": "C", "center": [0.0, 2.0], "radius": 0.3},
        {"name": "D", "center": [0.0, -2.0], "radius": 0.3},
    ],
    agents=[
        {"id": "1", "start": [0.0, 0.0], "neighbors": ["2", "3"], "task": "GF A & GF B"},
        {"id": "2", "start": [0.3, 0.0], "neighbors": ["1", "3"], "task": "GF A & GF B"},
        {"id": "3", "start": [0.0, 0.3], "neighbors": ["1", "2"], "task": "GF A & GF B & G !C"},
    ],
)

FORMATION = {"offset": [0.3, 0.0], "rho0": 5.0, "rho_inf": 0.01, "rate": 1.0}
FLAW = FormationRequest("F D", (0.3, 0.0), 5.0, 0.01, 1.0, 2.0)


def make(requests, **changes):
    data = copy.deepcopy(BASE)
    data["requests"] = requests
    data.update(changes)
    agents = agents_from_scenario(parse_scenario(data))
    return {a.id: a for a in agents}


def obs(agent, t, inbox=(), *, pos=None, peers=None):
    """An observation with every neighbour in range at its start (or given positions)."""
    here = pos or agent.cfg.start
    if peers is None:
        peers = {"1": (0.0, 0.0), "2": (0.3, 0.0), "3": (0.0, 0.3)}
        peers.pop(agent.id)
    return Observation(t, tuple(here), peers, tuple(inbox))


def sent(result, type_=None):
    return [m for m in result.outbox if type_ is None or m.type == type_]


def service(name, frm, to, task="F D", **extra):
    return {"name": name, "from": frm, "to": to, "kind": "service", "task": task, **extra}


def formation(name, frm, to, task="F D", **extra):
    return {
        "name": name,
        "from": frm,
        "to": to,
        "kind": "formation",
        "task": task,
        **FORMATION,
        **extra,
    }


def exchange(a, b, t, msgs):
    """Deliver ``msgs`` to ``b`` at ``t``; return b's result."""
    return b.step(obs(b, t, msgs))


# ------------------------------------------------------------------------- sending


def test_request_is_sent_once_in_range_and_confirmed():
    ag = make([service("S12", "1", "2")])
    r1 = ag["1"].step(obs(ag["1"], 0.0))
    (req,) = sent(r1, "request")
    assert (req.sender, req.receiver, req.key, req.body.task) == ("1", "2", "S12#1", "F D")
    r2 = exchange(ag["1"], ag["2"], 0.01, [req])
    (conf,) = sent(r2, "confirm")
    assert conf.ref == req.msg_id
    assert [e.type for e in r2.events if e.type.startswith("request")] == ["request_confirmed"]
    r1b = ag["1"].step(obs(ag["1"], 0.02, [conf]))
    assert not sent(r1b, "request")  # once confirmed, never again (trigger "once")


def test_not_sent_out_of_range():
    ag = make([service("S12", "1", "2")])
    r = ag["1"].step(obs(ag["1"], 0.0, peers={"3": (0.0, 0.3)}))
    assert not sent(r, "request")


def test_retry_reuses_the_message_id_and_not_faster_than_dwell():
    ag = make([service("S12", "1", "2")])
    a = ag["1"]
    (first,) = sent(a.step(obs(a, 0.0)), "request")
    assert not sent(a.step(obs(a, 0.05)), "request")  # within delta_d
    (again,) = sent(a.step(obs(a, 0.1)), "request")
    assert again.msg_id == first.msg_id  # a retry of the same request


def test_duplicate_request_is_answered_idempotently():
    ag = make([service("S12", "1", "2")])
    (req,) = sent(ag["1"].step(obs(ag["1"], 0.0)), "request")
    r1 = exchange(ag["1"], ag["2"], 0.01, [req])
    r2 = exchange(ag["1"], ag["2"], 0.11, [req])
    (c1,), (c2,) = sent(r1, "confirm"), sent(r2, "confirm")
    assert c1.msg_id == c2.msg_id
    assert len(ag["2"].planner.pending()) == 1  # served once
    assert not [e for e in r2.events if e.type == "request_confirmed"]


def test_service_not_resent_while_peer_still_serves_it():
    """i may send a service request to j only if j is not still serving i's previous one."""
    ag = make([service("S12", "1", "2", trigger="repeat")])
    a, b = ag["1"], ag["2"]
    (req,) = sent(a.step(obs(a, 0.0)), "request")
    (conf,) = sent(exchange(a, b, 0.01, [req]), "confirm")
    a.step(obs(a, 0.02, [conf]))
    # they separate and meet again while 2 still serves S12#1: no second round
    a.step(obs(a, 0.2, peers={}))
    r = a.step(obs(a, 0.4))
    assert not sent(r, "request")
    # 2 reports the service done; after another separation a second round is sent (Case III)
    done = Message("2:99", "2", "1", "done", "S12#1", 0.5)
    r = a.step(obs(a, 0.5, [done]))
    assert [m.type for m in sent(r)] == ["ack"]
    a.step(obs(a, 0.7, peers={}))
    assert not sent(a.step(obs(a, 0.9)), "request")  # apart for 0.2 s: the same meeting
    a.step(obs(a, 1.0, peers={}))
    a.step(obs(a, 2.1, peers={}))  # apart for more than remeet_after = 1 s
    (req2,) = sent(a.step(obs(a, 2.2)), "request")
    assert req2.key == "S12#2"


def test_formation_request_not_sent_while_following():
    ag = make([formation("F31", "3", "1"), formation("F13", "1", "2")])
    c, a = ag["3"], ag["1"]
    (req,) = sent(c.step(obs(c, 0.0)), "request")
    r = a.step(obs(a, 0.0, [req]))
    assert sent(r, "confirm")
    assert a.mode == "form"
    # agent 1 follows 3: it must not send its own formation request F13
    r = a.step(obs(a, 0.2))
    assert not [m for m in sent(r, "request") if m.body.kind == "formation"]


# ----------------------------------------------------------------------- receiving


def test_receiver_denies_everything_while_following():
    ag = make([formation("F31", "3", "1"), service("S21", "2", "1")])
    c, b, a = ag["3"], ag["2"], ag["1"]
    (f,) = sent(c.step(obs(c, 0.0)), "request")
    (s,) = sent(b.step(obs(b, 0.0)), "request")
    r = a.step(obs(a, 0.01, [s, f]))  # simultaneous: the formation is answered first
    replies = {m.receiver: m.type for m in sent(r) if m.type in ("confirm", "deny")}
    assert replies == {"3": "confirm", "2": "deny"}
    (deny,) = sent(r, "deny")
    assert "serving formation F31#1" in deny.body.reason


def test_receiver_denies_while_leading():
    ag = make([formation("F12", "1", "2"), service("S31", "3", "1")])
    a, b, c = ag["1"], ag["2"], ag["3"]
    (f,) = sent(a.step(obs(a, 0.0)), "request")
    (conf,) = sent(b.step(obs(b, 0.01, [f])), "confirm")
    a.step(obs(a, 0.02, [conf]))
    assert a.protocol.leading == {"F12#1"}
    (s,) = sent(c.step(obs(c, 0.03)), "request")
    (deny,) = sent(a.step(obs(a, 0.04, [s])), "deny")
    assert "executing own formation task" in deny.body.reason


def test_formation_requests_first_come_first_served():
    ag = make([formation("F21", "2", "1"), formation("F31", "3", "1")])
    a, b, c = ag["1"], ag["2"], ag["3"]
    (f2,) = sent(b.step(obs(b, 0.0)), "request")
    assert sent(a.step(obs(a, 0.01, [f2])), "confirm")
    (f3,) = sent(c.step(obs(c, 0.02)), "request")
    assert sent(a.step(obs(a, 0.03, [f3])), "deny")


def test_simultaneous_requests_formations_first_then_larger_id():
    m = [
        Message("2:1", "2", "1", "request", "S21#1", 0.0, body=ServiceRequest("F D")),
        Message("3:1", "3", "1", "request", "S31#1", 0.0, body=ServiceRequest("F D")),
        Message("2:2", "2", "1", "request", "F21#1", 0.0, body=FLAW),
        Message("3:9", "3", "1", "ack", "X#1", 0.0, ref="1:5"),
    ]
    assert [x.msg_id for x in reply_order(m)] == ["3:9", "2:2", "3:1", "2:1"]
    ag = make([service("S21", "2", "1"), service("S31", "3", "1")])
    a, b, c = ag["1"], ag["2"], ag["3"]
    (s2,) = sent(b.step(obs(b, 0.0)), "request")
    (s3,) = sent(c.step(obs(c, 0.0)), "request")
    r = a.step(obs(a, 0.01, [s2, s3]))
    assert [x.receiver for x in sent(r, "confirm")] == ["3", "2"]  # larger id first
    assert [t.peer for t in a.planner.pending()] == ["3", "2"]  # and layered in that order


def test_infeasible_service_is_denied_and_the_plan_kept():
    ag = make([service("S13", "1", "3", task="F C")])  # 3's task says G !C
    a, c = ag["1"], ag["3"]
    before = c.planner.plan
    (req,) = sent(a.step(obs(a, 0.0)), "request")
    (deny,) = sent(c.step(obs(c, 0.01, [req])), "deny")
    assert "infeasible" in deny.body.reason
    assert c.planner.plan is before and not c.planner.pending()


# ------------------------------------------------------------------------ finishing


def test_service_finish_is_confirmed_to_the_requester_until_acked():
    ag = make([service("S12", "1", "2", task="F B")])
    a, b = ag["1"], ag["2"]
    (req,) = sent(a.step(obs(a, 0.0)), "request")
    b.step(obs(b, 0.01, [req]))
    # agent 2 reaches B and stays the dwell time: the service is done
    r = None
    t = 0.02
    while r is None or not sent(r, "done"):
        r = b.step(obs(b, t, pos=(2.0, 0.0), peers={"1": (1.5, 0.0)}))
        t += 0.01
        assert t < 1.0
    (done,) = sent(r, "done")
    assert [e.type for e in r.events if e.type == "service_done"] == ["service_done"]
    # not acknowledged: resent (same id) after delta_d, only when in range
    r2 = b.step(obs(b, t + 0.1, pos=(2.0, 0.0), peers={"1": (1.5, 0.0)}))
    assert [m.msg_id for m in sent(r2, "done")] == [done.msg_id]
    (ack,) = sent(a.step(obs(a, t + 0.11, [done])), "ack")
    b.step(obs(b, t + 0.12, [ack], pos=(2.0, 0.0)))
    r3 = b.step(obs(b, t + 0.5, pos=(2.0, 0.0), peers={"1": (1.5, 0.0)}))
    assert not sent(r3, "done")
    assert a.protocol.rounds["S12#1"].finished_at == pytest.approx(t + 0.11)


def test_formation_finish_sends_the_release_and_the_follower_returns_to_nav():
    ag = make([formation("F12", "1", "2", task="F B")])
    a, b = ag["1"], ag["2"]
    (req,) = sent(a.step(obs(a, 0.0)), "request")
    (conf,) = sent(b.step(obs(b, 0.01, [req])), "confirm")
    assert b.mode == "form"
    a.step(obs(a, 0.02, [conf]))
    assert a.planner.next_goal() == "B"  # the formation task is the first layer
    t, r = 0.03, None
    while r is None or not sent(r, "release"):
        r = a.step(obs(a, t, pos=(2.0, 0.0), peers={"2": (1.7, 0.0)}))
        t += 0.01
        assert t < 1.0
    assert {e.type for e in r.events} >= {"formation_done", "release_sent"}
    (rel,) = sent(r, "release")
    rb = b.step(obs(b, t, [rel], pos=(1.7, 0.0), peers={"1": (2.0, 0.0)}))
    assert b.mode == "nav"
    assert sent(rb, "ack")
    assert [e.type for e in rb.events][:2] == ["release_received", "mode_changed"]


def test_leader_counts_the_follower_busy_until_the_release_is_acknowledged():
    """j still serves i's previous formation until i knows the release arrived."""
    ag = make([formation("F12", "1", "2", task="F B", trigger="repeat")])
    a, b = ag["1"], ag["2"]
    (req,) = sent(a.step(obs(a, 0.0)), "request")
    (conf,) = sent(b.step(obs(b, 0.01, [req])), "confirm")
    a.step(obs(a, 0.02, [conf]))
    t, r = 0.03, None
    while r is None or not sent(r, "release"):
        r = a.step(obs(a, t, pos=(2.0, 0.0), peers={"2": (1.7, 0.0)}))
        t += 0.01
    (rel,) = sent(r, "release")
    assert not a.protocol.may_send("formation", "2")  # release not yet acknowledged
    (ack,) = sent(b.step(obs(b, t, [rel], pos=(1.7, 0.0), peers={"1": (2.0, 0.0)})), "ack")
    a.step(obs(a, t + 0.01, [ack], pos=(2.0, 0.0), peers={"2": (1.7, 0.0)}))
    assert a.protocol.may_send("formation", "2")


def _lead_to_the_release(peers):
    """Leader 1 and follower 2 in formation F12 (task ``F B``), the leader stepped inside
    B until it sends the release; its next goal is A, the other way. Returns the agents,
    the next period's time, the release period's result and the command held before it."""
    ag = make([formation("F12", "1", "2", task="F B")])
    a, b = ag["1"], ag["2"]
    (req,) = sent(a.step(obs(a, 0.0)), "request")
    (conf,) = sent(b.step(obs(b, 0.01, [req])), "confirm")
    a.step(obs(a, 0.02, [conf]))
    t, r, u_prev = 0.03, None, None
    while r is None or not sent(r, "release"):
        u_prev = r.control.u if r is not None else None
        r = a.step(obs(a, t, pos=(1.9, 0.0), peers=peers))
        t += 0.01
        assert t < 1.0
    assert a.planner.next_goal() == "A"
    return a, b, t, r, u_prev


def _change(u, u_prev):
    return math.hypot(u[0] - u_prev[0], u[1] - u_prev[1])


def test_the_leader_keeps_a2_until_its_release_is_acknowledged():
    """The follower follows until it takes the release, which may be a period or more
    after it was sent (the field runtime): meanwhile the leader's velocity changes by at
    most ``leader_change`` a period (assumption (A2)), even as it turns to its next goal."""
    a, b, t, r, u_prev = _lead_to_the_release({"2": (1.6, 0.0)})
    limit = a.cfg.controller.leader_change
    assert _change(r.control.u, u_prev) <= limit + 1e-12  # the release period: it turns
    assert a.protocol.releasing(a_period(a, t))
    r2 = a.step(obs(a, t, pos=(1.9, 0.0), peers={"2": (1.6, 0.0)}))  # no ack yet
    assert _change(r2.control.u, r.control.u) <= limit + 1e-12
    # the same two periods with the ack in the second: free of (A2) at once
    a, b, t, r, _ = _lead_to_the_release({"2": (1.6, 0.0)})
    (rel,) = sent(r, "release")
    (ack,) = sent(b.step(obs(b, t, [rel], pos=(1.6, 0.0), peers={"1": (1.9, 0.0)})), "ack")
    r2 = a.step(obs(a, t, [ack], pos=(1.9, 0.0), peers={"2": (1.6, 0.0)}))
    assert not a.protocol.releasing(a_period(a, t))
    assert _change(r2.control.u, r.control.u) > limit


def test_a_leader_whose_follower_is_out_of_range_turns_at_once():
    """A follower out of range does not sense the leader, so it cannot follow it: the
    release period's command is the law's, not limited by (A2)."""
    a, _, t, r, u_prev = _lead_to_the_release({})
    assert _change(r.control.u, u_prev) > a.cfg.controller.leader_change
    assert not a.protocol.releasing(a_period(a, t, peers={}))
    assert a.protocol.releasing(a_period(a, t))  # the release waits for its ack


def a_period(agent, t, peers=None):
    """A :class:`Period` of ``agent`` at ``t`` with ``peers`` (default: 2 in range)."""
    from mascot.agent.period import Period

    near = {"2": (1.6, 0.0)} if peers is None else peers
    return Period(agent.id, t, (1.9, 0.0), near, *agent._period_queries)


def test_the_mode_is_the_figure_2_automaton():
    """The agent's mode is one frozen HybridState, changed by control.hybrid.transition."""
    from mascot.control.hybrid import HybridState, Mode

    ag = make([formation("F21", "2", "1")])
    a, b = ag["1"], ag["2"]
    s0 = a.hybrid
    assert isinstance(s0, HybridState) and s0.mode is Mode.NAV and s0.law is None
    (req,) = sent(b.step(obs(b, 0.0)), "request")
    r = a.step(obs(a, 0.01, [req]))
    assert a.hybrid.mode is Mode.FORM and a.hybrid.key == "F21#1"
    assert a.hybrid.law.leader == "2" and isinstance(r.control, Velocity)
    assert r.formation is not None and r.formation.law is a.hybrid.law
    assert s0.mode is Mode.NAV  # the old state value is unchanged (frozen)
    assert [e.data["mode"] for e in r.events if e.type == "mode_changed"] == ["form"]


def test_agent_from_scenario_builds_only_that_agent():
    from mascot.agent import agent_from_scenario

    sc = parse_scenario({**copy.deepcopy(BASE), "requests": [service("S12", "1", "2")]})
    a = agent_from_scenario(sc, "2")
    assert a.id == "2" and a.cfg.start == (0.3, 0.0) and a.cfg.neighbors == ("1", "3")
    with pytest.raises(KeyError):
        agent_from_scenario(sc, "9")


def test_step_reports_the_plan():
    ag = make([])
    r = ag["1"].step(obs(ag["1"], 0.0))
    assert r.plan is not None and r.plan.replans == 0
    assert r.plan.remaining() == ag["1"].planner.cursor.remaining()
