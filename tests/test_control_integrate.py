"""Lemma 2 and the barrier-preserving integration of the follower
(tests/reference_integrate.py)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings, target
from hypothesis import strategies as st

from mascot.agent.messages import request_body
from mascot.agent.protocol import formation_law
from mascot.control.formation import FormationLaw
from mascot.control.navigation import NavigationField, avoid_set, nav_velocity
from mascot.errors import BarrierViolationError
from mascot.scenario import load_scenario

from .reference_integrate import FollowerStep, integrate_follower

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
SC = load_scenario(CASE)
WS = SC.workspace_geometry()
M = len(WS.regions)
K_CASE = 8.0
DT = 0.01
LAWS = {
    r.name: formation_law(r.from_, r.to, request_body(r, SC.controller.formation_gain), 0.0)
    for r in SC.requests
    if r.kind == "formation"
}
FAST = settings(
    deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)


def free_point(a: float, b: float) -> np.ndarray | None:
    p = np.array(WS.center) + WS.radius * math.sqrt(a) * np.array(
        [math.cos(2 * math.pi * b), math.sin(2 * math.pi * b)]
    )
    d = np.linalg.norm(WS.centers - p, axis=1) - WS.radii
    if float(np.min(d)) <= 1e-3 or WS.radius - math.dist(p, WS.center) <= 1e-3:
        return None
    return p


def lemma2_run(law: FormationLaw, pl, goal: int, e0, *, dt: float = DT, tol: float | None = None):
    """Leader by Eq. (12) (p += dt u), follower by (13) through integrate_follower; checks h_ij
    at every step until the leader reaches its goal. Returns (max mu_hat, time to goal)."""
    pl = np.array(pl, dtype=float)
    pf = pl - np.array(law.offset) - np.array(e0)
    assert law.admissible(pl, pf)
    f = NavigationField(
        WS, goal, avoid_set(WS, goal, WS.region_at(pl), formation_leader=True), K_CASE
    )
    t, h, worst = law.t0, None, law.mu_hat(law.t0, pl, pf)
    kw = {} if tol is None else {"tol": tol}
    while not WS.regions[goal].contains(pl):
        assert t - law.t0 < 20.0, "leader did not reach its goal (Lemma 2: finite T_g)"
        u = nav_velocity(f, pl, SC.controller.speed, SC.controller.slow_radius, dt=dt)
        step = integrate_follower(law, t, dt, pf, pl, u, h_init=h, **kw)
        pl, pf, t, h = pl + dt * u, step.position, t + dt, step.h_next
        assert step.law is law and not step.safety_override and not step.barrier_broken
        assert step.max_mu_hat < 1.0
        assert law.holds(t, pl, pf), f"h_ij false at t = {t}"  # Eq. (6) at every step
        worst = max(worst, step.max_mu_hat)
    return worst, t - law.t0


@settings(FAST, max_examples=60)
@given(
    name=st.sampled_from(sorted(LAWS)),
    a=st.floats(0, 1),
    b=st.floats(0, 1),
    goal=st.integers(0, M - 1),
    r=st.floats(0, 1),
    th=st.floats(0, 2 * math.pi),
)
def test_lemma_2_case_study_formations(name, a, b, goal, r, th):
    """From any start a confirmed formation can have (within the 1 m communication radius,
    so ||e|| <= 1 + ||c||, and mu(t0) < rho(t0)), h_ij holds at every step until the leader
    reaches its goal."""
    law = LAWS[name]
    pl = free_point(a, b)
    assume(pl is not None)
    c = math.hypot(*law.offset)
    mag = min(math.sqrt(0.999 * law.rho0), 1.0 + c) * r
    worst, tg = lemma2_run(law, pl, goal, (mag * math.cos(th), mag * math.sin(th)))
    target(worst, label="max normalised error")
    note(f"{name}: max mu_hat = {worst:.6f}, T_g = {tg:.2f} s")


@pytest.mark.slow
@settings(FAST, max_examples=60)
@given(
    rho0=st.floats(0.2, 10.0),
    rho_inf_frac=st.floats(1e-5, 1e-2),
    rate=st.floats(0.5, 10.0),
    mu_hat0=st.floats(0.0, 0.999),
    th=st.floats(0, 2 * math.pi),
    a=st.floats(0, 1),
    b=st.floats(0, 1),
    goal=st.integers(0, M - 1),
    dt=st.sampled_from([0.01, 0.05]),
)
def test_lemma_2_any_admissible_start(rho0, rho_inf_frac, rate, mu_hat0, th, a, b, goal, dt):
    """Any mu(t0) < rho(t0), any funnel, with the gain rule K >= l rho0 / 20 of
    docs/control.md, and the largest control period the scenario allows."""
    law = FormationLaw(
        "i", "j", (0.3, -0.2), rho0, rho0 * rho_inf_frac, rate, max(2.0, rate * rho0 / 20), 0.0
    )
    pl = free_point(a, b)
    assume(pl is not None)
    mag = math.sqrt(mu_hat0 * rho0)
    worst, _ = lemma2_run(law, pl, goal, (mag * math.cos(th), mag * math.sin(th)), dt=dt)
    target(worst, label="max normalised error")
    note(f"max mu_hat = {worst:.12f}")


def test_lemma_2_report_case_study(record_property, capsys):
    """The maximum normalised error of each case-study formation along a representative
    leader path (reported; Figure 4 shows the same kind of curve)."""
    cases = {  # leader start, goal, initial error (about 1 m, as at a confirmation)
        "F43": ((0.3, 3.5), 3, (-0.7, -0.7)),
        "F24": ((3.8, 0.5), 2, (0.6, 0.7)),
        "F31": ((2.0, 3.5), 5, (-0.7, 0.6)),
    }
    lines = []
    for name, (pl, goal, e0) in cases.items():
        law = LAWS[name]
        goal_ = goal if WS.region_at(pl) != goal else (goal + 1) % M
        worst, tg = lemma2_run(law, pl, goal_, e0)
        assert worst < 1.0
        record_property(f"max_mu_hat_{name}", worst)
        lines.append(
            f"{name}: max mu_hat = {worst:.4f} until the leader reached its goal ({tg:.2f} s)"
        )
    with capsys.disabled():
        print("\n" + "\n".join(lines))


# ----------------------------------------------------------------------------- numerics


def rk4_reference(law: FormationLaw, t0: float, e0, u, t1: float, h: float) -> list[float]:
    """An independent integration of e' = u - (K/2)(eps/rho) e (classical RK4, tiny steps);
    mu_hat sampled every DT."""
    ux, uy = u

    def rhs(t: float, ex: float, ey: float) -> tuple[float, float]:
        rho = law.rho(t)
        mu = ex * ex + ey * ey
        g = 0.5 * law.gain * math.log(rho / (rho - mu)) / rho
        return ux - g * ex, uy - g * ey

    ex, ey = e0
    t = t0
    n_per = round(DT / h)
    out = []
    for _ in range(round((t1 - t0) / DT)):
        for _ in range(n_per):
            k1 = rhs(t, ex, ey)
            k2 = rhs(t + h / 2, ex + h / 2 * k1[0], ey + h / 2 * k1[1])
            k3 = rhs(t + h / 2, ex + h / 2 * k2[0], ey + h / 2 * k2[1])
            k4 = rhs(t + h, ex + h * k3[0], ey + h * k3[1])
            ex += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            ey += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            t += h
        out.append((ex * ex + ey * ey) / law.rho(t))
    return out


@pytest.mark.parametrize(
    "name, e0", [("F31", (0.7, -0.9)), ("F24", (0.9, 0.0)), ("F43", (0.6, -0.8))]
)
def test_accuracy_against_an_independent_rk4_reference(name, e0):
    law = LAWS[name]
    u = (0.6, -0.8)  # a leader moving straight at 1 m/s
    pl, pf = np.zeros(2), -np.array(law.offset) - np.array(e0)
    ref = rk4_reference(law, 0.0, e0, u, 1.0, 2e-5)
    t, h, got, subs = 0.0, None, [], 0
    for _ in ref:
        st_ = integrate_follower(law, t, DT, pf, pl, u, h_init=h)
        pl, pf, t, h = pl + DT * np.array(u), st_.position, t + DT, st_.h_next
        got.append(st_.mu_hat)
        subs += st_.substeps
    err = max(abs(x - y) for x, y in zip(got, ref, strict=True))
    assert err < 2e-3, f"max |mu_hat - reference| = {err:.2e}"
    assert max(ref) > 0.5  # the funnel was pressed against, not a trivial case
    assert subs <= 3 * len(ref)  # and the default tolerance does it in ~1 substep per period


def test_forward_euler_breaks_the_barrier_where_the_integrator_does_not():
    """Why integrate_follower exists: in steady state the gain is ~460 /s, so p += dt * u_j
    at dt = 0.01 overshoots and leaves the funnel within a few periods."""
    law = LAWS["F43"]
    t = 5.0  # rho = rho_inf
    u = np.array([1.0, 0.0])
    e = u / np.linalg.norm(u) * 2.2e-3  # near the steady state of (13)
    pl, pf = np.zeros(2), -np.array(law.offset) - e
    with pytest.raises(BarrierViolationError):
        for _ in range(20):
            uj = law.velocity(t, pl, pf)
            pl, pf, t = pl + DT * u, pf + DT * uj, t + DT
    pl, pf, t = np.zeros(2), -np.array(law.offset) - e, 5.0
    for _ in range(20):
        st_ = integrate_follower(law, t, DT, pf, pl, u)
        pl, pf, t = pl + DT * u, st_.position, t + DT
        assert st_.max_mu_hat < 0.1


@pytest.mark.parametrize("dt", [0.01, 0.05, 0.5])
def test_barrier_kept_whatever_the_step(dt):
    """With step control switched off (tol huge: one substep per period), mu_hat stays < 1
    even while the funnel shrinks fastest (mu_hat(t0) = 0.9, rate 10, K = 2)."""
    law = LAWS["F43"]
    e0 = np.array([-0.6, 0.8]) * math.sqrt(0.9 * law.rho0)
    pl, pf = np.array([0.3, 3.5]), np.array([0.3, 3.5]) - np.array(law.offset) - e0
    u = np.array([0.7, -0.7])
    t = 0.0
    for _ in range(round(2.0 / dt)):
        st_ = integrate_follower(law, t, dt, pf, pl, u, tol=1e9)
        assert st_.substeps == 1
        pl, pf, t = pl + dt * u, st_.position, t + dt
        assert st_.max_mu_hat < 1.0 and law.holds(t, pl, pf)


def test_initial_barrier_violation_is_reported():
    law = LAWS["F43"]
    pl = np.array([1.0, 1.0])
    pf = pl - np.array(law.offset) - np.array([2.7, 0.0])  # mu = 7.29 >= rho0 = 7
    with pytest.raises(
        BarrierViolationError, match=r"formation 4->3: normalised error mu/rho = 1\.04143"
    ):
        integrate_follower(law, 0.0, DT, pf, pl, (0.0, 0.0))


def test_result_shape_and_argument_checks():
    law = LAWS["F24"]
    pl = np.array([2.0, 2.0])
    res = integrate_follower(law, 0.0, DT, pl - np.array(law.offset), pl, (0.0, 0.0))
    assert isinstance(res, FollowerStep)
    p, m = res[:2]
    assert p.shape == (2,) and m == 0.0 and res.mu_hat == 0.0
    with pytest.raises(ValueError, match="dt"):
        integrate_follower(law, 0.0, 0.0, pl, pl, (0.0, 0.0))
    with pytest.raises(ValueError, match="finite"):
        integrate_follower(law, 0.0, DT, pl, pl, (math.nan, 0.0))


@settings(max_examples=800, deadline=None)
@given(
    mu_hat=st.floats(0.0, 1.0, exclude_max=True),
    th=st.floats(0, 2 * math.pi),
    speed=st.floats(0.0, 50.0),
    phi=st.floats(0, 2 * math.pi),
    log_h=st.floats(-7.0, 0.0),
    log_rho=st.floats(-5.0, 1.5),
    shrink=st.floats(0.0, 1.0),
    log_gain=st.floats(-2.0, 3.0),
)
def test_one_step_lands_strictly_inside_the_funnel(
    mu_hat, th, speed, phi, log_h, log_rho, shrink, log_gain
):
    """The invariant behind the scheme, in floating point: from any state inside the funnel,
    any leader velocity, step, funnel shrink and gain, one step ends with |e_n|^2 < rho_n."""
    from .reference_integrate import _implicit_step

    rho = 10.0**log_rho
    rho_n = rho * (1.0 - 0.999999 * shrink)
    h, gain = 10.0**log_h, 10.0**log_gain
    mu = mu_hat * rho
    if not mu < rho:
        return
    ex, ey = math.sqrt(mu) * math.cos(th), math.sqrt(mu) * math.sin(th)
    eps = math.log(rho / (rho - mu))
    res = _implicit_step(
        ex,
        ey,
        speed * math.cos(phi),
        speed * math.sin(phi),
        h,
        rho_n,
        gain,
        eps,
        0.5 * gain * eps / rho,
    )
    if res is None:  # beyond float64: reported as BarrierViolationError by the caller
        return
    nx, ny = res
    assert nx * nx + ny * ny < rho_n
