"""Beyond the paper: the follower keeps its own G !R (mascot.control.safety and its use in
integrate_follower)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.agent.messages import request_body
from mascot.agent.protocol import formation_law
from mascot.control.navigation import NavigationField, avoid_set, nav_velocity
from mascot.control.safety import SafetyFilter, inflate_for_follower
from mascot.errors import BarrierViolationError
from mascot.scenario import load_scenario
from mascot.workspace import validate_geometry

from .reference_integrate import integrate_follower

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
SC = load_scenario(CASE)
WS = SC.workspace_geometry()
K_CASE = 8.0
DT = 0.01
R0 = WS.index("R0")
R4 = WS.index("R4")
F43 = next(
    formation_law(r.from_, r.to, request_body(r, SC.controller.formation_gain), 0.0)
    for r in SC.requests
    if r.name == "F43"
)


def formation_run(forbidden, *, leader_ws=WS, pl=(3.2, 1.7), goal=R4, e0=(0.0, 0.0)):
    """R3 (G !R0) follows a leader at the F43 offset (0.3, 0) while the leader skirts pi_0
    westwards on its way to pi_4: the follower's slot, 0.3 m ahead, cuts 15 cm into pi_0."""
    pl = np.array(pl, dtype=float)
    pf = pl - np.array(F43.offset) - np.array(e0)
    f = NavigationField(
        leader_ws, goal, avoid_set(leader_ws, goal, None, formation_leader=True), K_CASE
    )
    law, t, h = F43, 0.0, None
    entered = override = broken = False
    worst = 0.0
    closest = math.inf
    while not WS.regions[goal].contains(pl):
        assert t < 20.0
        u = nav_velocity(f, pl, SC.controller.speed, SC.controller.slow_radius, dt=DT)
        st_ = integrate_follower(
            law,
            t,
            DT,
            pf,
            pl,
            u,
            workspace=WS,
            forbidden=forbidden,
            margin=SC.controller.safety_margin,
            h_init=h,
        )
        worst = max(worst, st_.max_mu_hat)
        override |= st_.safety_override
        broken |= st_.barrier_broken
        pl, pf, t, h, law = pl + DT * u, st_.position, t + DT, st_.h_next, st_.law
        entered |= WS.regions[R0].contains(pf)
        closest = min(closest, math.dist(pf, WS.regions[R0].center) - WS.radii[R0])
    return dict(
        entered=entered, override=override, broken=broken, worst=worst, closest=closest, law=law
    )


def test_without_the_filter_the_follower_enters_its_forbidden_region():
    out = formation_run(())
    assert out["entered"]
    assert not out["override"] and not out["broken"]
    assert out["worst"] < 1.0  # the paper's law keeps the funnel and breaks G !R0


def test_with_the_filter_it_does_not_and_the_conflict_is_reported():
    out = formation_run((R0,))
    assert not out["entered"]
    assert out["closest"] > 0.0
    assert out["override"]
    # safety wins: the funnel (rho -> 1e-4, a 1 cm tube) cannot be kept around pi_0; the
    # run goes on with a restarted funnel and says so
    assert out["broken"] and out["worst"] >= 1.0
    assert out["law"].t0 > 0.0 and out["law"].rho_inf == F43.rho_inf


def test_prevention_the_leader_inflates_the_region_and_nothing_conflicts():
    """With the leader navigating around pi_0 inflated by ||c|| + margin, the same formation
    keeps both h_ij and G !R0: the filter never has to act."""
    lws = inflate_for_follower(WS, (R0,), F43.offset, margin=0.05, position=(3.2, 1.7), keep=(R4,))
    assert lws.radii[R0] == pytest.approx(WS.radii[R0] + 0.35)
    out = formation_run((R0,), leader_ws=lws)
    assert not out["entered"] and not out["override"] and not out["broken"]
    assert out["worst"] < 1.0


def test_inflation_respects_validity_and_the_leader_position():
    offset = (2.0, 0.0)  # far more than the layout can give
    lws = inflate_for_follower(WS, range(len(WS.regions)), offset, margin=0.0, position=(2.0, 2.6))
    validate_geometry(lws.center, lws.radius, lws.regions)  # still a valid workspace
    assert all(lws.radii >= WS.radii)
    assert math.dist((2.0, 2.6), lws.regions[R0].center) > lws.radii[R0]
    assert lws.names == WS.names and np.all(lws.centers == WS.centers)


