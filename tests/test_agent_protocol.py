"""The transitions of the request protocol (Section IV-C) as pure functions: message
sequences in, actions out, without an agent, a planner or a controller."""

from __future__ import annotations

import pytest

from mascot.agent.messages import NO_BODY, Denial, FormationRequest, Message, ServiceRequest
from mascot.agent.period import AddTask, DropTask, Log, Period, Send, StartFollowing, StopFollowing
from mascot.agent.protocol import Protocol, Timing, reply_order
from mascot.agent.rounds import STALE_GOALS
from mascot.control.formation import FormationLaw
from mascot.control.hybrid import FormationConfirmed, initial_state, transition
from mascot.planning.adaptation import Finished
from mascot.scenario import parse_scenario
from mascot.verify.replies import STALE_GOALS as VERIFY_STALE_GOALS

from .conftest import two_agents

SCENARIO = two_agents(
    requests=[
        {"name": "S12", "from": "1", "to": "2", "kind": "service", "task": "F A"},
        {
            "name": "F12",
            "from": "1",
            "to": "2",
            "kind": "formation",
            "task": "F B",
            "offset": [0.3, 0.0],
            "rho0": 5.0,
            "rho_inf": 0.01,
            "rate": 1.0,
        },
    ]
)
SPECS = {r.name: r for r in parse_scenario(SCENARIO).requests}
NAV = initial_state(0)
LAW = FormationLaw("1", "2", (0.3, 0.0), 5.0, 0.01, 1.0, 2.0, 0.0)
FOLLOWING = transition(NAV, FormationConfirmed(LAW, "F12#1"))


def period(t, agent="2", *, near=True, feasible=True):
    peer = "1" if agent == "2" else "2"
    here = (0.3, 0.0) if agent == "2" else (0.0, 0.0)
    there = (0.0, 0.0) if agent == "2" else (0.3, 0.0)
    return Period(agent, t, here, {peer: there} if near else {}, feasible=lambda _: feasible)


def requester(*names):
    return Protocol("1", tuple(SPECS[n] for n in names), Timing(dwell=0.1))


def kinds(actions):
    return [type(a).__name__ for a in actions]


def events(actions):
    return [a.event.type for a in actions if isinstance(a, Log)]


def messages(actions):
    return [a.msg for a in actions if isinstance(a, Send)]


def service_request(msg_id="1:1", t=0.0):
    return Message(msg_id, "1", "2", "request", "S12#1", t, body=ServiceRequest("F A"))


def formation_request(msg_id="1:2", t=0.0):
    body = FormationRequest("F B", (0.3, 0.0), 5.0, 0.01, 1.0, 2.0)
    return Message(msg_id, "1", "2", "request", "F12#1", t, body=body)


# ------------------------------------------------------------------------- sending


def test_a_request_is_sent_in_range_then_resent_with_its_id_after_the_dwell():
    p = requester("S12")
    acts = p.send_requests(period(0.0, "1"), NAV)
    assert kinds(acts) == ["Send", "Log"] and events(acts) == ["request_sent"]
    (req,) = messages(acts)
    assert (req.type, req.key, req.body) == ("request", "S12#1", ServiceRequest("F A"))
    assert p.send_requests(period(0.05, "1"), NAV) == []  # within delta_d
    (again,) = messages(p.send_requests(period(0.1, "1"), NAV))
    assert again.msg_id == req.msg_id  # a retry of the same message, not logged again
    assert p.send_requests(period(0.3, "1", near=False), NAV) == []


def test_the_formation_request_body_comes_from_the_scenario():
    p = requester("F12")
    (req,) = messages(p.send_requests(period(0.0, "1"), NAV))
    assert req.body == FormationRequest("F B", (0.3, 0.0), 5.0, 0.01, 1.0, 2.0)


def test_no_formation_request_while_following():
    p = requester("F12")
    assert p.send_requests(period(0.0, "1"), FOLLOWING) == []


