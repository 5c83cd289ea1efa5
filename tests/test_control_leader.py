"""The formation leader's field, Eq. (12), and the leader-side inflation
(mascot.control.leader with control.safety.inflate_for_follower), driven with the sampled
follower law of mascot.control.sampled."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mascot.agent.messages import request_body
from mascot.agent.protocol import formation_law
from mascot.control.leader import leader_field
from mascot.control.navigation import avoid_set, nav_velocity
from mascot.control.sampled import FollowerMemory, SampledBounds, follower_command, sensed_leader
from mascot.scenario import load_scenario

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
SC = load_scenario(CASE)
WS = SC.workspace_geometry()
K_CASE = 8.0
DT = 0.01
R0, R3, R4 = WS.index("R0"), WS.index("R3"), WS.index("R4")
F43 = next(
    formation_law(r.from_, r.to, request_body(r, SC.controller.formation_gain), 0.0)
    for r in SC.requests
    if r.name == "F43"
)


def test_eq12_avoid_set_depends_on_where_the_leader_is_at_t0f() -> None:
    """In free space Phi^f avoids every region but the goal; inside pi_s it spares pi_s."""
    free = leader_field(WS, R4, (3.2, 1.7), K_CASE)
    assert free.avoid == tuple(j for j in range(len(WS.regions)) if j != R4)
    inside = leader_field(WS, R4, WS.regions[R3].center, K_CASE)
    assert inside.avoid == avoid_set(WS, R4, R3, formation_leader=True)
    assert R3 not in inside.avoid and R0 in inside.avoid
    in_goal = leader_field(WS, R4, WS.regions[R4].center, K_CASE)
    assert in_goal.avoid == free.avoid


def test_without_follower_regions_the_workspace_is_the_real_one() -> None:
    f = leader_field(WS, R4, (3.2, 1.7), K_CASE)
    assert f.workspace is WS
    g = leader_field(WS, R4, (3.2, 1.7), K_CASE, follower_forbidden=(R4,), offset=(0.3, 0.0))
    assert g.workspace is WS  # the goal is never inflated


def formation_run(inflate: bool) -> dict[str, float | bool]:
    """R3 (G !R0) follows a leader at the F43 offset (0.3, 0) while the leader goes from
    (3.2, 1.7) to pi_4 past pi_0; the follower runs the sampled law on what it senses."""
    pl = np.array([3.2, 1.7])
    pf = pl - np.array(F43.offset)
    fld = leader_field(
        WS,
        R4,
        pl,
        K_CASE,
        follower_forbidden=(R0,) if inflate else (),
        offset=F43.offset,
        margin=0.05,
    )
    bounds = SampledBounds(DT, SC.controller.speed, math.inf, 0.5)
    mem, t = FollowerMemory(), 0.0
    slot_clear = follower_clear = math.inf
    worst = 0.0
    leader_entered = False
    while not WS.regions[R4].contains(pl):
        assert t < 20.0
        cmd = follower_command(F43, bounds, t, pf, sensed_leader(pl, pf, SC.comm_radius), mem)
        mem = cmd.memory
        u = nav_velocity(fld, pl, SC.controller.speed, SC.controller.slow_radius, dt=DT)
        pl = pl + DT * u
        pf = pf + DT * np.array(cmd.velocity)
        t += DT
        worst = max(worst, F43.mu_hat(t, pl, pf))
        slot = pl - np.array(F43.offset)
        slot_clear = min(slot_clear, math.dist(slot, WS.regions[R0].center) - WS.radii[R0])
        follower_clear = min(follower_clear, math.dist(pf, WS.regions[R0].center) - WS.radii[R0])
        leader_entered |= any(WS.regions[j].contains(pl) for j in fld.avoid)
    return {
        "slot_clear": slot_clear,
        "follower_clear": follower_clear,
        "worst": worst,
        "leader_entered": leader_entered,
    }


def test_plain_field_drags_the_follower_into_its_forbidden_region() -> None:
    out = formation_run(inflate=False)
    assert out["slot_clear"] < -0.1  # the slot cuts > 10 cm into pi_0
    assert out["follower_clear"] < 0.0  # and the follower, holding its funnel, enters
    assert out["worst"] < 1.0


def test_inflated_leader_field_keeps_the_follower_out_and_the_funnel() -> None:
    """inflate_for_follower on the leader side: the slot stays > margin away from pi_0, the
    follower never enters it (no safety filter needed) and the funnel holds."""
    out = formation_run(inflate=True)
    assert not out["leader_entered"]
    assert out["slot_clear"] > 0.0
    assert out["follower_clear"] > 0.0
    assert out["worst"] < 1.0


def test_inflation_is_never_over_the_leader() -> None:
    """A leader 10 cm from pi_0 at t0f: pi_0 grows by at most 90 % of that, so the leader
    stays in the free space of its new field."""
    p = np.array(WS.regions[R0].center) + np.array([WS.radii[R0] + 0.1, 0.0])
    fld = leader_field(WS, R4, p, K_CASE, follower_forbidden=(R0,), offset=(0.3, 0.0))
    assert fld.workspace.radii[R0] == pytest.approx(WS.radii[R0] + 0.09)
    nav_velocity(fld, p, 1.0, 0.3, dt=DT)  # inside the free space: no ValueError