# ----------------------------------------------------------------------------- the filter


@settings(max_examples=300, deadline=None)
@given(
    d=st.floats(0.0, 0.3),
    ang=st.floats(0, 2 * math.pi),
    dx=st.floats(-0.3, 0.3),
    dy=st.floats(-0.3, 0.3),
    h=st.floats(1e-5, 0.05),
    samples=st.lists(
        st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)), min_size=20, max_size=20
    ),
)
def test_filter_is_safe_and_minimally_invasive(d, ang, dx, dy, h, samples):
    filt = SafetyFilter(WS, (R0, R4), margin=0.02)
    c, r = WS.regions[R0].center, WS.radii[R0]
    p = np.array(c) + (r + 0.02 + d) * np.array([math.cos(ang), math.sin(ang)])
    (sx, sy), modified = filt.filter_displacement(p, (dx, dy), h)
    q = p + np.array([sx, sy])
    # safe for any displacement length: the new point keeps the margin
    assert math.dist(q, c) >= r + 0.02 - 1e-12
    assert math.dist(q, WS.regions[R4].center) > WS.radii[R4]

    def feasible(v) -> bool:
        gamma = min(1.0, filt.alpha * h)
        for cx, cy, _, big_r in filt._disks:
            n = (p - np.array([cx, cy])) / math.dist(p, (cx, cy))
            if n @ v < -gamma * (math.dist(p, (cx, cy)) - big_r) - 1e-12:
                return False
        nb = (p - np.array(WS.center)) / math.dist(p, WS.center)
        rin = WS.radius - 0.02
        return not nb @ v > gamma * (rin - math.dist(p, WS.center)) + 1e-12

    if feasible(np.array([dx, dy])):
        assert not modified and (sx, sy) == (dx, dy)
    assert feasible(np.array([sx, sy]))
    # no feasible displacement is closer to the nominal one (the QP optimum)
    best = math.hypot(sx - dx, sy - dy)
    for v in samples:
        if feasible(np.array(v)):
            assert math.hypot(v[0] - dx, v[1] - dy) >= best - 1e-9


def test_filter_arguments_are_validated():
    with pytest.raises(ValueError, match="forbidden"):
        SafetyFilter(WS, (99,))
    with pytest.raises(ValueError, match="margin"):
        SafetyFilter(WS, (0,), margin=-1.0)
    with pytest.raises(ValueError, match="alpha"):
        SafetyFilter(WS, (0,), alpha=0.0)


def test_filter_keeps_the_follower_inside_the_workspace():
    filt = SafetyFilter(WS, (), margin=0.02)
    p = np.array(WS.center) + np.array([WS.radius - 0.03, 0.0])
    (sx, sy), modified = filt.filter_displacement(p, (0.2, 0.05), 0.01)
    assert modified
    assert math.dist(p + np.array([sx, sy]), WS.center) < WS.radius


def test_a_caller_that_ignores_the_restarted_law_still_gets_a_safe_run():
    """The world should pass FollowerStep.law back; if it passes the original law again
    after a safety-caused break, the funnel restarts at the period start (reported) instead
    of raising, and the follower still never enters pi_0."""
    pl = np.array((3.2, 1.7))
    pf = pl - np.array(F43.offset)
    f = NavigationField(WS, R4, avoid_set(WS, R4, None), K_CASE)
    t, broken = 0.0, 0
    while not WS.regions[R4].contains(pl):
        u = nav_velocity(f, pl, 1.0, 0.3, dt=DT)
        st_ = integrate_follower(F43, t, DT, pf, pl, u, workspace=WS, forbidden=(R0,))
        broken += st_.barrier_broken
        pl, pf, t = pl + DT * u, st_.position, t + DT
        assert not WS.regions[R0].contains(pf)
    assert broken > 0
    assert F43.holds(t, pl, pf)  # re-converged into the original funnel by the goal
    with pytest.raises(BarrierViolationError):  # without a filter it is an error
        integrate_follower(F43, 0.0, DT, pf + np.array([3.0, 0.0]), pl, (0.0, 0.0))