def test_a_denied_request_waits_then_a_fresh_message_is_sent():
    p = requester("S12")
    (req,) = messages(p.send_requests(period(0.0, "1"), NAV))
    deny = Message("2:1", "2", "1", "deny", "S12#1", 0.01, "1:1", Denial("busy"))
    assert events(p.receive(deny, period(0.01, "1"), NAV)) == ["deny_received"]
    assert p.send_requests(period(0.2, "1"), NAV) == []  # retry_after_denial = 0.5 s
    (fresh,) = messages(p.send_requests(period(0.6, "1"), NAV))
    assert fresh.msg_id != req.msg_id and fresh.key == "S12#1"


@pytest.mark.parametrize("trigger", ["once", "repeat"])
def test_a_confirmed_request_is_spent_unless_it_repeats(trigger):
    """A spent trigger is polled no more (Protocol.send_requests drops it), so it must be
    one that could never send again: confirmed, and not ``repeat``."""
    spec = SPECS["S12"].model_copy(update={"trigger": trigger})
    p = Protocol("1", (spec,), Timing(dwell=0.1, remeet_after=0.2))
    (trg,) = p._triggers
    (req,) = messages(p.send_requests(period(0.0, "1"), NAV))
    assert not trg.spent
    confirm = Message("2:1", "2", "1", "confirm", "S12#1", 0.01, req.msg_id)
    assert events(p.receive(confirm, period(0.01, "1"), NAV)) == ["confirm_received"]
    assert trg.spent is (trigger == "once")
    done = Message("2:2", "2", "1", "done", "S12#1", 0.5)
    p.receive(done, period(0.5, "1"), NAV)
    assert p.send_requests(period(0.6, "1"), NAV) == []  # they have not parted yet
    assert p._triggers == ([] if trigger == "once" else [trg])
    p.send_requests(period(0.7, "1", near=False), NAV)
    p.send_requests(period(1.0, "1", near=False), NAV)  # apart for remeet_after
    sent = events(p.send_requests(period(1.1, "1"), NAV))  # and they meet again
    assert sent == ([] if trigger == "once" else ["request_sent"])


# ----------------------------------------------------------------------- receiving


def test_a_feasible_service_request_is_confirmed_and_handed_to_the_planner():
    p = Protocol("2")
    acts = p.receive(service_request(), period(0.01), NAV)
    assert kinds(acts) == ["Send", "Log", "AddTask"]
    (conf,) = messages(acts)
    assert (conf.type, conf.ref, conf.body) == ("confirm", "1:1", NO_BODY)
    assert acts[-1] == AddTask("S12#1", "S12", "service", "1", "F A")
    assert p.served == {"S12#1": ("1", "service")}


def test_an_infeasible_service_request_is_denied_with_its_reason():
    p = Protocol("2")
    acts = p.receive(service_request(), period(0.01, feasible=False), NAV)
    (deny,) = messages(acts)
    assert deny.type == "deny" and "infeasible" in deny.body.reason
    assert events(acts) == ["request_denied"] and not p.served


def test_a_duplicate_request_gets_the_same_reply():
    p = Protocol("2")
    (first,) = messages(p.receive(service_request(), period(0.01), NAV))
    acts = p.receive(service_request(t=0.11), period(0.11), NAV)
    assert kinds(acts) == ["Send"] and acts[0].msg.msg_id == first.msg_id


def test_a_formation_request_starts_following_with_the_funnel_from_now():
    p = Protocol("2")
    acts = p.receive(formation_request(), period(0.25), NAV)
    start = acts[-1]
    assert isinstance(start, StartFollowing) and start.key == "F12#1"
    assert (start.law.leader, start.law.follower, start.law.t0) == ("1", "2", 0.25)


def test_everything_is_denied_while_following():
    p = Protocol("2")
    (deny,) = messages(p.receive(service_request(), period(0.01), FOLLOWING))
    assert deny.body == Denial("serving formation F12#1")


def test_a_formation_too_far_from_the_funnel_is_denied():
    p = Protocol("2")
    ctx = Period("2", 0.0, (3.0, 3.0), {"1": (0.0, 0.0)})
    (deny,) = messages(p.receive(formation_request(), ctx, NAV))
    assert "rho0" in deny.body.reason


