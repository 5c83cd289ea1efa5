"""The sampled-data follower law (mascot.control.sampled): the funnel at every sample.

The judge is independent of the module: positions are moved by zero-order hold exactly as a
world does (``p += dt u``) and ``mu/rho`` is recomputed from them with Eq. (3)-(5) written
out here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, target
from hypothesis import strategies as st

from mascot.control.formation import FormationLaw
from mascot.control.sampled import (
    DEFAULT_PREDICT_FOR,
    MAX_SIGHTING_GAP,
    TARGET_RATIO,
    FollowerMemory,
    SampledBounds,
    follower_command,
    formation_holdable,
    limit_velocity_change,
    sensed_leader,
)


def ratio(law: FormationLaw, t: float, pl: np.ndarray, pf: np.ndarray) -> float:
    """mu/rho from Eq. (3)-(5), written out independently of the module."""
    e = pl - pf - np.array(law.offset)
    rho = (law.rho0 - law.rho_inf) * math.exp(-law.rate * (t - law.t0)) + law.rho_inf
    return float(e @ e) / rho


def adversary(
    pl_u_prev: np.ndarray,
    e: np.ndarray,
    u_f: np.ndarray,
    bounds: SampledBounds,
    rng: np.random.Generator,
    hostile: bool,
) -> np.ndarray:
    """A leader velocity within the assumption: hostile ones push the error outward."""
    dt = bounds.dt
    if hostile:
        # the direction that makes |e + dt (u_i - u_f)| largest
        d = e - dt * u_f + dt * pl_u_prev
        d = d / (np.linalg.norm(d) or 1.0)
    else:
        a = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(a), math.sin(a)])
    if bounds.leader_change is None:
        u = bounds.leader_speed * rng.uniform(0.0 if not hostile else 1.0, 1.0) * d
    else:
        u = pl_u_prev + bounds.leader_change * d
    n = float(np.linalg.norm(u))
    if n > bounds.leader_speed:
        u = u * (bounds.leader_speed / n)  # projection onto the ball: keeps |du| <= change
    return u


def run(
    law: FormationLaw,
    bounds: SampledBounds,
    pl: np.ndarray,
    pf: np.ndarray,
    periods: int,
    seed: int,
    *,
    hostile_every: int = 2,
    broadcast: bool = True,
    guard: bool = True,
) -> tuple[float, list[float]]:
    """Run leader and follower by zero-order hold; return max mu/rho after t0 and the list."""
    rng = np.random.default_rng(seed)
    dt = bounds.dt
    mem = FollowerMemory()
    u_l = np.zeros(2)
    u_prev_sent: tuple[float, float] | None = None
    out = [ratio(law, law.t0, pl, pf)]
    for k in range(periods):
        t = law.t0 + k * dt
        cmd = follower_command(
            law,
            bounds,
            t,
            pf,
            pl,
            mem,
            leader_velocity=u_prev_sent if broadcast and k > 0 else None,
            guard=guard,
        )
        mem = cmd.memory
        u_f = np.array(cmd.velocity)
        assert math.hypot(*cmd.velocity) <= bounds.follower_speed * (1 + 1e-12)
        e = pl - pf - np.array(law.offset)
        u_l = adversary(u_l, e, u_f, bounds, rng, hostile=k % hostile_every == 0)
        u_prev_sent = (float(u_l[0]), float(u_l[1]))  # arrives at the next period
        pl = pl + dt * u_l
        pf = pf + dt * u_f
        out.append(ratio(law, t + dt, pl, pf))
    return max(out[1:]), out


funnels = st.fixed_dictionaries(
    {
        "rho0": st.floats(0.5, 12.0),
        "rho_inf": st.floats(1e-4, 1e-2),
        "rate": st.floats(0.3, 10.0),
        "gain": st.floats(0.5, 5.0),
        "dt": st.sampled_from([0.001, 0.005, 0.01]),
        "v_l": st.floats(0.05, 1.5),
        "change": st.one_of(st.none(), st.floats(0.0, 0.5)),
        "v_f": st.one_of(st.just(math.inf), st.floats(1.0, 60.0)),
        "z0": st.floats(0.0, 0.999999),
        "angle": st.floats(0.0, 2 * math.pi),
        "seed": st.integers(0, 2**16),
    }
)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(funnels)
def test_every_holdable_formation_is_held_at_every_sample(p: dict) -> None:
    """Random funnels the condition accepts, random admissible starts, random and hostile
    leader motions within the assumption: mu/rho < 1 (indeed <= max(0.95, z0)^2) at every
    sample."""
    offset = (0.3, -0.2)
    reason = formation_holdable(
        p["rho0"],
        p["rho_inf"],
        p["rate"],
        p["gain"],
        offset,
        p["dt"],
        p["v_l"],
        p["v_f"],
        leader_change=p["change"],
    )
    assume(reason is None)
    law = FormationLaw("i", "j", offset, p["rho0"], p["rho_inf"], p["rate"], p["gain"], 0.0)
    bounds = SampledBounds(p["dt"], p["v_l"], p["v_f"], p["change"])
    e0 = p["z0"] * math.sqrt(p["rho0"]) * np.array([math.cos(p["angle"]), math.sin(p["angle"])])
    pl = np.array([1.0, 2.0])
    pf = pl - np.array(offset) - e0
    assume(ratio(law, 0.0, pl, pf) < 1.0)
    periods = int(min(4.0 / p["rate"] / p["dt"], 1500)) + 50
    worst, _ = run(law, bounds, pl, pf, periods, p["seed"])
    target(worst, label="max mu/rho after t0")
    assert worst < 1.0
    assert worst <= max(TARGET_RATIO, p["z0"]) ** 2 + 1e-9


def test_case_study_funnel_with_a_broadcast_leader() -> None:
    """F43 of the case study (rho0 = 7, rho_inf = 1e-4, rate 10, 1 m/s leader) is holdable
    with a leader change bound of 0.5 m/s per period and held against a hostile leader."""
    assert (
        formation_holdable(7.0, 1e-4, 10.0, 2.0, (0.3, 0.0), 0.01, 1.0, comm_radius=1.0) is not None
    )
    assert (
        formation_holdable(
            7.0, 1e-4, 10.0, 2.0, (0.3, 0.0), 0.01, 1.0, leader_change=0.5, comm_radius=1.0
        )
        is None
    )
    law = FormationLaw("4", "3", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, 0.0)
    bounds = SampledBounds(0.01, 1.0, math.inf, 0.5)
    pl = np.array([2.0, 2.0])
    worst, _ = run(law, bounds, pl, pl - np.array([0.3, 0.0]) - np.array([0.9, 0.6]), 400, 1)
    assert worst <= TARGET_RATIO**2 + 1e-12
    # the same with the prediction made by differencing sightings instead of the broadcast
    worst2, _ = run(
        law, bounds, pl, pl - np.array([0.3, 0.0]) - np.array([0.9, 0.6]), 400, 1, broadcast=False
    )
    assert worst2 == pytest.approx(worst, rel=1e-6)


def test_just_outside_condition_i_the_funnel_is_lost() -> None:
    """Condition (i) is nearly necessary: with the unpredicted leader motion w dt = 1.05
    sqrt(rho_inf), no follower can hold it and a hostile leader breaks mu/rho < 1."""
    dt, v_l = 0.01, 1.0
    rho_inf = (v_l * dt / 1.05) ** 2
    reason = formation_holdable(1.0, rho_inf, 5.0, 2.0, (0.0, 0.0), dt, v_l)
    assert reason is not None and "unpredicted motion" in reason
    law = FormationLaw("i", "j", (0.0, 0.0), 1.0, rho_inf, 5.0, 2.0, 0.0)
    bounds = SampledBounds(dt, v_l)
    pl = np.zeros(2)
    worst, _ = run(law, bounds, pl, pl - np.array([0.1, 0.0]), 600, 2, hostile_every=1)
    assert worst >= 1.0
    # and just inside (w dt = 0.94 sqrt(rho_inf)) it is held against the same leader
    rho_ok = (v_l * dt / 0.94) ** 2
    assert formation_holdable(1.0, rho_ok, 5.0, 2.0, (0.0, 0.0), dt, v_l) is None
    law_ok = FormationLaw("i", "j", (0.0, 0.0), 1.0, rho_ok, 5.0, 2.0, 0.0)
    worst_ok, _ = run(law_ok, bounds, pl, pl - np.array([0.1, 0.0]), 600, 2, hostile_every=1)
    assert worst_ok <= TARGET_RATIO**2 + 1e-12


def test_just_outside_condition_ii_the_follower_falls_out() -> None:
    """Condition (ii): a follower 2 % slower than the funnel needs, starting at the edge of
    the funnel, falls out; at the speed the reason names it is held."""
    dt, v_l = 0.01, 0.5
    args = (4.0, 1e-3, 5.0, 2.0, (0.0, 0.0), dt, v_l)
    needed = None
    for v_f in (1.0, 2.0, 4.0, 8.0, 16.0):
        reason = formation_holdable(*args, v_f)
        if reason is not None:
            needed = float(reason.split("raise follower_speed to ")[1].split(" m/s")[0])
    assert needed is not None
    assert formation_holdable(*args, needed * 1.001) is None
    law = FormationLaw("i", "j", (0.0, 0.0), 4.0, 1e-3, 5.0, 2.0, 0.0)
    pl = np.zeros(2)
    pf = pl - np.array([2.0 * (1 - 1e-9), 0.0])
    slow, _ = run(law, SampledBounds(dt, v_l, 0.98 * needed), pl, pf, 300, 3, hostile_every=1)
    assert slow >= 1.0
    fast, _ = run(law, SampledBounds(dt, v_l, needed * 1.001), pl, pf, 300, 3, hostile_every=1)
    assert fast < 1.0


def test_issue_reproduction_f12_never_reaches_one() -> None:
    """Item 4: offset [0, 0], rho0 = 14, rate 10, gain 2, 3 m apart. The integrator ended a
    period at mu/rho = 1 - 6.7e-16 and the next recomputed exactly 1. The sampled law keeps
    mu/rho <= 0.9025 at every sample, recomputed the way the world does; the plain sampled
    law (13) without the guard leaves the funnel (at rate 10 and rho0 = 14 it would need
    K >= 28.6, docs/control.md section 9.4)."""
    law = FormationLaw("1", "2", (0.0, 0.0), 14.0, 1e-4, 10.0, 2.0, 0.07)
    assert (
        formation_holdable(14.0, 1e-4, 10.0, 2.0, (0.0, 0.0), 0.01, 0.8, leader_change=0.5) is None
    )
    bounds = SampledBounds(0.01, 0.8, math.inf, 0.5)
    pl, pf = np.array([4.0, 1.0]), np.array([1.0, 1.0])
    worst, seq = run(law, bounds, pl, pf, 300, 4, hostile_every=1)
    assert seq[0] == pytest.approx(9.0 / 14.0)
    assert worst <= TARGET_RATIO**2 + 1e-12
    plain, _ = run(law, bounds, pl, pf, 300, 4, hostile_every=1, guard=False)
    assert plain >= 1.0


def test_start_at_the_edge_keeps_away_from_one() -> None:
    """An admissible start with 1 - mu/rho = 1e-15 moves inward: every later sample is
    below its predecessor until the target is reached, none reaches 1."""
    law = FormationLaw("i", "j", (0.0, 0.0), 2.0, 1e-4, 1.0, 2.0, 0.0)
    bounds = SampledBounds(0.01, 0.2, math.inf, 0.1)
    pl = np.array([0.0, 0.0])
    pf = pl - np.array([math.sqrt(2.0 * (1 - 1e-15)), 0.0])
    assert ratio(law, 0.0, pl, pf) < 1.0
    worst, seq = run(law, bounds, pl, pf, 200, 5, hostile_every=1)
    assert worst < 1.0
    assert all(b <= a or b <= TARGET_RATIO**2 + 1e-12 for a, b in zip(seq, seq[1:], strict=False))


def test_out_of_range_command_does_not_depend_on_where_the_leader_went() -> None:
    """Item 3: the follower's input is only what it senses; once the leader is beyond r its
    command is the same wherever the leader is, dead-reckons for predict_for, then holds."""
    law = FormationLaw("i", "j", (0.3, 0.0), 2.0, 1e-3, 2.0, 2.0, 0.0)
    bounds = SampledBounds(0.01, 0.5, 2.0, 0.2)
    r = 1.0

    def episode(escape: np.ndarray) -> list[tuple[float, float]]:
        pl, pf = np.array([0.5, 0.0]), np.array([0.0, 0.0])
        mem = FollowerMemory()
        cmds = []
        for k in range(120):
            t = 0.01 * k
            if k < 20:
                u_l = np.array([0.4, 0.0])
            elif k == 20:
                pl = escape.copy()  # the leader is now far away, somewhere
                u_l = np.zeros(2)
            cmd = follower_command(law, bounds, t, pf, sensed_leader(pl, pf, r), mem)
            if k >= 20:
                assert not cmd.sensed
                cmds.append(cmd.velocity)
            mem = cmd.memory
            pl = pl + 0.01 * u_l
            pf = pf + 0.01 * np.array(cmd.velocity)
        return cmds

    a = episode(np.array([10.0, 10.0]))
    b = episode(np.array([-7.0, 3.0]))
    assert a == b
    held_from = 20 + int(round(DEFAULT_PREDICT_FOR / 0.01)) + 1
    assert all(v == (0.0, 0.0) for v in a[held_from - 20 :])
    assert any(v != (0.0, 0.0) for v in a[: held_from - 21])


def test_never_sensed_holds_still() -> None:
    law = FormationLaw("i", "j", (0.0, 0.0), 1.0, 1e-3, 1.0, 2.0, 0.0)
    cmd = follower_command(law, SampledBounds(0.01, 1.0), 0.0, (0.0, 0.0), None, FollowerMemory())
    assert cmd.velocity == (0.0, 0.0) and not cmd.sensed and cmd.mu_hat is None


def test_outside_the_funnel_it_steers_back_at_full_authority() -> None:
    law = FormationLaw("i", "j", (0.0, 0.0), 1.0, 1e-3, 1.0, 2.0, 0.0)
    bounds = SampledBounds(0.01, 0.5, 3.0)
    cmd = follower_command(law, bounds, 0.0, (0.0, 0.0), (2.0, 0.0), FollowerMemory())
    assert cmd.mu_hat == pytest.approx(4.0)
    assert cmd.velocity == pytest.approx((3.0, 0.0))
    assert cmd.saturated and cmd.bound_mu_hat is None


def test_limit_velocity_change() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, b = rng.normal(size=2), rng.normal(size=2)
        u = limit_velocity_change(a, b, 0.3)
        assert math.dist(u, b) <= 0.3 + 1e-12
        assert math.hypot(*u) <= max(np.linalg.norm(a), np.linalg.norm(b)) + 1e-12
    assert limit_velocity_change((1.0, 2.0), None, 0.0) == (1.0, 2.0)


def test_sensed_leader_is_range_gated() -> None:
    assert sensed_leader((1.0, 0.0), (0.0, 0.0), 1.0) == (1.0, 0.0)
    assert sensed_leader((1.0, 1e-6), (0.0, 0.0), 1.0) is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, "`dt` must be > 0"),
        ({"leader_speed": -1.0}, "`leader_speed` must be > 0"),
        ({"follower_speed": math.nan}, "`follower_speed` must be > 0"),
        ({"leader_change": -0.1}, "`leader_change` must be >= 0"),
    ],
)
def test_bad_bounds_are_named(kwargs: dict, message: str) -> None:
    base = {"dt": 0.01, "leader_speed": 1.0}
    with pytest.raises(ValueError, match=message):
        SampledBounds(**(base | kwargs))
    args = {
        "rho0": 1.0,
        "rho_inf": 1e-3,
        "rate": 1.0,
        "gain": 2.0,
        "offset": (0.0, 0.0),
        "dt": 0.01,
        "leader_speed": 0.1,
    }
    mapping = {"follower_speed": "follower_speed", "leader_change": "leader_change"}
    extra = {mapping.get(k, k): v for k, v in kwargs.items()}
    reason = formation_holdable(**(args | extra))
    assert reason is not None and message.split(" must")[0] in reason


def test_bad_funnel_is_a_reason_not_an_exception() -> None:
    assert "rho_inf" in (formation_holdable(1.0, 2.0, 1.0, 2.0, (0, 0), 0.01, 1.0) or "")
    assert "gain" in (formation_holdable(1.0, 0.1, 1.0, 0.0, (0, 0), 0.01, 1.0) or "")


def test_one_missed_sighting_keeps_the_leader_velocity() -> None:
    """A follower that missed its leader for a period (a lost pose broadcast) takes the
    leader's velocity from the sightings around the gap: it keeps pace, where without an
    estimate it would fall back to (A1) and stand nearly still for that period."""
    law = FormationLaw("4", "3", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, 0.0)
    bounds = SampledBounds(0.01, 1.0, math.inf, 0.5)
    u = (0.6, -0.8)
    t = 1.0
    leader = (2.0, 2.0)
    follower = (leader[0] - 0.3, leader[1])  # on the offset: no error
    gone = (leader[0] - 2 * 0.01 * u[0], leader[1] - 2 * 0.01 * u[1])
    mem = FollowerMemory(gone, t - 0.02, u)  # last sensed two periods ago
    cmd = follower_command(law, bounds, t, follower, leader, mem)
    assert cmd.predicted
    assert cmd.velocity == pytest.approx(u, abs=1e-9)
    assert cmd.memory.leader_velocity == pytest.approx(u, abs=1e-9)
    # a gap longer than MAX_SIGHTING_GAP gives no estimate
    old = FollowerMemory(gone, t - 0.01 * (MAX_SIGHTING_GAP + 1), u)
    assert not follower_command(law, bounds, t, follower, leader, old).predicted
