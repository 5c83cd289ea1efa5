"""The follower's formation law as a robot runs it: sampled data, zero-order hold, own sensing.

The paper's law (13) is a continuous-time feedback on the exact relative position. A robot
samples at ``t_k = t_0^f + k dt``, holds its velocity over ``[t_k, t_{k+1})`` (zero-order
hold) and knows its leader only through what it senses within the communication radius
``r`` (Section III-A) and what the leader tells it. This module is the law for that setting;
docs/control.md (section "Sampled-data formation control") derives it.

Assumption on the leader (stated once, used everywhere here)
------------------------------------------------------------
(A1) Zero-order hold and a speed bound: the leader's velocity is constant over each period,
     ``u_i(s) = u_{i,k}`` on ``[t_k, t_{k+1})``, and ``|u_{i,k}| <= v_L`` (its speed limit;
     Lemma 1 gives ``|u| <= speed`` for the navigation law (11)).
(A2) Optional, a bounded change: ``|u_{i,k} - u_{i,k-1}| <= delta_L`` (``leader_change``,
     m/s per period); the leader can make it true by rate-limiting its own command
     (:func:`limit_velocity_change`).
(A3) With (A2), the follower knows ``u_{i,k-1}`` at ``t_k``: the leader broadcasts its
     commanded velocity every period and the message arrives one period late, or, which
     gives the same number under (A1), the follower differences its two last sensed leader
     positions, ``(p_i(t_k) - p_i(t_{k-1})) / dt``; after ``g <= MAX_SIGHTING_GAP`` missed
     sightings, ``(p_i(t_k) - p_i(t_{k-g})) / (g dt)``, the mean of the last ``g``
     commands, within ``delta_L (g + 1) / 2`` of ``u_{i,k}`` under (A2).

The follower predicts the leader's velocity over the coming period as ``u_hat = u_{i,k-1}``
under (A2)-(A3) (else ``u_hat = 0``); the part it cannot predict is bounded by ``w = delta_L``
(``delta_L (g + 1) / 2`` after a gap of ``g`` periods; else ``w = v_L``), so over one
period ``e_{k+1} = e_k - dt (u_j - u_hat) + d_k`` with
``|d_k| <= w dt``.

The law
-------
With ``e_k`` the sensed error (3), ``s_k = sqrt(rho(t_k))``, ``z_k = |e_k| / s_k``::

    u_j = u_hat + (1 - a_k) e_k / dt                      (a_k: contraction over the period)
    a_k = min(exp(-g_k dt), R_k / |e_k|),  g_k = (K/2) eps_k / rho_k  (Eq. (13), (14))
    R_k = zeta_k s_{k+1} - w dt,           zeta_k = max(TARGET_RATIO, z_k (1 - ROUNDING_SHRINK))

``exp(-g dt)`` is the exact zero-order-hold discretisation of ``e' = -g e`` (Eq. (13) with
the gain frozen over the period): unconditionally stable, unlike ``p += dt g e``, and equal to
(13) as ``dt -> 0``. The second term is a discrete-time barrier: the worst-case end error
``a_k |e_k| + w dt`` is at most ``zeta_k s_{k+1}``, so ``mu/rho <= zeta_k^2 < 1`` at the next
sample. It acts only when the prescribed-performance term would not keep the worst case
inside; it is what the barrier-preserving integrator teaches (choose the gain that keeps
the *end* of the step inside the funnel; such a gain always exists), applied to the command.
The correction is clipped to the follower's speed limit ``v_F`` (``|u_j| <= v_F``).
:func:`formation_holdable` checks that neither ``R_k < 0`` nor the clip can occur.

Out of range
------------
When the leader is not sensed the follower uses only its memory: it steers toward the
dead-reckoned leader position ``p_i(t_last) + (t - t_last) u_hat_last`` for at most
``predict_for`` seconds (default :data:`DEFAULT_PREDICT_FOR`), with the same law and guard
(the guard with the (A1) bound), then holds still (velocity 0). It never sees where the
leader went; giving up is left to the protocol's timeout.

Public API
----------
SampledBounds(dt, leader_speed, follower_speed=inf, leader_change=None)
FollowerMemory(leader_position=None, seen_at=None, leader_velocity=None)
FollowerCommand
    ``(velocity, memory, sensed, mu_hat, bound_mu_hat, predicted, saturated,
    safety_override)``.
follower_command(law, bounds, t, p_follower, p_leader, memory, *, leader_velocity=None,
                 safety=None, predict_for=DEFAULT_PREDICT_FOR, guard=True)
formation_holdable(rho0, rho_inf, rate, gain, offset, dt, leader_speed, follower_speed, *,
                   leader_change=None, comm_radius=None) -> str | None
sensed_leader(p_leader, p_follower, comm_radius)
limit_velocity_change(u_new, u_previous, max_change)

All functions are pure and deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..epsilons import TIME_EPS
from .formation import FormationLaw
from .safety import SafetyFilter

__all__ = [
    "SampledBounds",
    "FollowerMemory",
    "FollowerCommand",
    "follower_command",
    "formation_holdable",
    "sensed_leader",
    "limit_velocity_change",
    "TARGET_RATIO",
    "ROUNDING_SHRINK",
    "DEFAULT_PREDICT_FOR",
    "MAX_SIGHTING_GAP",
]

#: ``zeta_bar``: the follower keeps the worst-case error at the next sample within this
#: fraction of the funnel radius ``sqrt(rho)`` (so ``mu/rho <= TARGET_RATIO^2 = 0.9025``);
#: the margin ``1 - 0.9025`` is what rounding, sensing and model error may use.
TARGET_RATIO = 0.95
#: An error that starts above ``TARGET_RATIO`` is made to shrink by at least this relative
#: amount per period, so that ``1 - mu/rho`` never stays below what rounding can reach.
ROUNDING_SHRINK = 1e-9
#: A follower that missed its leader for up to this many periods, one sighting lost (a
#: late or lost pose broadcast in field mode), takes the leader's velocity from the two
#: sightings around the gap, with the (A2) bound scaled to the gap (:func:`_prediction`);
#: after a longer gap it has no estimate in its first period back.
MAX_SIGHTING_GAP = 3
#: How long (s) a follower that no longer senses its leader steers toward its dead-reckoned
#: position before it holds still.
DEFAULT_PREDICT_FOR = 0.5
# Steps of the funnel evaluated explicitly by formation_holdable before its stationary tail.
_MAX_CHECK_STEPS = 2_000_000
# rho_k - rho_inf below this fraction of rho_inf counts as converged (stationary tail).
_CONVERGED = 1e-12


def _finite(name: str, v: float, *, positive: bool = True, allow_inf: bool = False) -> float:
    v = float(v)
    ok = (math.isfinite(v) or (allow_inf and v == math.inf)) and (v > 0 if positive else v >= 0)
    if not ok:
        raise ValueError(f"`{name}` must be {'> 0' if positive else '>= 0'}, got {v!r}")
    return v


@dataclass(frozen=True)
class SampledBounds:
    """What the follower assumes about the period and the two robots' speeds.

    Parameters
    ----------
    dt
        The control period (s), ``controller.dt``.
    leader_speed
        ``v_L``: bound on the leader's speed (m/s), assumption (A1).
    follower_speed
        ``v_F``: the follower's speed limit (m/s); ``inf`` as in the paper.
    leader_change
        ``delta_L``: bound on the change of the leader's velocity between periods (m/s),
        assumption (A2); ``None`` when only (A1) is assumed (no prediction is used).

    Raises
    ------
    ValueError
        If a bound is not positive (``leader_change`` may be 0).
    """

    dt: float
    leader_speed: float
    follower_speed: float = math.inf
    leader_change: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _finite("dt", self.dt))
        object.__setattr__(self, "leader_speed", _finite("leader_speed", self.leader_speed))
        object.__setattr__(
            self, "follower_speed", _finite("follower_speed", self.follower_speed, allow_inf=True)
        )
        if self.leader_change is not None:
            object.__setattr__(
                self,
                "leader_change",
                _finite("leader_change", self.leader_change, positive=False),
            )


@dataclass(frozen=True)
class FollowerMemory:
    """What the follower remembers between periods (all of it sensed or received by it).

    Parameters
    ----------
    leader_position
        The leader's position when it was last sensed, or ``None``.
    seen_at
        When that was (s), or ``None``.
    leader_velocity
        The leader velocity prediction ``u_hat`` in use then (in the first period of a
        formation: the difference of the two last sightings, when there are two), or
        ``None``.
    """

    leader_position: tuple[float, float] | None = None
    seen_at: float | None = None
    leader_velocity: tuple[float, float] | None = None


class FollowerCommand(NamedTuple):
    """The result of :func:`follower_command` for one period."""

    velocity: tuple[float, float]
    """The velocity to hold over ``[t, t + dt)`` (of the robot's control point)."""
    memory: FollowerMemory
    """Pass it to the next call."""
    sensed: bool
    """The leader was sensed this period."""
    mu_hat: float | None
    """``mu/rho`` at ``t`` from the sensed error (``None`` when not sensed)."""
    bound_mu_hat: float | None
    """Guaranteed upper bound on ``mu/rho`` at ``t + dt`` under the assumption (``None``
    when not sensed or when the bound cannot be met this period)."""
    predicted: bool
    """A leader velocity prediction ``u_hat`` (assumption (A3)) was used."""
    saturated: bool
    """The command was clipped to the follower's speed limit."""
    safety_override: bool
    """The safety filter changed the command (the bound is then void: safety wins)."""


def sensed_leader(
    p_leader: Sequence[float], p_follower: Sequence[float], comm_radius: float
) -> tuple[float, float] | None:
    """The observation model of Section III-A: the leader's position if within ``r``.

    Parameters
    ----------
    p_leader, p_follower
        True positions (the world's).
    comm_radius
        ``r`` (m).

    Returns
    -------
    tuple or None
        ``p_leader`` when ``|p_leader - p_follower| <= r``, else ``None``.
    """
    lx, ly = float(p_leader[0]), float(p_leader[1])
    if math.hypot(lx - float(p_follower[0]), ly - float(p_follower[1])) <= comm_radius:
        return lx, ly
    return None


def limit_velocity_change(
    u_new: Sequence[float], u_previous: Sequence[float] | None, max_change: float
) -> tuple[float, float]:
    """The leader's side of assumption (A2): ``u_new`` moved toward ``u_previous`` so that
    ``|u - u_previous| <= max_change``.

    Parameters
    ----------
    u_new
        The velocity the leader's navigation law asks for.
    u_previous
        The velocity it held over the previous period (``None``: no limit, e.g. at start).
    max_change
        ``delta_L`` (m/s per period).

    Returns
    -------
    tuple
        The velocity to hold; its norm is at most ``max(|u_new|, |u_previous|)``.
    """
    nx, ny = float(u_new[0]), float(u_new[1])
    if u_previous is None:
        return nx, ny
    px, py = float(u_previous[0]), float(u_previous[1])
    dx, dy = nx - px, ny - py
    d = math.hypot(dx, dy)
    if d <= max_change:
        return nx, ny
    f = max_change / d
    return px + f * dx, py + f * dy


def _sighting_gap(bounds: SampledBounds, t: float, memory: FollowerMemory) -> int | None:
    """How many periods ago the leader was last sensed (1 to :data:`MAX_SIGHTING_GAP`), or
    ``None``."""
    seen = memory.seen_at
    if memory.leader_position is None or seen is None:
        return None
    g = round((t - seen) / bounds.dt)
    if 1 <= g <= MAX_SIGHTING_GAP and abs(t - g * bounds.dt - seen) <= TIME_EPS:
        return g
    return None


def _prediction(
    bounds: SampledBounds,
    law: FormationLaw,
    t: float,
    p_leader: tuple[float, float],
    memory: FollowerMemory,
    leader_velocity: Sequence[float] | None,
) -> tuple[tuple[float, float], int] | None:
    """``u_hat`` under (A2)-(A3) with the number of periods ``g`` it is taken over, or
    ``None`` (first period, (A1) only, nothing known). From two sightings ``g`` periods
    apart, the mean of the leader's last ``g`` commands: within ``delta_L (g + 1) / 2`` of
    the next one under (A2)."""
    if bounds.leader_change is None or t - law.t0 < 0.5 * bounds.dt:
        return None
    if leader_velocity is not None:
        return (float(leader_velocity[0]), float(leader_velocity[1])), 1
    g = _sighting_gap(bounds, t, memory)
    if g is None:
        return None
    last = memory.leader_position
    assert last is not None
    h = g * bounds.dt
    return ((p_leader[0] - last[0]) / h, (p_leader[1] - last[1]) / h), g


def _clip(vx: float, vy: float, cap: float) -> tuple[float, float, bool]:
    n = math.hypot(vx, vy)
    if n <= cap:
        return vx, vy, False
    f = cap / n
    return vx * f, vy * f, True


def follower_command(
    law: FormationLaw,
    bounds: SampledBounds,
    t: float,
    p_follower: Sequence[float],
    p_leader: Sequence[float] | None,
    memory: FollowerMemory,
    *,
    leader_velocity: Sequence[float] | None = None,
    safety: SafetyFilter | None = None,
    predict_for: float = DEFAULT_PREDICT_FOR,
    guard: bool = True,
) -> FollowerCommand:
    """The follower's velocity for ``[t, t + dt)``: sampled Eq. (13) with a barrier guard.

    Parameters
    ----------
    law
        The confirmed formation (Eq. (3)-(5), (13), (14)).
    bounds
        The period and the speed bounds of the assumption (module docstring).
    t
        The sample time ``t_k`` (s).
    p_follower
        The follower's own position (its control point).
    p_leader
        The leader's position as sensed now, or ``None`` when it is not within ``r``
        (use :func:`sensed_leader`).
    memory
        The previous call's ``memory`` (``FollowerMemory()`` at confirmation).
    leader_velocity
        ``u_{i,k-1}`` from the leader's broadcast, arriving one period late (A3), or
        ``None`` (then the follower differences its own sightings).
    safety
        The follower's safety filter; the displacement ``dt u_j`` is filtered (the
        straight segment then avoids its forbidden disks).
    predict_for
        Out of range: how long (s) to steer toward the dead-reckoned leader.
    guard
        ``False`` gives the plain sampled law ``a_k = exp(-g_k dt)`` (for comparison: it
        carries no guarantee).

    Returns
    -------
    FollowerCommand

    Raises
    ------
    ValueError
        If a position or ``t`` is not finite.
    """
    t = float(t)
    fx, fy = float(p_follower[0]), float(p_follower[1])
    if not all(math.isfinite(v) for v in (t, fx, fy)):
        raise ValueError("`t` and `p_follower` must be finite")
    dt = bounds.dt
    if p_leader is None:
        return _out_of_range(law, bounds, t, fx, fy, memory, safety, predict_for)
    lx, ly = float(p_leader[0]), float(p_leader[1])
    if not (math.isfinite(lx) and math.isfinite(ly)):
        raise ValueError("`p_leader` must be finite")
    pred = _prediction(bounds, law, t, (lx, ly), memory, leader_velocity)
    u_hat = None if pred is None else pred[0]
    if pred is None:
        w, hx, hy = bounds.leader_speed, 0.0, 0.0
    else:
        assert bounds.leader_change is not None
        # a mean over g periods (a sighting missed) is off by up to delta_L (g + 1) / 2
        w, (hx, hy) = bounds.leader_change * (pred[1] + 1) / 2, pred[0]
    cx, cy = law.offset
    ex, ey = lx - fx - cx, ly - fy - cy
    mu = ex * ex + ey * ey
    rho = law.rho(t)
    s1 = math.sqrt(law.rho(t + dt))
    n = math.sqrt(mu)
    z = n / math.sqrt(rho)
    # Eq. (13)-(14) with the gain frozen over the period, discretised exactly
    a = math.exp(-0.5 * law.gain * math.log(rho / (rho - mu)) / rho * dt) if mu < rho else 0.0
    bound: float | None = None
    reach = 0.0
    if guard:
        zeta = max(TARGET_RATIO, min(z, 1.0) * (1.0 - ROUNDING_SHRINK))
        reach = zeta * s1 - w * dt  # R_k: where the nominal end error must be
        if n > 0.0:
            a = min(a, max(reach, 0.0) / n)
        if reach >= 0.0:
            bound = zeta * zeta
    corr = (1.0 - a) / dt
    cxv, cyv = corr * ex, corr * ey
    budget = bounds.follower_speed - math.hypot(hx, hy)
    cxv, cyv, saturated = _clip(cxv, cyv, max(budget, 0.0))
    vx, vy, clipped = _clip(hx + cxv, hy + cyv, bounds.follower_speed)
    if bound is not None and (clipped or (saturated and n - reach > max(budget, 0.0) * dt)):
        bound = None  # the clip removed part of the correction the bound needs
    saturated = saturated or clipped
    vx, vy, override = _filtered(safety, fx, fy, vx, vy, dt)
    if override:
        bound = None
    # what dead reckoning will use if the leader is lost: the prediction, or (in the first
    # period, where the command may not rely on (A2)) the difference of the two last
    # sightings, which is information the follower has
    est = u_hat
    if est is None and bounds.leader_change is not None:
        last, g = memory.leader_position, _sighting_gap(bounds, t, memory)
        if last is not None and g is not None:
            est = ((lx - last[0]) / (g * dt), (ly - last[1]) / (g * dt))
    new_memory = FollowerMemory((lx, ly), t, est)
    return FollowerCommand(
        (vx, vy), new_memory, True, mu / rho, bound, u_hat is not None, saturated, override
    )


def _filtered(
    safety: SafetyFilter | None, fx: float, fy: float, vx: float, vy: float, dt: float
) -> tuple[float, float, bool]:
    if safety is None:
        return vx, vy, False
    (dx, dy), modified = safety.filter_displacement((fx, fy), (vx * dt, vy * dt), dt)
    if not modified:
        return vx, vy, False
    return dx / dt, dy / dt, True


def _out_of_range(
    law: FormationLaw,
    bounds: SampledBounds,
    t: float,
    fx: float,
    fy: float,
    memory: FollowerMemory,
    safety: SafetyFilter | None,
    predict_for: float,
) -> FollowerCommand:
    """The leader is not sensed: steer toward its dead-reckoned position, then hold."""
    last, seen = memory.leader_position, memory.seen_at
    if last is None or seen is None or t - seen > predict_for + TIME_EPS:
        return FollowerCommand((0.0, 0.0), memory, False, None, None, False, False, False)
    ux, uy = memory.leader_velocity if memory.leader_velocity is not None else (0.0, 0.0)
    age = t - seen
    px, py = last[0] + age * ux, last[1] + age * uy
    cx, cy = law.offset
    ex, ey = px - fx - cx, py - fy - cy
    mu = ex * ex + ey * ey
    rho = law.rho(t)
    a = (
        math.exp(-0.5 * law.gain * math.log(rho / (rho - mu)) / rho * bounds.dt)
        if mu < rho
        else 0.0
    )
    # the guard of the sensed case, on the dead-reckoned error, with the (A1) bound: it keeps
    # the predicted error inside the target funnel (no guarantee: the prediction may be off)
    n = math.sqrt(mu)
    z = n / math.sqrt(rho)
    zeta = max(TARGET_RATIO, min(z, 1.0) * (1.0 - ROUNDING_SHRINK))
    reach = zeta * math.sqrt(law.rho(t + bounds.dt)) - bounds.leader_speed * bounds.dt
    if n > 0.0:
        a = min(a, max(reach, 0.0) / n)
    corr = (1.0 - a) / bounds.dt
    budget = bounds.follower_speed - math.hypot(ux, uy)
    cxv, cyv, sat = _clip(corr * ex, corr * ey, max(budget, 0.0))
    vx, vy, clipped = _clip(ux + cxv, uy + cyv, bounds.follower_speed)
    vx, vy, override = _filtered(safety, fx, fy, vx, vy, bounds.dt)
    return FollowerCommand(
        (vx, vy),
        memory,
        False,
        None,
        None,
        memory.leader_velocity is not None,
        sat or clipped,
        override,
    )


# --------------------------------------------------------------------------- the condition


def formation_holdable(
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
) -> str | None:
    """Why :func:`follower_command` cannot hold this formation at every sample, or ``None``.

    Checks the sufficient condition derived in docs/control.md ("Sampled-data formation
    control"): with ``s_k = sqrt(rho(t_0 + k dt))``, per period the unpredicted leader
    motion ``w_k dt`` and the follower's correction budget ``b_k`` (``w_0 = v_L``,
    ``b_0 = v_F``; for ``k >= 1`` ``w = delta_L``, ``b = v_F - v_L`` with a leader change
    bound, else ``w = v_L``, ``b = v_F``),

    (i)  ``TARGET_RATIO s_{k+1} >= w_k dt`` for every k (in the limit:
         ``w dt <= TARGET_RATIO sqrt(rho_inf)``), and
    (ii) ``N_k + w_k dt <= b_k dt`` for every k, where ``N_k = z s_k -
         max(TARGET_RATIO, z (1 - ROUNDING_SHRINK)) s_{k+1}`` with ``z = min(E_k / s_k,
         zeta_max)``, ``E_k = min(E_0 + sum_{m<k} w_m dt, zeta_max s_k)`` the envelope of
         the error, ``E_0`` the largest initial error and ``zeta_max = max(TARGET_RATIO,
         E_0 / s_0)``.

    Under them every admissible start (``mu(t_0) < rho_0``, and ``|e| <= r + |c|`` when
    ``comm_radius`` is given) gives ``mu/rho <= max(TARGET_RATIO, z_0)^2 < 1`` at every
    sample, for every leader motion within the assumption. The gain ``K`` shapes the
    convergence inside the funnel but does not enter the condition (the guard supplies the
    authority near the barrier that a small ``K`` lacks).

    Parameters
    ----------
    rho0, rho_inf, rate
        Eq. (5): ``rho0 > rho_inf > 0``, ``rate > 0``.
    gain
        ``K > 0`` of Eq. (13) (validated only).
    offset
        ``c_ij`` (for the initial error bound ``r + |c|``).
    dt
        The control period (s).
    leader_speed, follower_speed
        ``v_L`` and ``v_F`` (m/s; ``v_F`` may be ``inf``).
    leader_change
        ``delta_L`` of (A2), or ``None`` for (A1) only.
    comm_radius
        ``r``: a confirmed pair is within range, so ``|e(t_0)| <= r + |c|``; ``None``:
        any admissible error.

    Returns
    -------
    str or None
        A one-line reason naming the violated quantity, or ``None`` when holdable.
    """
    try:
        FormationLaw("i", "j", (float(offset[0]), float(offset[1])), rho0, rho_inf, rate, gain, 0.0)
        bounds = SampledBounds(dt, leader_speed, follower_speed, leader_change)
    except ValueError as exc:
        return str(exc)
    dt, v_l, v_f = bounds.dt, bounds.leader_speed, bounds.follower_speed
    s0 = math.sqrt(rho0)
    e0 = s0
    if comm_radius is not None:
        e0 = min(s0, float(comm_radius) + math.hypot(float(offset[0]), float(offset[1])))
    zmax = max(TARGET_RATIO, e0 / s0)
    w1, b1 = (v_l, v_f) if leader_change is None else (float(leader_change), v_f - v_l)
    span = math.log(max((rho0 - rho_inf) / (_CONVERGED * rho_inf), 1.0)) / (rate * dt)
    steps = int(min(max(math.ceil(span), 1), _MAX_CHECK_STEPS)) + 2
    k = np.arange(steps + 1, dtype=float)
    s = np.sqrt((rho0 - rho_inf) * np.exp(-rate * dt * k) + rho_inf)
    s = np.append(s, math.sqrt(rho_inf))  # the stationary tail, s_inf
    w = np.full(len(s) - 1, w1)
    b = np.full(len(s) - 1, b1)
    w[0], b[0] = v_l, v_f
    # (i): the unpredicted motion fits inside the target funnel
    lack = w * dt - TARGET_RATIO * s[1:]
    bad = int(np.argmax(lack > 0)) if np.any(lack > 0) else -1
    if bad >= 0:
        return (
            f"the leader's unpredicted motion {w[bad] * dt:.4g} m per period (at "
            f"{w[bad]:.4g} m/s) exceeds {TARGET_RATIO} sqrt(rho) = "
            f"{TARGET_RATIO * s[bad + 1]:.4g} m at t0 + {(bad + 1) * dt:.4g} s; "
            f"need rho_inf >= {(w[bad] * dt / TARGET_RATIO) ** 2:.4g} or a smaller dt"
            + ("" if leader_change is not None else " (or a leader_change bound)")
        )
    # (ii): the follower can correct fast enough, along the error envelope E_k
    cum = np.concatenate(([0.0], np.cumsum(w * dt)))[: len(s) - 1]
    env = np.minimum(e0 + cum, zmax * s[:-1])
    env[0] = e0
    z = np.minimum(env / s[:-1], zmax)
    need = z * s[:-1] - np.maximum(TARGET_RATIO, z * (1.0 - ROUNDING_SHRINK)) * s[1:]
    short = need + w * dt - b * dt
    if np.any(short > 0):
        j = int(np.argmax(short))
        have = max(float(b[j]), 0.0)
        want = float(need[j] / dt + w[j])
        return (
            f"the follower cannot keep up at t0 + {j * dt:.4g} s: the funnel needs "
            f"{want:.4g} m/s of correction and the follower has {have:.4g} m/s "
            f"(follower_speed {v_f:g} m/s, leader_speed {v_l:g} m/s); raise follower_speed "
            f"to {want + (v_f - have):.4g} m/s or lower rate"
        )
    return None
