"""The funnel with aged leader poses (docs/control.md section 9.12, Theorem S4).

The follower's law is the one every follower runs (:func:`follower_command`), stepped on a
leader pose of random age within the bound and moved forward with the command the
broadcast carries, as :mod:`mascot.field.loop` does; the follower differences its
sightings as :class:`~mascot.control.flows.FormationFlow` does. ``mu/rho`` is recomputed
from the true positions (Eq. (3)-(5) written out).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, target
from hypothesis import strategies as st

from mascot.control.formation import FormationLaw
from mascot.control.pose_age import (
    formation_holdable_aged,
    largest_pose_age,
    prediction_error_bound,
)
from mascot.control.sampled import FollowerMemory, SampledBounds, follower_command


def _clip(u: tuple[float, float], v: float) -> tuple[float, float]:
    n = math.hypot(*u)
    return u if n <= v else (u[0] * v / n, u[1] * v / n)


class _Leader:
    """A leader holding command ``U[j]`` on ``[tau_j, tau_j + dt)``, ``tau_j = j dt - phase``,
    its commands within (A1)-(A2): ``hostile`` ramps along one direction (reversing at the
    speed limit), else random directions of the full change ``delta_L``."""

    def __init__(
        self, bounds: SampledBounds, phase: float, first: int, last: int, seed: int, hostile: bool
    ) -> None:
        rng = np.random.default_rng(seed)
        dt, v, d = bounds.dt, bounds.leader_speed, bounds.leader_change or 0.0
        self.dt, self.phase = dt, phase
        self.pos = {first: (1.0, 2.0)}
        self.cmd: dict[int, tuple[float, float]] = {}
        prev, ang, sign = (0.0, 0.0), rng.uniform(0.0, 2 * math.pi), 1.0
        for j in range(first, last + 1):
            if hostile:
                along = prev[0] * math.cos(ang) + prev[1] * math.sin(ang)
                if math.hypot(*prev) >= 0.999 * v and along * sign > 0:
                    sign = -sign
                a = ang if sign > 0 else ang + math.pi
            else:
                a = rng.uniform(0.0, 2 * math.pi)
            prev = self.cmd[j] = _clip((prev[0] + d * math.cos(a), prev[1] + d * math.sin(a)), v)
            p = self.pos[j]
            self.pos[j + 1] = (p[0] + dt * prev[0], p[1] + dt * prev[1])

    def tau(self, j: int) -> float:
        return j * self.dt - self.phase

    def at(self, t: float) -> tuple[float, float]:
        """The true position at ``t``."""
        j = math.floor((t + self.phase) / self.dt + 1e-9)
        return self.predicted(j, t)

    def predicted(self, j: int, t: float) -> tuple[float, float]:
        """Broadcast ``j`` moved forward to ``t`` with its command (field/loop.py)."""
        h = t - self.tau(j)
        p, u = self.pos[j], self.cmd[j]
        return p[0] + h * u[0], p[1] + h * u[1]


def _run(
    law: FormationLaw,
    bounds: SampledBounds,
    age: float,
    phase: float,
    periods: int,
    seed: int,
    *,
    hostile: bool,
    start_error: tuple[float, float],
    oldest: bool = False,
) -> float:
    """The largest true ``mu/rho`` over ``t_1 .. t_periods`` when the follower senses, at
    each ``t_k = k dt``, a broadcast of random age ``phase + m dt <= age`` (the newest it
    has: never older than the one before), or always the oldest one (``oldest``)."""
    dt = bounds.dt
    deepest = int(math.floor((age - phase) / dt + 1e-9))
    leader = _Leader(bounds, phase, -deepest - 2, periods + 1, seed, hostile)
    rng = np.random.default_rng(seed + 1)
    newest = -(10**9)

    def sensed(k: int) -> tuple[float, float]:
        nonlocal newest
        m = deepest if oldest else int(rng.integers(0, deepest + 1))
        newest = max(k - m, newest)
        assert -1e-12 <= k * dt - leader.tau(newest) <= age + 1e-9
        return leader.predicted(newest, k * dt)

    seen = sensed(-1)  # the sighting before the confirmation (FormationFlow.sight)
    p0 = sensed(0)
    cx, cy = law.offset
    q = (p0[0] - cx - start_error[0], p0[1] - cy - start_error[1])
    cmd = follower_command(law, bounds, 0.0, q, p0, FollowerMemory(seen, -dt, None))
    worst = 0.0
    for k in range(1, periods + 1):
        t = k * dt
        q = (q[0] + dt * cmd.velocity[0], q[1] + dt * cmd.velocity[1])
        p = leader.at(t)
        mu = (p[0] - q[0] - cx) ** 2 + (p[1] - q[1] - cy) ** 2
        worst = max(worst, mu / law.rho(t))
        cmd = follower_command(law, bounds, t, q, sensed(k), cmd.memory)
    return worst


def test_prediction_error_bound_is_the_integral_of_the_command_change() -> None:
    """S(h) = integral_0^h min(delta floor(s / dt), 2 v_L) ds, and 2 v_L (h - dt) with (A1)."""
    dt = 0.01
    assert prediction_error_bound(0.0, dt, 1.0, 0.5) == 0.0
    assert prediction_error_bound(dt, dt, 1.0, 0.5) == 0.0
    assert prediction_error_bound(0.015, dt, 1.0, 0.5) == pytest.approx(0.5 * 0.005)
    assert prediction_error_bound(0.03, dt, 1.0, 0.5) == pytest.approx(3 * 0.5 * dt)
    # the speed bound caps the change at 2 v_L from the fifth period on
    assert prediction_error_bound(0.06, dt, 1.0, 0.5) == pytest.approx(
        dt * (0.5 + 1.0 + 1.5 + 2.0 + 2.0)
    )
    assert prediction_error_bound(0.025, dt, 1.0, None) == pytest.approx(2.0 * 0.015)
    for h in np.linspace(0.0, 0.08, 33):
        s = np.linspace(0.0, h, 20001)[:-1] + h / 40000
        direct = float(np.sum(np.minimum(0.3 * np.floor(s / dt), 2.0)) * h / 20000)
        assert prediction_error_bound(float(h), dt, 1.0, 0.3) == pytest.approx(direct, abs=3e-5)


def test_case_study_funnels_at_their_largest_age_and_beyond() -> None:
    """The case study's formations (docs/control.md 9.12): the check holds up to 11.8 ms
    (just above dt: a pose within one period is exact), and the funnel is held there
    against a hostile leader; at 3 dt the check fails, and so does the funnel."""
    dt = 0.01
    bounds = SampledBounds(dt, 1.0, math.inf, 0.5)
    for name, rho0, rate, offset in (
        ("F24", 6.0, 3.0, (-0.5, 0.0)),
        ("F31", 7.0, 4.0, (0.5, 0.0)),
        ("F43", 7.0, 10.0, (0.3, 0.0)),
    ):
        args = (rho0, 1e-4, rate, 2.0, offset, dt, 1.0)
        kw = {"leader_change": 0.5, "comm_radius": 1.0}
        best = largest_pose_age(*args, **kw, up_to=3 * dt)
        assert 0.0118 <= best <= 0.0119, name
        assert formation_holdable_aged(*args, **kw, max_age=best) is None
        reason = formation_holdable_aged(*args, **kw, max_age=3 * dt)
        assert reason is not None and "can be lost" in reason, name
        law = FormationLaw("L", "F", offset, rho0, 1e-4, rate, 2.0, 0.0)
        start = (0.9, 0.6)
        held = max(
            _run(law, bounds, best, phase, 500, seed, hostile=h, start_error=start, oldest=o)
            for seed, (phase, h, o) in enumerate(
                [(0.0, True, True), (0.0018, True, True), (0.001, False, False), (0.0, True, False)]
            )
        )
        assert held < 1.0, name
        lost = _run(law, bounds, 3 * dt, 0.0, 500, 7, hostile=True, start_error=start, oldest=True)
        assert lost > 1.0, name


aged = st.fixed_dictionaries(
    {
        "rho0": st.floats(0.5, 10.0),
        "rho_inf": st.floats(1e-4, 1e-2),
        "rate": st.floats(0.5, 10.0),
        "gain": st.floats(0.5, 20.0),
        "dt": st.sampled_from([0.005, 0.01, 0.02]),
        "v_l": st.floats(0.1, 1.5),
        "change": st.floats(0.001, 0.5),
        "v_f": st.one_of(st.just(math.inf), st.floats(2.0, 60.0)),
        "share": st.floats(0.0, 1.0),
        "phase": st.floats(0.0, 0.999),
        "start": st.floats(0.0, 1.0),
        "angle": st.floats(0.0, 2 * math.pi),
        "hostile": st.booleans(),
        "oldest": st.booleans(),
        "seed": st.integers(0, 2**16),
    }
)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(aged)
def test_every_formation_the_check_accepts_is_held_with_aged_poses(p: dict) -> None:
    """Random funnels, a random age bound within what the check accepts, random ages of
    each sensed pose within it, random and hostile leaders within (A1)-(A2), random starts
    within ``r + |c|``: the true ``mu/rho`` stays below 1 at every sample."""
    offset, radius, dt = (0.3, -0.2), 1.0, p["dt"]
    args = (p["rho0"], p["rho_inf"], p["rate"], p["gain"], offset, dt, p["v_l"], p["v_f"])
    kw = {"leader_change": p["change"], "comm_radius": radius}
    best = largest_pose_age(*args, **kw, up_to=8 * dt)
    assume(best >= 0.0)
    age = p["share"] * best
    assert formation_holdable_aged(*args, **kw, max_age=age) is None
    phase = p["phase"] * min(age, dt)
    law = FormationLaw("L", "F", offset, p["rho0"], p["rho_inf"], p["rate"], p["gain"], 0.0)
    bounds = SampledBounds(dt, p["v_l"], p["v_f"], p["change"])
    e0 = p["start"] * min(0.999 * math.sqrt(p["rho0"]), radius + math.hypot(*offset))
    start = (e0 * math.cos(p["angle"]), e0 * math.sin(p["angle"]))
    periods = int(min(3.0 / p["rate"] / dt, 900)) + 60
    worst = _run(
        law,
        bounds,
        age,
        phase,
        periods,
        p["seed"],
        hostile=p["hostile"],
        start_error=start,
        oldest=p["oldest"],
    )
    target(worst, label="max mu/rho after t0")
    assert worst < 1.0


def test_within_one_period_the_condition_is_theorem_s2s() -> None:
    """A pose at most one period old is exact (the leader holds the command it broadcast),
    so every formation Theorem S2 accepts passes at ``a = dt``."""
    from mascot.control.sampled import formation_holdable

    for rho0, rate, v_f in ((7.0, 10.0, math.inf), (6.0, 3.0, 4.0), (2.0, 1.0, 3.0)):
        args = (rho0, 1e-4, rate, 2.0, (0.3, 0.0), 0.01, 1.0, v_f)
        kw = {"leader_change": 0.5, "comm_radius": 1.0}
        if formation_holdable(*args, **kw) is None:
            assert formation_holdable_aged(*args, **kw, max_age=0.01) is None


def test_invalid_parameters_are_the_reason() -> None:
    assert "rho_inf" in str(
        formation_holdable_aged(1.0, 2.0, 1.0, 2.0, (0, 0), 0.01, 1.0, max_age=0.01)
    )
    assert "age bound" in str(
        formation_holdable_aged(7.0, 1e-4, 1.0, 2.0, (0, 0), 0.01, 1.0, max_age=math.nan)
    )