def test_the_release_stops_following_and_is_acknowledged():
    p = Protocol("2")
    p.receive(formation_request(), period(0.0), NAV)
    rel = Message("1:5", "1", "2", "release", "F12#1", 1.0)
    acts = p.receive(rel, period(1.0), FOLLOWING)
    assert kinds(acts) == ["Send", "Log", "StopFollowing"]
    assert acts[0].msg.type == "ack" and acts[0].msg.ref == "1:5"
    assert acts[1].event.type == "release_received" and "F12#1" not in p.served
    # a duplicate release (no longer following) is only acknowledged
    assert kinds(p.receive(rel, period(1.1), NAV)) == ["Send"]


def test_a_confirmation_while_following_is_answered_with_a_release():
    p = requester("F12")
    p.send_requests(period(0.0, "1"), NAV)
    conf = Message("2:1", "2", "1", "confirm", "F12#1", 0.01, "1:1")
    acts = p.receive(conf, period(0.01, "1"), FOLLOWING)
    assert [m.type for m in messages(acts)] == ["release"]
    assert events(acts) == ["confirm_received", "release_sent"]
    assert acts[-1].event.data["reason"] == "already following"
    assert not p.leading


def test_a_confirmed_formation_is_led_and_handed_to_the_planner():
    p = requester("F12")
    p.send_requests(period(0.0, "1"), NAV)
    conf = Message("2:1", "2", "1", "confirm", "F12#1", 0.01, "1:1")
    acts = p.receive(conf, period(0.01, "1"), NAV)
    assert events(acts) == ["confirm_received"]  # o^f_21 at the leader, logged
    assert acts[0].event.data["round"] == "F12#1" and acts[0].event.t == 0.01
    assert acts[1:] == [AddTask("F12#1", "F12", "formation", "2", "F B")]
    assert p.leading == {"F12#1"} and p.busy_reason() is not None
    assert p.receive(conf, period(0.02, "1"), NAV) == []  # duplicate


def test_a_denial_is_logged_once_where_it_is_received():
    p = requester("S12")
    p.send_requests(period(0.0, "1"), NAV)
    deny = Message("2:1", "2", "1", "deny", "S12#1", 0.01, "1:1", Denial("busy"))
    acts = p.receive(deny, period(0.01, "1"), NAV)
    assert events(acts) == ["deny_received"]
    assert acts[0].event.data["reason"] == "busy"
    assert p.receive(deny, period(0.02, "1"), NAV) == []  # the same reply again


# ----------------------------------------------------------------- engagement


def test_literal_reading_serves_several_services_at_once():
    p = Protocol("2")
    p.receive(service_request(), period(0.01), NAV)
    assert p.busy_reason() is None  # "may confirm and serve multiple service requests"


def test_exclusive_reading_denies_while_serving_a_service():
    p = Protocol("2", engagement="exclusive")
    p.receive(service_request(), period(0.01), NAV)
    assert p.busy_reason() == "serving S12#1 (exclusive engagement)"
    (deny,) = messages(p.receive(formation_request(), period(0.02), NAV))
    assert deny.type == "deny" and "exclusive" in deny.body.reason


def test_exclusive_reading_sends_no_formation_request_while_engaged():
    p = Protocol("1", (SPECS["F12"],), Timing(dwell=0.1), engagement="exclusive")
    p.served["S21#1"] = ("2", "service")  # 1 serves 2's service
    assert not p.may_send("formation", "2")
    assert p.send_requests(period(0.0, "1"), NAV) == []
    p.served.clear()
    assert p.may_send("formation", "2")
    assert events(p.send_requests(period(0.1, "1"), NAV)) == ["request_sent"]


def test_reply_order_formations_first_then_larger_id():
    m = [
        Message("2:1", "2", "1", "request", "S21#1", 0.0, body=ServiceRequest("F D")),
        Message("3:1", "3", "1", "request", "S31#1", 0.0, body=ServiceRequest("F D")),
        formation_request("2:2"),
        Message("3:9", "3", "1", "ack", "X#1", 0.0, ref="1:5"),
    ]
    assert [x.msg_id for x in reply_order(m)] == ["3:9", "2:2", "3:1", "2:1"]


