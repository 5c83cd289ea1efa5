"""Navigation functions, Eq. (10)-(12), the law (11), Lemma 1 (mascot.control.navigation)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from mascot.control.navigation import NavigationField, avoid_set, nav_command, nav_velocity
from mascot.scenario import load_scenario
from mascot.workspace import Region, Workspace

CASE = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"
WS = load_scenario(CASE).workspace_geometry()
M = len(WS.regions)
SPEED, SLOW, DT, HORIZON = 1.0, 0.3, 0.01, 20.0
K_CASE = 8.0  # choose_k(WS), asserted in test_control_k_rule.py

FAST = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])


def free_points(ws: Workspace, clearance: float = 0.0):
    """Points of pi_B outside every region, at least ``clearance`` from all boundaries."""
    unit = st.floats(0.0, 1.0, allow_nan=False)

    def ok(p: tuple[float, float]) -> bool:
        d = np.linalg.norm(ws.centers - np.array(p), axis=1) - ws.radii
        return float(np.min(d)) > clearance and ws.radius - math.dist(p, ws.center) > clearance

    return (
        st.tuples(unit, unit)
        .map(
            lambda ab: (
                ws.center[0] + ws.radius * math.sqrt(ab[0]) * math.cos(2 * math.pi * ab[1]),
                ws.center[1] + ws.radius * math.sqrt(ab[0]) * math.sin(2 * math.pi * ab[1]),
            )
        )
        .filter(ok)
    )


def field(goal: int, k: float = K_CASE, start: int | None = None) -> NavigationField:
    return NavigationField(WS, goal, avoid_set(WS, goal, start), k)


def phi_reference(f: NavigationField, p: np.ndarray) -> float:
    """Eq. (10) written out directly (independent of the module's log-space evaluation)."""
    ws = f.workspace
    gamma = float(np.sum((p - ws.centers[f.goal]) ** 2))
    beta = ws.radius**2 - float(np.sum((p - np.array(ws.center)) ** 2))
    for j in f.avoid:
        beta *= float(np.sum((p - ws.centers[j]) ** 2)) - ws.radii[j] ** 2
    return gamma / (gamma**f.k + beta) ** (1.0 / f.k)


def log_ratio(f: NavigationField, p: np.ndarray) -> float:
    """log(beta / gamma^k): Phi = (1 + beta / gamma^k)^(-1/k) decreases as it grows, so
    -grad Phi is parallel to its gradient; well-conditioned for every k (computed here with a
    direct sum of logs)."""
    ws = f.workspace
    lg = math.log(float(np.sum((p - ws.centers[f.goal]) ** 2)))
    lb = math.log(ws.radius**2 - float(np.sum((p - np.array(ws.center)) ** 2)))
    for j in f.avoid:
        lb += math.log(float(np.sum((p - ws.centers[j]) ** 2)) - ws.radii[j] ** 2)
    return lb - f.k * lg


def fd_grad(fun, p: np.ndarray, h: float) -> np.ndarray:
    return np.array(
        [
            (fun(p + h * e) - fun(p - h * e)) / (2 * h)
            for e in (np.array([1.0, 0]), np.array([0, 1.0]))
        ]
    )


# ----------------------------------------------------------------------------- avoid sets


def test_avoid_sets_of_eq_10_and_12():
    assert avoid_set(WS, 3, 6) == (0, 1, 2, 4, 5)  # Eq. (10): all but start and goal
    assert avoid_set(WS, 3, None) == (0, 1, 2, 4, 5, 6)  # Eq. (12), leader in free space
    assert avoid_set(WS, 3, 6, formation_leader=True) == (0, 1, 2, 4, 5)  # leader inside pi_6
    with pytest.raises(ValueError, match="goal"):
        avoid_set(WS, 7, None)
    with pytest.raises(ValueError, match="start_region"):
        avoid_set(WS, 1, -1)


def test_field_arguments_are_validated():
    with pytest.raises(ValueError, match="k"):
        field(1, k=1.0)
    with pytest.raises(ValueError, match="goal"):
        NavigationField(WS, 1, (0, 1), 4.0)
    with pytest.raises(ValueError, match="duplicates"):
        NavigationField(WS, 1, (0, 0), 4.0)


def test_outside_the_free_space_is_an_error_not_nan():
    f = field(5)
    with pytest.raises(ValueError, match="inside region R0, which this field avoids"):
        f.direction(WS.centers[0])
    with pytest.raises(ValueError, match="outside the workspace"):
        nav_velocity(f, (5.0, 5.0), SPEED, SLOW, dt=DT)
    assert not f.is_free(WS.centers[0]) and f.clearance(WS.centers[0]) < 0
    assert f.phi(WS.centers[5]) == 0.0 and np.all(f.direction(WS.centers[5]) == 0)


def test_a_point_on_an_avoided_disk_boundary_is_outside_the_free_space():
    """On an avoided disk's circle (``beta_j = 0`` exactly) the one-pass evaluation of the
    field cannot divide by ``beta_j``: the clearance is still returned, and it is not
    positive."""
    ws = Workspace((0.0, 0.0), 4.0, (Region("A", (1.0, 0.0), 0.5), Region("B", (-2.0, 0.0), 0.5)))
    f = NavigationField(ws, 1, (0,), 4.0)
    assert f._small is not None
    for p in ((1.5, 0.0), (1.0, -0.5), (0.5, 0.0)):
        dx, dy = p[0] - 1.0, p[1]
        assert dx * dx + dy * dy - 0.25 == 0.0  # exactly on the circle
        assert f.clearance(p) <= 0 and not f.is_free(p)
        with pytest.raises(ValueError, match="inside region A, which this field avoids"):
            f.direction(p)


# ----------------------------------------------------------------------------- gradients


@settings(FAST, max_examples=150)
@given(p=free_points(WS, 0.02), goal=st.integers(0, M - 1), k=st.floats(1.5, 6.0))
def test_phi_and_gradient_match_eq_10_and_finite_differences(p, goal, k):
    f = field(goal, k)
    p = np.array(p)
    assert f.phi(p) == pytest.approx(phi_reference(f, p), rel=1e-12, abs=1e-15)
    g = f.gradient(p)
    fd = fd_grad(f.phi, p, 1e-6)
    note(f"grad={g} fd={fd}")
    assert np.linalg.norm(g - fd) <= 1e-5 * np.linalg.norm(g) + 1e-10


@settings(FAST, max_examples=150)
@given(p=free_points(WS, 0.02), goal=st.integers(0, M - 1), k=st.sampled_from([8.0, 50.0, 400.0]))
def test_direction_matches_finite_differences_at_large_k(p, goal, k):
    f = field(goal, k)
    p = np.array(p)
    d = f.direction(p)
    assert np.linalg.norm(d) == pytest.approx(1.0)
    fd = fd_grad(lambda q: log_ratio(f, q), p, 1e-6)
    assert np.linalg.norm(fd) > 0
    assert np.linalg.norm(d - fd / np.linalg.norm(fd)) < 1e-5
    # the raw gradient has the same direction wherever it does not underflow
    g = f.gradient(p)
    n = math.hypot(*g)  # scaled: squaring a 1e-160 vector would go subnormal
    if n > 1e-290:
        assert np.linalg.norm(d + g / n) < 1e-9


@settings(FAST, max_examples=150)
@given(p=free_points(WS, 0.0), goal=st.integers(0, M - 1), start=st.integers(-1, M - 1))
def test_plain_float_and_array_evaluations_of_the_field_agree(p, goal, start):
    """The few-regions branch of the field (plain floats, as the agent uses every period)
    agrees with the array branch (used for many regions) to rounding, and nav_command is
    nav_velocity with the clearance it used."""
    f = field(goal, start=None if start in (-1, goal) else start)
    assert f._small is not None  # the case study has few enough regions
    arrays = NavigationField(WS, f.goal, f.avoid, f.k)
    object.__setattr__(arrays, "_small", None)
    a, b = f._w(p), arrays._w(p)
    assert a[4] == pytest.approx(b[4], abs=1e-12)
    assert f.clearance(p) == a[4]  # the clearance alone: the same operations, the same value
    if a[4] > 0:
        assert a[:4] == pytest.approx(b[:4], rel=1e-12, abs=1e-12)
        ux, uy, clear = nav_command(f, p, SPEED, SLOW, dt=DT)
        assert clear == f.clearance(p)
        assert (ux, uy) == tuple(nav_velocity(f, p, SPEED, SLOW, dt=DT))


def test_raw_gradient_vanishes_but_direction_does_not():
    """The reason for direction(): at k = 8 the raw gradient is tiny in this geometry and it
    underflows to exactly zero at large k."""
    p = np.array([0.4, 1.2])
    assert np.linalg.norm(field(5, 8.0).gradient(p)) < 1e-5
    assert np.all(field(5, 400.0).gradient(p) == 0.0)
    for k in (8.0, 400.0, 5000.0):
        assert np.linalg.norm(field(5, k).direction(p)) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- the law (11)


def test_speed_profile_keeps_direction_caps_speed_and_slows_down_at_the_goal():
    f = field(5)
    p = np.array([0.9, 1.1])
    u = nav_velocity(f, p, SPEED, SLOW)
    assert np.linalg.norm(u) == pytest.approx(SPEED)
    assert np.allclose(u / np.linalg.norm(u), f.direction(p))
    q = WS.centers[5] + np.array([0.1, 0.05])
    v = nav_velocity(f, q, SPEED, SLOW)
    assert np.linalg.norm(v) == pytest.approx(SPEED * math.hypot(0.1, 0.05) / SLOW)
    # the discrete-time guard: within 2 cm of an obstacle a step uses half the clearance
    r = WS.centers[0] + np.array([WS.radii[0] + 0.004, 0.0])
    w = nav_velocity(f, r, SPEED, SLOW, dt=DT)
    assert DT * np.linalg.norm(w) == pytest.approx(0.5 * f.clearance(r))
    assert np.allclose(w / np.linalg.norm(w), f.direction(r))


def run_to_goal(f: NavigationField, p, start_region: int | None):
    """Discrete-time closed loop p += dt * u (Eq. (1), (11)); checks every step."""
    p = np.array(p, dtype=float)
    goal = WS.regions[f.goal]
    umax = 0.0
    t = 0.0
    while not goal.contains(p):
        assert t < HORIZON, f"goal {goal.name} not reached from the start within {HORIZON} s"
        u = nav_velocity(f, p, SPEED, SLOW, dt=DT)
        umax = max(umax, float(np.linalg.norm(u)))
        p = p + DT * u
        t += DT
        where = WS.region_at(p)
        assert where in (None, f.goal, start_region), f"entered avoided region at {p}"
        assert WS.inside(p)
    return t, umax


@pytest.mark.slow
@settings(FAST, max_examples=60)
@given(p=free_points(WS, 1e-3))
def test_reaches_every_goal_from_free_starts_and_avoids_the_rest(p):
    """Lemma 1 and the navigation property of [24] in the case-study workspace."""
    worst = 0.0
    for g in range(M):
        t, umax = run_to_goal(field(g), p, None)
        assert umax <= SPEED + 1e-12  # Lemma 1: ||u|| bounded
        worst = max(worst, t)
    note(f"slowest goal reached after {worst:.2f} s")


@settings(FAST, max_examples=15)
@given(
    start=st.integers(0, M - 1), goal=st.integers(0, M - 1), a=st.floats(0, 1), b=st.floats(0, 1)
)
def test_reaches_the_goal_from_inside_the_start_region(start, goal, a, b):
    """Eq. (10) with pi_s excluded: the agent leaves its start region for the goal."""
    if start == goal:
        return
    r = WS.radii[start] * 0.95 * math.sqrt(a)
    p = WS.centers[start] + r * np.array([math.cos(2 * math.pi * b), math.sin(2 * math.pi * b)])
    run_to_goal(field(goal, start=start), p, start)
