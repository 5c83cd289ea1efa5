"""The sampled-data funnel condition when the follower senses its leader through an aged
broadcast (field mode): docs/control.md section 9.12.

In field mode a follower knows its leader only through the newest pose the leader
broadcast, used while it is at most ``a`` seconds old (the age bound) and moved forward to
the period's time with the velocity command the broadcast carries
(:mod:`mascot.field.loop`). The law it runs is unchanged
(:func:`mascot.control.sampled.follower_command`); what changes is that the leader's
position it senses is off by the leader's change of command within the age. This module
bounds that error and extends Theorem S2 of docs/control.md (section 9.4) to it.

The prediction error (Eq. (S3) of docs/control.md)
-------------------------------------------------
A broadcast stamped ``tau`` carries the leader's position and the command ``u(tau)`` it
holds from ``tau`` for one period; the leader's commands change by at most ``delta_L`` a
period (A2) and any two differ by at most ``2 v_L`` (A1). The pose predicted ``h`` seconds
ahead, ``p(tau) + h u(tau)``, is therefore off by at most::

    S(h) = integral_0^h min(delta_L floor(s / dt), 2 v_L) ds        (S(h) = 0 for h <= dt)

The prediction removes the leader's whole motion over the first period (up to ``v_L h``
without it); what it leaves is the change of the command within the age.

The condition (Theorem S4 of docs/control.md)
---------------------------------------------
With the sensed error ``e_hat_k`` and ``S = S(a)``, one period of the law gives
``e_hat_{k+1} = a_k e_hat_k + pi_k`` with ``|pi_k| <= W_k dt``: ``W_0 dt = v_L dt + 2 S`` (no
prediction in the first period), ``W dt = w dt + 4 S`` after it (the follower differences
its aged sightings), where ``w`` is what the law's guard assumes (``delta_L``, or ``v_L``
with (A1) only). The envelope ``Z_k >= |e_hat_k| / s_k`` follows::

    Z_{k+1} s_{k+1} = min( Z_0 s_0 + sum_{m<=k} W_m dt,
                           min((zeta(Z_k) s_{k+1} - w_k dt)^+, C_k(Z_k)) + W_k dt )
    C_k(Z) = max( s_k max_{z <= Z} z (1 - z^2)^beta_k,  Z s_k - b_k dt ),  beta_k = K dt / (2 rho_k)

(the first term is the sampled Eq. (13), the second the clip to the follower's budget
``b_k``, present only for a finite ``v_F``), and the funnel holds when, for every ``k >= 1``,

    (S4)  Z_k s_k + S < s_k                       (so mu/rho < 1 for the true error)

and the guard's correction fits the budget: ``Z_k s_k - (zeta(Z_k) s_{k+1} - w_k dt)^+ <=
b_k dt`` with ``b_0 = v_F``, ``b = v_F - v_L - 2 S / dt``. :func:`formation_holdable_aged`
evaluates it; with ``a <= dt`` (``S = 0``) it holds whenever Theorem S2 does.

Public API
----------
prediction_error_bound(age, dt, leader_speed, leader_change) -> float
formation_holdable_aged(rho0, rho_inf, rate, gain, offset, dt, leader_speed,
                        follower_speed, *, leader_change, comm_radius, max_age) -> str | None
largest_pose_age(rho0, rho_inf, rate, gain, offset, dt, leader_speed, follower_speed, *,
                 leader_change, comm_radius, up_to) -> float

All functions are pure and deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .formation import FormationLaw
from .sampled import ROUNDING_SHRINK, TARGET_RATIO, SampledBounds

__all__ = ["prediction_error_bound", "formation_holdable_aged", "largest_pose_age"]

# Periods evaluated one by one before the stationary tail (rho within _CONVERGED of rho_inf).
_MAX_STEPS = 200_000
_CONVERGED = 1e-12
# Iterations of the stationary map before its invariance is tested instead.
_TAIL_STEPS = 20_000
# Bisection steps of largest_pose_age (relative resolution 2**-30 of the interval).
_BISECT = 30


def prediction_error_bound(
    age: float, dt: float, leader_speed: float, leader_change: float | None
) -> float:
    """``S(h)``: how far a leader pose ``age`` seconds old, moved forward with the command
    it carries, can be from the leader (Eq. (S3) of docs/control.md).

    Parameters
    ----------
    age
        ``h`` (s); a negative age counts as 0.
    dt
        The control period (s).
    leader_speed
        ``v_L`` (m/s), assumption (A1).
    leader_change
        ``delta_L`` (m/s per period), assumption (A2); ``None``: only (A1), the command
        may change by up to ``2 v_L`` after one period.

    Returns
    -------
    float
        ``integral_0^h min(delta_L floor(s / dt), 2 v_L) ds`` (m).
    """
    h = max(float(age), 0.0)
    cap = 2.0 * float(leader_speed)
    if leader_change is None:
        return cap * max(h - dt, 0.0)
    step = float(leader_change)
    if step == 0.0 or h <= dt:
        return 0.0
    m = int(math.floor(h / dt + 1e-9))
    rest = max(h - m * dt, 0.0)
    # periods j = 1 .. m-1 contribute dt min(j delta, cap), the part of period m the rest
    full = m - 1
    ramp = min(full, int(math.floor(cap / step)))
    total = step * dt * ramp * (ramp + 1) / 2.0 + cap * dt * max(full - ramp, 0)
    return total + min(m * step, cap) * rest


def _peak(z: float, beta: float) -> float:
    """``max_{0 <= x <= z} x (1 - x^2)^beta`` (the contraction of the sampled Eq. (13))."""
    z = min(z, 1.0)
    zc = 1.0 / math.sqrt(1.0 + 2.0 * beta)
    x = min(z, zc)
    return x * (1.0 - x * x) ** beta


class _Stage:
    """The per-period quantities of the recursion of Theorem S4."""

    def __init__(
        self, dt: float, v_l: float, v_f: float, w1: float, b1: float, spread: float
    ) -> None:
        self.dt, self.v_l, self.v_f, self.w1, self.b1, self.spread = dt, v_l, v_f, w1, b1, spread

    def growth(self, k: int) -> float:
        """``W_k dt``: the most the sensed error can grow in period ``k``."""
        if k == 0:
            return self.v_l * self.dt + 2.0 * self.spread
        return self.w1 * self.dt + 4.0 * self.spread

    def step(
        self, k: int, z: float, s: float, s1: float, rho: float, gain: float
    ) -> tuple[float, float, float]:
        """``(Z_{k+1} s_{k+1} by the one-period map, the correction the guard needs, the
        budget)`` (speeds in m/s)."""
        dt = self.dt
        w, b = (self.v_l, self.v_f) if k == 0 else (self.w1, self.b1)
        zeta = max(TARGET_RATIO, min(z, 1.0) * (1.0 - ROUNDING_SHRINK))
        reach = max(zeta * s1 - w * dt, 0.0)
        nominal = s * _peak(z, gain * dt / (2.0 * rho))
        need = (z * s - reach) / dt
        if math.isfinite(self.v_f):
            nominal = max(nominal, z * s - max(b, 0.0) * dt)
        return min(reach, nominal) + self.growth(k), need, max(b, 0.0)


def formation_holdable_aged(
    rho0: float,
    rho_inf: float,
    rate: float,
    gain: float,
    offset: Sequence[float],
    dt: float,
    leader_speed: float,
    follower_speed: float = math.inf,
    *,
    leader_change: float | None = None,
    comm_radius: float | None = None,
    max_age: float,
) -> str | None:
    """Why the follower cannot hold this formation when it senses its leader through
    broadcasts up to ``max_age`` old, or ``None`` (Theorem S4 of docs/control.md).

    The recursion of the module docstring is evaluated on every period until
    ``rho_k - rho_inf < 1e-12 rho_inf``, then on the stationary map until it settles (or,
    failing that, its invariance below the bound (S4) is tested).

    Parameters
    ----------
    rho0, rho_inf, rate
        Eq. (5).
    gain
        ``K`` of Eq. (13): the contraction of the sampled law absorbs the sensing error.
    offset
        ``c_ij`` (the initial error bound ``r + |c|``).
    dt
        The control period (s).
    leader_speed, follower_speed
        ``v_L`` and ``v_F`` (m/s; ``v_F`` may be ``inf``).
    leader_change
        ``delta_L`` of (A2), or ``None`` for (A1) only.
    comm_radius
        ``r`` (the confirmed pair is within range of each other's sensed pose);
        ``None``: any admissible start.
    max_age
        ``a``: the age bound of a neighbour's pose (s).

    Returns
    -------
    str or None
        A one-line reason with the numbers, or ``None`` when the funnel holds.
    """
    try:
        FormationLaw("i", "j", (float(offset[0]), float(offset[1])), rho0, rho_inf, rate, gain, 0.0)
        bounds = SampledBounds(dt, leader_speed, follower_speed, leader_change)
    except ValueError as exc:
        return str(exc)
    if not (math.isfinite(max_age) and max_age >= 0.0):
        return f"the age bound must be finite and >= 0, got {max_age!r}"
    dt, v_l, v_f = bounds.dt, bounds.leader_speed, bounds.follower_speed
    spread = prediction_error_bound(max_age, dt, v_l, leader_change)
    w1, b1 = (v_l, v_f) if leader_change is None else (float(leader_change), v_f - v_l)
    if leader_change is not None:
        b1 -= 2.0 * spread / dt
    stage = _Stage(dt, v_l, v_f, w1, b1, spread)
    s0 = math.sqrt(rho0)
    e0 = s0 if comm_radius is None else min(s0, float(comm_radius) + math.hypot(*offset))
    envelope, z = e0, e0 / s0
    where = f"with leader poses up to {max_age:.4g} s old (prediction error up to {spread:.3g} m)"

    def s_of(k: int) -> float:
        return math.sqrt((rho0 - rho_inf) * math.exp(-rate * dt * k) + rho_inf)

    span = math.log(max((rho0 - rho_inf) / (_CONVERGED * rho_inf), 1.0)) / (rate * dt)
    steps = int(min(max(math.ceil(span), 1), _MAX_STEPS)) + 1
    s = s0
    for k in range(steps):
        s1 = s_of(k + 1)
        nxt, need, have = stage.step(k, z, s, s1, s * s, gain)
        if need > have:
            return (
                f"the follower cannot keep up at t0 + {k * dt:.4g} s {where}: the guard needs "
                f"{need:.4g} m/s of correction and the follower has {have:.4g} m/s"
            )
        envelope += stage.growth(k)
        z = min(nxt, envelope) / s1
        if z * s1 + spread >= s1:
            return _lost(k + 1, dt, z, s1, spread, where)
        s = s1
    # the stationary tail: rho = rho_inf from here on, the map no longer changes
    s = math.sqrt(rho_inf)
    top = (1.0 - spread / s) * (1.0 - 1e-9)  # the largest Z that (S4) allows
    for _ in range(_TAIL_STEPS):
        nxt, need, have = stage.step(1, z, s, s, rho_inf, gain)
        if need > have:
            return (
                f"the follower cannot keep up once the funnel has converged {where}: the "
                f"guard needs {need:.4g} m/s of correction and the follower has {have:.4g} m/s"
            )
        new = nxt / s
        if new * s + spread >= s:
            return _lost(None, dt, new, s, spread, where)
        if abs(new - z) <= 1e-12 and _invariant(stage, min(new + 1e-9, top), s, rho_inf, gain):
            return None
        z = new
    # not settled: the level just below the bound must be invariant under the map
    if _invariant(stage, top, s, rho_inf, gain):
        return None
    return _lost(None, dt, top, s, spread, where)


def _invariant(stage: _Stage, level: float, s: float, rho_inf: float, gain: float) -> bool:
    """The stationary map keeps every ``Z <= level`` at or below ``level`` with the budget
    sufficing (the map and the correction it needs are nondecreasing in ``Z``)."""
    nxt, need, have = stage.step(1, level, s, s, rho_inf, gain)
    return need <= have and nxt / s <= level


def _lost(k: int | None, dt: float, z: float, s: float, spread: float, where: str) -> str:
    at = "once the funnel has converged" if k is None else f"at t0 + {k * dt:.4g} s"
    ratio = ((z * s + spread) / s) ** 2
    return (
        f"the funnel can be lost {at} {where}: the error may reach mu/rho = {ratio:.4g}; "
        f"need a smaller age bound, a smaller leader_change or a larger rho_inf"
    )


def largest_pose_age(
    rho0: float,
    rho_inf: float,
    rate: float,
    gain: float,
    offset: Sequence[float],
    dt: float,
    leader_speed: float,
    follower_speed: float = math.inf,
    *,
    leader_change: float | None = None,
    comm_radius: float | None = None,
    up_to: float,
) -> float:
    """The largest age bound in ``[0, up_to]`` for which
    :func:`formation_holdable_aged` holds (to ``2**-30 up_to``; ``-1.0`` if none).

    Parameters
    ----------
    rho0, rho_inf, rate, gain, offset, dt, leader_speed, follower_speed, leader_change, comm_radius
        As for :func:`formation_holdable_aged`.
    up_to
        The largest age considered (s).

    Returns
    -------
    float
        The age (s); the condition holds for every age up to it (``S`` grows with the age).
    """

    def holds(age: float) -> bool:
        return (
            formation_holdable_aged(
                rho0,
                rho_inf,
                rate,
                gain,
                offset,
                dt,
                leader_speed,
                follower_speed,
                leader_change=leader_change,
                comm_radius=comm_radius,
                max_age=age,
            )
            is None
        )

    if holds(up_to):
        return float(up_to)
    if not holds(0.0):
        return -1.0
    lo, hi = 0.0, float(up_to)
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        if holds(mid):
            lo = mid
        else:
            hi = mid
    return lo