# ------------------------------------------------------------------------ finishing


def test_a_finished_service_is_reported_until_acknowledged():
    p = Protocol("2", timing=Timing(dwell=0.1))
    p.receive(service_request(), period(0.0), NAV)
    acts = p.finished([Finished("S12#1", "S12", "service", "1", 1.0)], period(1.0))
    assert events(acts) == ["service_done"]
    (done,) = messages(acts)
    assert done.type == "done" and not p.served
    assert p.resend_unacked(period(1.05)) == []  # within delta_d
    assert p.resend_unacked(period(1.2, near=False)) == []  # out of range
    (again,) = messages(p.resend_unacked(period(1.2)))
    assert again.msg_id == done.msg_id and again.t == 1.2
    ack = Message("1:9", "1", "2", "ack", "S12#1", 1.21, done.msg_id)
    assert p.receive(ack, period(1.21), NAV) == []
    assert p.resend_unacked(period(2.0)) == []


def test_a_silent_leader_is_given_up():
    p = Protocol("2", timing=Timing(formation_timeout=1.0))
    p.receive(formation_request(), period(0.0), NAV)
    assert p.check_partners(period(0.5), FOLLOWING, {"1": 0.0}) == []
    acts = p.check_partners(period(1.5, near=False), FOLLOWING, {"1": 0.2})
    assert events(acts) == ["formation_abandoned"]
    assert isinstance(acts[-1], StopFollowing) and acts[-1].reason == "leader silent"


def test_check_partners_notes_when_the_leader_was_last_in_range():
    """The agent keeps no sighting of other neighbours: check_partners, called every
    period, notes its formation partners' (a silent leader counts from the last)."""
    p = Protocol("2", timing=Timing(formation_timeout=1.0))
    seen: dict[str, float] = {}
    assert p.check_partners(period(0.5), NAV, seen) == [] and seen == {}  # no partner
    assert p.check_partners(period(0.5), FOLLOWING, seen) == [] and seen == {"1": 0.5}
    assert p.check_partners(period(1.4, near=False), FOLLOWING, seen) == []
    acts = p.check_partners(period(1.6, near=False), FOLLOWING, seen)
    assert events(acts) == ["formation_abandoned"] and seen == {"1": 0.5}


def test_a_silent_follower_is_given_up_and_its_task_dropped():
    p = requester("F12")
    p.timing = Timing(dwell=0.1, formation_timeout=1.0)
    p.send_requests(period(0.0, "1"), NAV)
    p.receive(Message("2:1", "2", "1", "confirm", "F12#1", 0.01, "1:1"), period(0.01, "1"), NAV)
    acts = p.check_partners(period(2.0, "1", near=False), NAV, {"2": 0.5})
    assert acts[-1] == DropTask("F12#1") and not p.leading


@pytest.mark.parametrize("kind", ["service", "formation"])
def test_may_send_only_when_the_peer_no_longer_serves_the_previous_round(kind):
    p = requester("S12" if kind == "service" else "F12")
    p.send_requests(period(0.0, "1"), NAV)
    key = "S12#1" if kind == "service" else "F12#1"
    p.receive(Message("2:1", "2", "1", "confirm", key, 0.01, "1:1"), period(0.01, "1"), NAV)
    assert not p.may_send(kind, "2")


# ------------------------------------------- the confirm check (docs/control.md 9.11)


def test_a_formation_request_carries_the_leaders_goals_and_margin():
    p = Protocol("1", (SPECS["F12"],), Timing(dwell=0.1), body_margin=0.05)
    ctx = period(0.0, "1")
    ctx.lead_goals = lambda task: ("A", "B") if task == "F B" else ()
    (req,) = messages(p.send_requests(ctx, NAV))
    assert (req.body.goals, req.body.leader_margin) == (("A", "B"), 0.05)


def test_the_formation_check_denies_with_its_reason():
    p = Protocol("2")
    ctx = period(0.25)
    seen = []
    ctx.formation_check = lambda sender, body: seen.append((sender, body)) or "cannot hold it"
    acts = p.receive(formation_request(), ctx, NAV)
    (deny,) = messages(acts)
    assert deny.body == Denial("cannot hold it") and not p.served
    assert seen == [("1", formation_request().body)]


