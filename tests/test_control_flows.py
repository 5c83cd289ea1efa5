"""The flows of Figure 2's two modes (mascot.control.flows), each on its own.

The judge of the formation flow is independent of the module: positions move by zero-order
hold exactly as a world moves them (``p += dt u``) and ``mu/rho`` is recomputed from
Eq. (3)-(5) written out here.
"""

from __future__ import annotations

import math

import pytest

from mascot.control.flows import (
    FormationFlow,
    FunnelRestarted,
    Lead,
    LeaderUnsensed,
    NavigationFlow,
    SafetyOverride,
    Velocity,
)
from mascot.control.formation import FormationLaw
from mascot.control.sampled import SampledBounds
from mascot.workspace import Region, Workspace

DT = 0.01
WS = Workspace((0.0, 0.0), 10.0, (Region("A", (6.0, 0.0), 0.5), Region("B", (-6.0, 0.0), 0.5)))
LAW = FormationLaw("1", "2", (0.3, 0.0), rho0=0.05, rho_inf=0.005, rate=1.0, gain=2.0, t0=0.0)
BOUNDS = SampledBounds(DT, 0.4, math.inf, 0.5)


def ratio(law: FormationLaw, t: float, pl: tuple[float, float], pf: tuple[float, float]) -> float:
    """``mu/rho`` of Eq. (3)-(5), written out: ``e = p_i - p_j - c_ij``."""
    ex, ey = pl[0] - pf[0] - law.offset[0], pl[1] - pf[1] - law.offset[1]
    rho = (law.rho0 - law.rho_inf) * math.exp(-law.rate * (t - law.t0)) + law.rho_inf
    return (ex * ex + ey * ey) / rho


def formation_flow(**kw) -> FormationFlow:
    return FormationFlow(WS, BOUNDS, safety_margin=0.02, **kw)


def test_the_formation_flow_keeps_the_error_in_the_funnel_on_a_straight_leader_path():
    flow = formation_flow()
    v = (0.3, 0.0)  # the leader's constant velocity, within the bounds assumed
    pl, pf = (0.0, 0.0), (-0.45, 0.1)  # e = (0.15, -0.1): mu/rho = 0.65 at t0
    worst = 0.0
    for k in range(400):
        t = k * DT
        u, acts = flow.command(t, pf, LAW, "F12#1", "F12", pl)
        assert isinstance(u, Velocity)
        assert acts == ()  # no restart, no override, always sensed
        pl = (pl[0] + DT * v[0], pl[1] + DT * v[1])
        pf = (pf[0] + DT * u.u[0], pf[1] + DT * u.u[1])
        worst = max(worst, ratio(LAW, t + DT, pl, pf))
    assert worst < 1.0
    assert ratio(LAW, 400 * DT, pl, pf) < 0.5  # and the error converges inside it


def test_a_leader_sensed_outside_the_funnel_restarts_it_as_an_action():
    flow = formation_flow()
    pl, pf = (0.0, 0.0), (-0.8, 0.0)  # e = (0.5, 0): mu = 0.25 >= rho0 = 0.05
    u, acts = flow.command(1.0, pf, LAW, "F12#1", "F12", pl)
    assert len(acts) == 1
    (act,) = acts
    assert isinstance(act, FunnelRestarted)
    assert (act.type, act.peer, act.request) == ("funnel_restarted", "1", "F12")
    assert act.rho0 > 0.25
    assert act.reason == "the leader was sensed outside the funnel"
    # the new funnel is the flow's own from now on: the same error does not restart it
    _, again = flow.command(1.0 + DT, pf, LAW, "F12#1", "F12", pl)
    assert again == ()
    assert math.hypot(*u.u) > 0


def test_a_lost_leader_is_signalled_when_it_is_lost_not_every_period():
    flow = formation_flow()
    pl, pf = (0.0, 0.0), (-0.3, 0.0)
    assert flow.command(0.0, pf, LAW, "F12#1", "F12", pl)[1] == ()
    _, acts = flow.command(DT, pf, LAW, "F12#1", "F12", None)
    assert [type(a) for a in acts] == [LeaderUnsensed]
    assert acts[0].type == "leader_unsensed"
    assert flow.command(2 * DT, pf, LAW, "F12#1", "F12", None)[1] == ()
    assert flow.command(3 * DT, pf, LAW, "F12#1", "F12", pl)[1] == ()
    assert [type(a) for a in flow.command(4 * DT, pf, LAW, "F12#1", "F12", None)[1]] == [
        LeaderUnsensed
    ]


