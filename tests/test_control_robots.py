"""Robot models (mascot.control.robots): the unicycle's control point is a single integrator.

Judges: a classical RK4 integration of the unicycle ODE with small steps (independent of the
closed form), central differences of the control point along the flow, and the
single-integrator update ``q += dt u`` written out here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.control.robots import (
    SingleIntegrator,
    Unicycle,
    displacement_inputs,
    point_velocity,
    robot_model,
    saturate_inputs,
    unicycle_step,
    velocity_inputs,
)

angles = st.floats(-4 * math.pi, 4 * math.pi)
speeds = st.floats(-2.0, 2.0)
omegas = st.floats(-20.0, 20.0)


def rk4(state: tuple[float, float, float], v: float, om: float, dt: float, n: int = 400):
    def f(s: np.ndarray) -> np.ndarray:
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), om])

    s = np.array(state, dtype=float)
    h = dt / n
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


@settings(max_examples=60, deadline=None)
@given(angles, speeds, omegas, st.floats(0.001, 0.5))
def test_exact_step_matches_rk4(th: float, v: float, om: float, dt: float) -> None:
    got = unicycle_step((0.3, -0.2, th), v, om, dt)
    ref = rk4((0.3, -0.2, th), v, om, dt)
    assert np.allclose(got, ref, atol=1e-10)


def test_exact_step_straight_and_tiny_turn_are_continuous() -> None:
    a = unicycle_step((0.0, 0.0, 0.7), 1.0, 0.0, 0.1)
    assert a == pytest.approx((0.1 * math.cos(0.7), 0.1 * math.sin(0.7), 0.7), abs=1e-15)
    b = unicycle_step((0.0, 0.0, 0.7), 1.0, 1e-9, 0.1)
    assert np.allclose(a, b, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(angles, st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(0.01, 0.5))
def test_near_identity_map_and_its_inverse(th: float, ux: float, uy: float, b: float) -> None:
    v, om = velocity_inputs(th, (ux, uy), b)
    assert point_velocity(th, v, om, b) == pytest.approx((ux, uy), abs=1e-12)
    # the control point's velocity along the flow, by central differences
    rob = Unicycle(b)
    h = 1e-6
    qp = rob.control_point(unicycle_step((0.0, 0.0, th), v, om, h))
    qm = rob.control_point(unicycle_step((0.0, 0.0, th), v, om, -h))
    fd = ((qp[0] - qm[0]) / (2 * h), (qp[1] - qm[1]) / (2 * h))
    assert fd == pytest.approx((ux, uy), abs=1e-5)


@settings(max_examples=100, deadline=None)
@given(
    angles,
    st.floats(-3.0, 3.0),
    st.floats(-3.0, 3.0),
    st.floats(0.02, 0.5),
    st.sampled_from([0.001, 0.01, 0.1]),
)
def test_control_point_is_exactly_a_single_integrator(
    th: float, ux: float, uy: float, b: float, dt: float
) -> None:
    """Within the limits, one period of the unicycle moves its control point by dt u."""
    rob = Unicycle(b)
    state = (1.0, 2.0, th)
    q0 = rob.control_point(state)
    res = rob.step(state, (ux, uy), dt)
    assert not res.saturated
    assert res.point == pytest.approx((q0[0] + dt * ux, q0[1] + dt * uy), abs=1e-12)
    assert res.velocity == pytest.approx((ux, uy), abs=1e-9)
    assert abs(res.inputs[1] * dt) <= math.pi + 1e-12
    # the same through the closed form directly
    v, om = displacement_inputs(th, (dt * ux, dt * uy), dt, b)
    assert rob.control_point(unicycle_step(state, v, om, dt)) == pytest.approx(res.point, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(angles, st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(0.05, 0.3))
def test_saturated_step_respects_limits_and_direction(
    th: float, ux: float, uy: float, b: float
) -> None:
    rob = Unicycle(b, max_v=0.5, max_omega=2.0)
    dt = 0.05
    state = (0.0, 0.0, th)
    q0 = rob.control_point(state)
    res = rob.step(state, (ux, uy), dt)
    v, om = res.inputs
    assert abs(v) <= 0.5 + 1e-12 and abs(om) <= 2.0 + 1e-12
    d = np.subtract(res.point, q0)
    want = np.array([ux, uy]) * dt
    # the same direction, not farther
    assert abs(d[0] * want[1] - d[1] * want[0]) <= 1e-9 * (1 + np.linalg.norm(want) ** 2)
    assert d @ want >= -1e-12 and np.linalg.norm(d) <= np.linalg.norm(want) + 1e-12
    if not res.saturated:
        assert d == pytest.approx(want, abs=1e-12)


def test_backward_displacement_beyond_two_offsets_goes_straight_back() -> None:
    v, om = displacement_inputs(0.0, (-0.5, 0.0), 0.1, 0.1)
    assert om == 0.0 and v == pytest.approx(-5.0)
    v, om = displacement_inputs(0.0, (-0.2, 0.1), 0.1, 0.1)  # 2b + d_x = 0
    assert om * 0.1 == pytest.approx(math.pi)


def test_saturate_inputs_scales_uniformly() -> None:
    assert saturate_inputs(2.0, 1.0, 1.0, 10.0) == (1.0, 0.5, 0.5)
    assert saturate_inputs(0.1, -8.0, 1.0, 2.0) == pytest.approx((0.025, -2.0, 0.25))
    assert saturate_inputs(0.1, 0.1, math.inf, math.inf) == (0.1, 0.1, 1.0)


def test_single_integrator() -> None:
    m = SingleIntegrator()
    r = m.step((1.0, 2.0), (3.0, -4.0), 0.01)
    assert r.point == (1.0 + 0.01 * 3.0, 2.0 + 0.01 * -4.0) and not r.saturated
    r = SingleIntegrator(max_speed=1.0).step((0.0, 0.0), (3.0, 4.0), 0.1)
    assert r.saturated and r.velocity == pytest.approx((0.6, 0.8))
    assert m.body_margin() == 0.0 and Unicycle(0.2).body_margin() == 0.2


def test_body_within_offset_of_control_point() -> None:
    rob = Unicycle(0.15)
    for th in np.linspace(-3, 3, 13):
        q = rob.control_point((1.0, 1.0, th))
        assert math.dist(q, (1.0, 1.0)) == pytest.approx(0.15)


@pytest.mark.parametrize(
    ("kind", "params", "message"),
    [
        ("unicycle", {"offset": 0.0}, "`offset` must be finite and > 0"),
        ("unicycle", {"offset": 0.1, "max_v": -1.0}, "`max_v` must be > 0"),
        ("unicycle", {"offset": 0.1, "max_omega": math.nan}, "`max_omega` must be > 0"),
        ("single_integrator", {"max_speed": 0.0}, "`max_speed` must be > 0"),
        ("car", {}, "robot model must be one of single_integrator, unicycle, got 'car'"),
    ],
)
def test_bad_models_are_named(kind: str, params: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        robot_model(kind, **params)


def test_robot_model_builds_both() -> None:
    assert isinstance(robot_model("single_integrator"), SingleIntegrator)
    assert robot_model("unicycle", offset=0.1, max_v=1.0) == Unicycle(0.1, 1.0)


def test_unicycle_follower_holds_the_funnel_like_a_single_integrator() -> None:
    """The sampled follower law on a unicycle's control point: the same samples as the single
    integrator (to rounding), so the funnel guarantee carries over unchanged."""
    from mascot.control.formation import FormationLaw
    from mascot.control.sampled import FollowerMemory, SampledBounds, follower_command

    law = FormationLaw("i", "j", (0.3, 0.0), 2.0, 1e-3, 3.0, 2.0, 0.0)
    bounds = SampledBounds(0.01, 0.5, math.inf, 0.2)
    rob = Unicycle(0.1)
    state: tuple[float, ...] = (0.0, -0.1, math.pi / 2)  # control point at (0, 0)
    q = rob.control_point(state)
    p_si = np.array(q)
    pl = np.array([0.9, 0.4])
    m_u, m_s = FollowerMemory(), FollowerMemory()
    for k in range(300):
        t = 0.01 * k
        u_l = np.array([0.5 * math.cos(0.02 * k), 0.5 * math.sin(0.02 * k)])
        cu = follower_command(law, bounds, t, q, pl, m_u)
        cs = follower_command(law, bounds, t, p_si, pl, m_s)
        m_u, m_s = cu.memory, cs.memory
        res = rob.step(state, cu.velocity, 0.01)
        assert not res.saturated
        state, q = res.state, res.point
        p_si = p_si + 0.01 * np.array(cs.velocity)
        pl = pl + 0.01 * u_l
        assert math.dist(q, p_si) < 1e-9
        assert law.mu_hat(t + 0.01, pl, q) < 1.0