def test_a_formation_crossing_the_followers_own_service_request_is_denied():
    """Agent 2 asked 1 for a service in the period 1 asked 2 for a formation: 2 denies the
    formation (the leader's plan will have the service in it), and later confirms it."""
    spec = parse_scenario(
        two_agents(
            requests=[{"name": "S21", "from": "2", "to": "1", "kind": "service", "task": "F A"}]
        )
    ).requests
    p = Protocol("2", tuple(spec), Timing(dwell=0.1))
    p.send_requests(period(0.0), NAV)
    (deny,) = messages(p.receive(formation_request(t=0.0), period(0.01), NAV))
    assert deny.body == Denial("awaiting the reply to its own service request S21#1")
    later = p.receive(formation_request("1:9", t=0.5), period(0.51, near=True), NAV)
    assert messages(later)[0].type == "confirm"


def test_a_formation_request_older_than_the_leaders_confirmation_of_a_service_is_denied():
    """A field network delivered 1's confirmation of 2's service S21 (sent at 0.01) in the
    period 2 took in 1's formation request of 0.0: the confirmation is read first (replies
    before requests), so the crossing rule finds nothing in flight, but the request's goals
    predate the service in 1's plan (docs/control.md 9.11, (B1)): 2 denies, and confirms the
    request 1 sends later. A confirmation from the very period of the request (its goals
    computed after it) or before it does not count."""
    spec = parse_scenario(
        two_agents(
            requests=[{"name": "S21", "from": "2", "to": "1", "kind": "service", "task": "F A"}]
        )
    ).requests

    def follower_confirmed_at(stamp: float) -> Protocol:
        p = Protocol("2", tuple(spec), Timing(dwell=0.1))
        (req,) = messages(p.send_requests(period(0.0), NAV))
        conf = Message("1:5", "1", "2", "confirm", "S21#1", stamp, req.msg_id)
        p.receive(conf, period(0.02), NAV)
        return p

    p = follower_confirmed_at(0.01)
    (deny,) = messages(p.receive(formation_request(t=0.0), period(0.02), NAV))
    assert deny.body == Denial(
        "its own service request S21#1 was confirmed after the formation request was sent"
    )
    assert deny.body.reason.endswith(STALE_GOALS) and STALE_GOALS == VERIFY_STALE_GOALS
    later = p.receive(formation_request("1:9", t=0.5), period(0.51, near=True), NAV)
    assert messages(later)[0].type == "confirm"
    for stamp in (0.0, -0.01):  # in the request's own period, or before it
        p = follower_confirmed_at(stamp)
        acts = p.receive(formation_request(t=0.0), period(0.02), NAV)
        assert messages(acts)[0].type == "confirm", stamp


def test_a_leader_with_a_formation_request_in_flight_denies_other_agents_services():
    p = requester("F12")
    p.send_requests(period(0.0, "1"), NAV)
    ctx = Period("1", 0.01, (0.0, 0.0), {"2": (0.3, 0.0), "3": (0.0, 0.3)})
    other = Message("3:1", "3", "1", "request", "S31#1", 0.0, body=ServiceRequest("F A"))
    (deny,) = messages(p.receive(other, ctx, NAV))
    assert deny.body == Denial("awaiting the reply to its own formation request F12#1")
    # from the very peer asked, the service is confirmed (the follower denies instead)
    own = Message("2:1", "2", "1", "request", "S21#1", 0.0, body=ServiceRequest("F A"))
    assert messages(p.receive(own, ctx, NAV))[0].type == "confirm"
    # once the request is older than the dwell, the plan is no longer promised
    late = Period("1", 0.2, (0.0, 0.0), {"2": (0.3, 0.0), "3": (0.0, 0.3)})
    again = Message("3:2", "3", "1", "request", "S31#1", 0.2, body=ServiceRequest("F A"))
    assert messages(p.receive(again, late, NAV))[0].type == "confirm"