def test_safety_overrides_are_signalled_once_per_episode():
    # region A is forbidden; the formation slot lies inside it
    ws = Workspace((0.0, 0.0), 10.0, (Region("A", (0.0, 0.0), 0.5), Region("B", (-6.0, 0.0), 0.5)))
    flow = FormationFlow(ws, BOUNDS, safety_margin=0.02)
    law = FormationLaw("1", "2", (0.0, 1.4), rho0=1.0, rho_inf=0.005, rate=1.0, gain=2.0, t0=0.0)
    pl, pf = (0.0, 1.4), (0.0, 0.7)  # the slot is A's centre: the follower must stay out
    kinds = []
    for k in range(100):
        u, acts = flow.command(k * DT, pf, law, "F12#1", "F12", pl, forbidden=(0,))
        kinds += [type(a) for a in acts]
        pf = (pf[0] + DT * u.u[0], pf[1] + DT * u.u[1])
        assert math.hypot(*pf) > 0.5  # safety wins: it never enters A
    assert kinds == [SafetyOverride]  # signalled when it starts, not every period it lasts


def test_without_follower_safety_the_forbidden_regions_are_ignored():
    flow = formation_flow(follower_safety=False)
    pl, pf = (0.0, 0.0), (-0.3, 0.0)
    with_safety = formation_flow()
    a = flow.command(0.0, pf, LAW, "F12#1", "F12", pl, forbidden=(0, 1))[0]
    b = with_safety.command(0.0, pf, LAW, "F12#1", "F12", pl, forbidden=())[0]
    assert a == b


def test_a_new_round_starts_its_memory_from_the_sighting_of_the_period_before():
    law = FormationLaw("1", "2", (0.3, 0.0), 0.05, 0.005, 1.0, 2.0, t0=1.0)
    pf = (-0.3, 0.0)
    # the leader moves 0.3 m/s along x; it is sensed at t0 and lost the period after
    path: list[tuple[float, tuple[float, float] | None]] = [(1.0, (0.0, 0.0)), (1.0 + DT, None)]

    def second_command(flow: FormationFlow) -> Velocity:
        u = Velocity((0.0, 0.0))
        for t, pl in path:
            u = flow.command(t, pf, law, "F12#1", "F12", pl)[0]
        return u

    seen = formation_flow()
    seen.sight(1.0 - DT, {"1": (-0.003, 0.0)})
    stale = formation_flow()
    stale.sight(1.0 - 3 * DT, {"1": (-0.003, 0.0)})  # older than one period: not used
    fresh = second_command(formation_flow())
    # with the sighting it knows the leader's velocity at t0 and dead-reckons it
    assert second_command(seen).u[0] > fresh.u[0]
    assert second_command(stale) == fresh


def nav_flow() -> NavigationFlow:
    return NavigationFlow(
        WS, 4.0, speed=0.5, slow_radius=0.5, dt=DT, leader_change=0.05, safety_margin=0.02
    )


def test_the_navigation_flow_heads_for_the_goal_and_signals_nothing():
    flow = nav_flow()
    goal = WS.index("A")
    p = (0.0, 1.0)
    u, acts = flow.command(p, goal)
    assert acts == ()
    to_goal = (6.0 - p[0], 0.0 - p[1])
    assert u.u[0] * to_goal[0] + u.u[1] * to_goal[1] > 0
    assert math.hypot(*u.u) <= 0.5 + 1e-12  # Lemma 1: |u| <= speed
    assert flow.command(p, goal) == (u, ())  # deterministic, its field cached


def test_a_leader_changes_its_velocity_by_at_most_leader_change_per_period():
    flow = nav_flow()
    goal = WS.index("A")
    p = (0.0, 1.0)
    free = nav_flow().command(p, goal)[0].u
    u, acts = flow.command(p, goal, Lead("F12#1", (0.3, 0.0)), u_prev=(0.0, 0.0))
    assert acts == ()
    assert math.hypot(*u.u) <= 0.05 + 1e-12  # (A2) from standing still
    assert u.u[0] * free[0] + u.u[1] * free[1] > 0  # towards the goal still


@pytest.mark.parametrize("goal", ["A", "B"])
def test_a_new_leg_after_a_formation_starts_where_the_agent_is(goal):
    flow = nav_flow()
    g = WS.index(goal)
    flow.command((0.0, 1.0), g)
    flow.new_leg()
    u, _ = flow.command((0.0, -1.0), g)
    assert u == nav_flow().command((0.0, -1.0), g)[0]
