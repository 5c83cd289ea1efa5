"""Prescribed-performance formation control, Eq. (3)-(6), (13), (14)
(mascot.control.formation)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.agent.messages import ServiceRequest, request_body
from mascot.agent.protocol import formation_law
from mascot.control.formation import (
    FormationLaw,
    follower_velocity,
    formation_error,
    normalized_error,
    performance,
    performance_rate,
    proposition_h,
    transformed_error,
)
from mascot.errors import BarrierViolationError, MascotError
from mascot.scenario import load_scenario

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
F43 = FormationLaw("4", "3", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, 0.25, name="F43")


def test_performance_function_eq_5():
    assert performance(0.25, F43) == pytest.approx(7.0)
    assert performance(0.25 + 1.0, F43) == pytest.approx((7.0 - 1e-4) * math.exp(-10.0) + 1e-4)
    assert performance(1e3, F43) == pytest.approx(1e-4)
    ts = np.linspace(0.25, 3.0, 200)
    rho = np.array([F43.rho(t) for t in ts])
    assert np.all(np.diff(rho) < 0) and np.all(rho > F43.rho_inf)
    for t in (0.3, 0.7, 1.9):
        fd = (F43.rho(t + 1e-7) - F43.rho(t - 1e-7)) / 2e-7
        assert performance_rate(t, F43) == pytest.approx(fd, rel=1e-6)


@settings(max_examples=200)
@given(
    pl=st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    e=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    dt=st.floats(0.0, 3.0),
)
def test_errors_eq_3_4_6_14_and_law_13(pl, e, dt):
    pl = np.array(pl)
    pf = pl - np.array(F43.offset) - np.array(e)
    t = F43.t0 + dt
    err = formation_error(pl, pf, F43.offset)
    assert np.allclose(err, e, atol=1e-12)
    mu = float(err @ err)
    rho = F43.rho(t)
    assert F43.mu(pl, pf) == pytest.approx(mu, abs=1e-12)
    assert F43.mu_hat(t, pl, pf) == pytest.approx(normalized_error(mu, rho))
    assert F43.holds(t, pl, pf) == proposition_h(mu, rho) == (F43.mu(pl, pf) < rho)
    if F43.mu(pl, pf) < rho:
        eps = F43.epsilon(t, pl, pf)
        assert eps == pytest.approx(math.log(1.0 / (1.0 - F43.mu(pl, pf) / rho)), rel=1e-9)
        u = follower_velocity(F43, t, pl, pf)
        assert np.allclose(u, 0.5 * F43.gain * eps / rho * F43.error(pl, pf))
    else:
        with pytest.raises(BarrierViolationError):
            F43.velocity(t, pl, pf)


def test_transformed_error_keeps_its_digits_near_the_barrier():
    rho = 7.0
    for gap in (1e-3, 1e-9, 1e-13):
        mu = rho * (1.0 - gap)
        assert transformed_error(mu, rho) == pytest.approx(-math.log(gap), rel=1e-3)


def test_barrier_violation_is_an_error_with_a_clear_message():
    pl = np.array([1.0, 1.0])
    pf = pl - np.array(F43.offset) - np.array([3.0, 0.0])  # mu = 9 > rho0 = 7
    with pytest.raises(BarrierViolationError) as info:
        F43.velocity(0.25, pl, pf)
    err = info.value
    assert isinstance(err, MascotError) and isinstance(err, ArithmeticError)
    assert (err.leader, err.follower, err.t) == ("4", "3", 0.25)
    assert err.mu_hat == pytest.approx(9.0 / 7.0)
    assert str(err) == (
        "formation 4->3: normalised error mu/rho = 1.28571 reached 1 at t = 0.2500 s "
        "(Eq. (14) undefined); reduce the control period"
    )
    with pytest.raises(BarrierViolationError, match=r"mu/rho = 1 reached 1"):
        transformed_error(2.0, 2.0, leader="a", follower="b", t=1.0)


def test_no_nan_anywhere_at_or_beyond_the_barrier():
    for mu in (7.0, 7.0 + 1e-15, 100.0, math.inf):
        with pytest.raises(BarrierViolationError):
            transformed_error(mu, 7.0)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"rho_inf": 7.0}, "rho_inf"),
        ({"rho0": -1.0}, "rho0"),
        ({"rate": 0.0}, "rate"),
        ({"gain": math.nan}, "gain"),
        ({"offset": (0.0, math.inf)}, "offset"),
        ({"t0": math.nan}, "t0"),
    ],
)
def test_law_parameters_are_validated(kwargs, fragment):
    base = dict(
        leader="4",
        follower="3",
        offset=(0.3, 0.0),
        rho0=7.0,
        rho_inf=1e-4,
        rate=10.0,
        gain=2.0,
        t0=0.0,
    )
    base.update(kwargs)
    with pytest.raises(ValueError, match=fragment):
        FormationLaw(**base)


def test_law_from_the_case_study_requests():
    sc = load_scenario(CASE)
    laws = {
        r.name: formation_law(r.from_, r.to, request_body(r, sc.controller.formation_gain), 1.5)
        for r in sc.requests
        if r.kind == "formation"
    }
    assert set(laws) == {"F24", "F31", "F43"}
    f43 = laws["F43"]
    assert (f43.leader, f43.follower, f43.offset) == ("4", "3", (0.3, 0.0))
    assert (f43.rho0, f43.rho_inf, f43.rate, f43.gain, f43.t0) == (7.0, 1e-4, 10.0, 2.0, 1.5)
    service = next(r for r in sc.requests if r.kind == "service")
    assert isinstance(request_body(service, sc.controller.formation_gain), ServiceRequest)


def test_admissible_and_restarted():
    pl = np.array([1.0, 1.0])
    pf = pl - np.array(F43.offset) - np.array([2.0, 1.0])  # mu = 5 < 7
    assert F43.admissible(pl, pf)
    law = F43.restarted(2.0, 0.04)
    assert (law.t0, law.rho0) == (2.0, pytest.approx(0.08))
    assert (law.rho_inf, law.rate, law.gain, law.offset) == (
        F43.rho_inf,
        F43.rate,
        F43.gain,
        F43.offset,
    )
    assert F43.restarted(2.0, 1e-6).rho0 == 2 * F43.rho_inf
