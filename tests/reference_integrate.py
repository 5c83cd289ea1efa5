"""The tests' continuous-time reference of the follower's closed loop over one control
period, keeping the barrier (Lemma 2, Eq. (13)-(15)).

The robots run the sampled-data law (:mod:`mascot.control.sampled`: the follower's own
command, held over the period); this module integrates the continuous law (13) with the
leader's exact motion instead, so the tests can compare the two and check that the
barrier ``mu_hat < 1`` is a property of the discrete map. It is not part of the library.

The follower's law (13)
is high-gain (``g = (K/2) eps / rho`` reaches ~1e3-1e4 /s as ``rho -> rho_inf = 1e-4``), so
forward Euler at ``dt = 0.01`` s is unstable. With the leader's velocity ``u_i`` held over
the period (Eq. (1): the leader moves ``p_i(s) = p_i(t) + (s - t) u_i``), the formation
error obeys

    e' = u_i - g(e, s) e,     g = (K/2) eps(mu_hat) / rho(s),     mu_hat = |e|^2 / rho(s).

Scheme: **exponential integrator with the trapezoidal gain, implicit in its end value.**
Over a substep ``[s, s + h]`` the gain is frozen at ``g_bar = (g_0 + g_n) / 2``, where
``g_0 = (K/2) eps(s) / rho(s)`` is known and ``g_n = (K/2) eps_n / rho(s + h)`` is the gain
*of the result*, and the linear ODE is solved exactly:

    e_n = exp(-g_bar h) e + h phi_1(g_bar h) u_i,      phi_1(x) = (1 - exp(-x)) / x,

where ``eps_n`` solves ``|e_n(eps_n)|^2 = rho(s + h) (1 - exp(-eps_n))`` (consistency with
Eq. (14)); it is found by safeguarded Newton on a bracket.

Why ``mu_hat < 1`` is kept by the numerics, for *any* step ``h``: at ``eps_n = 0`` the left
side is ``|e_n(g_0/2)|^2 >= 0`` = the right side; as ``eps_n -> inf`` the gain crushes the
error (``e_n -> 0``) while the right side tends to ``rho``. So a root exists, and at it
``mu_hat_n = |e_n|^2 / rho(s + h) = 1 - exp(-eps_n) < 1``. The solver returns the root moved
(by a few ulps at most) to the side where ``|e_n|^2 < rho (1 - exp(-eps_n))`` holds *in
floating point*, so the invariant survives rounding too. The barrier is thus a property of
the discrete map, not of the step size; the step size is chosen for accuracy only, by step
doubling (one step of ``h`` against two of ``h/2``, each barrier-safe; the two half steps
are kept) with the local error measured in units of the funnel (``|de| / sqrt(rho)`` and
``|d mu| / rho``) against ``tol`` (default 1e-3). The scheme is second order (trapezoidal
rule for the integral of the gain); on the case-study formations one substep per 0.01 s
period gives ``mu_hat`` within ~2e-4 of a 1e-7-tolerance reference, while plain Euler at
that period is unstable once ``g dt > 2`` (``g`` ~ 460 /s at ``rho = 1e-4``).

The one thing the scheme cannot do is represent ``1 - mu_hat`` below the float64 resolution
(~1e-16): a funnel that demands it (``eps`` of order ``l rho0 / K`` > ~35, e.g. an initial
error close to ``sqrt(rho0)`` with a fast rate and a small gain) raises
:class:`~mascot.errors.BarrierViolationError` instead of producing NaN. Keep
``K >= l rho0 / 20`` when the initial error may approach ``sqrt(rho0)``.

Safety: with a :class:`~mascot.control.safety.SafetyFilter` the nominal displacement of
each substep is filtered (the follower never enters its forbidden disks); if that pushes
the error out of the funnel the barrier is reported broken and the funnel restarted (the
policy in :mod:`mascot.control.safety`).

Public API
----------
integrate_follower(law, t, dt, p_follower, p_leader, u_leader, *, workspace=None,
                   forbidden=(), margin=0.02, safety=None, keep_inside=True, tol=1e-3,
                   h_init=None) -> FollowerStep
FollowerStep
    ``(position, max_mu_hat, mu_hat, safety_override, barrier_broken, law, substeps,
    h_next)``; a NamedTuple, so ``p, m = step[:2]`` works.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from mascot import defaults
from mascot.control.formation import FormationLaw
from mascot.control.safety import SafetyFilter
from mascot.errors import BarrierViolationError
from mascot.workspace import Workspace

__all__ = ["integrate_follower", "FollowerStep", "DEFAULT_TOL"]

#: Accuracy tolerance of a substep, as a fraction of the funnel radius ``sqrt(rho)``.
DEFAULT_TOL = 1e-3

# --- the stepper (``_implicit_step``, ``_doubling_step``): one barrier-safe substep --------
#: Largest transformed error ``eps_n`` the root bracket may reach; beyond it ``1 - mu_hat``
#: is below float64 resolution and the substep is reported as unrepresentable.
_EPS_LIMIT = 1e6
#: Safeguarded Newton: iteration cap and the relative step / bracket widths that end it.
_NEWTON_ITERATIONS = 100
_NEWTON_XTOL = 1e-14
_BRACKET_RTOL = 1e-15
#: The final move of the root to the barrier-safe side: first relative bump, growth factor.
_BUMP_RTOL = 1e-14
_BUMP_GROWTH = 4.0
#: Below these arguments ``phi_1`` and its derivative use their Taylor series.
_PHI1_SERIES_BELOW = 1e-8
_DPHI1_SERIES_BELOW = 1e-4

# --- the driver (``integrate_follower``): step-size control over the period ---------------
#: Attempts (accepted or rejected substeps) per period before accepting regardless.
_MAX_ATTEMPTS = 100_000
#: Standard controller for a second-order method: ``h *= SAFETY (tol / err)^(1/3)``,
#: clipped to ``[SHRINK_MIN, GROW_MAX]``.
_STEP_SAFETY = 0.9
_STEP_SHRINK_MIN = 0.2
_STEP_GROW_MAX = 5.0
_ERROR_EXPONENT = 1.0 / 3.0
#: Smallest substep, and smallest first substep, as fractions of ``dt``.
_H_MIN_FRACTION = 1e-9
_H_INIT_MIN_FRACTION = 1e-12
#: The period is complete when less than this fraction of ``dt`` is left ...
_END_FRACTION = 1e-12
#: ... and a substep that would leave less than this fraction is stretched to the end.
_SNAP_FRACTION = 1e-9


class FollowerStep(NamedTuple):
    """The result of :func:`integrate_follower` over one control period."""

    position: np.ndarray
    """The follower's position at ``t + dt``, shape ``(2,)``."""
    max_mu_hat: float
    """Largest ``mu_hat`` of the law passed in, over the start and every substep end."""
    mu_hat: float
    """``mu_hat`` at ``t + dt`` with respect to ``law`` below."""
    safety_override: bool
    """The safety filter changed the law's motion in this period."""
    barrier_broken: bool
    """Safety pushed the error out of the funnel (``h_ij`` false); the funnel was restarted."""
    law: FormationLaw
    """The law to use from ``t + dt`` on: the one passed in, or its restart."""
    substeps: int
    """Accepted substeps."""
    h_next: float
    """Suggested first substep for the next period (pass it as ``h_init``)."""


def _phi1(x: float) -> float:
    return -math.expm1(-x) / x if x > _PHI1_SERIES_BELOW else 1.0 - 0.5 * x


def _dphi1(x: float, a: float, p1: float) -> float:
    return (a - p1) / x if x > _DPHI1_SERIES_BELOW else -0.5 + x / 3.0 - x * x / 8.0


def _implicit_step(
    ex: float,
    ey: float,
    ux: float,
    uy: float,
    h: float,
    rho_n: float,
    gain: float,
    eps_guess: float,
    g0: float,
) -> tuple[float, float] | None:
    """Solve the trapezoidal-gain exponential step; ``e_n`` with ``|e_n|^2 < rho_n``, or None
    if the funnel cannot be represented in floating point (eps beyond ``_EPS_LIMIT``).

    The gain over the substep is ``(g0 + g_n) / 2`` with ``g_n = (K/2) eps_n / rho_n`` and
    ``eps_n`` the transformed error of the result."""
    c = 0.5 * gain / rho_n
    half_g0 = 0.5 * g0
    c2 = 0.5 * c

    def f_df(eps: float) -> tuple[float, float, float, float]:
        x = (half_g0 + c2 * eps) * h
        a = math.exp(-x)
        p1 = _phi1(x)
        b = h * p1
        nx, ny = a * ex + b * ux, a * ey + b * uy
        dp = h * h * _dphi1(x, a, p1)
        gx, gy = -h * a * ex + dp * ux, -h * a * ey + dp * uy
        q = math.exp(-eps)
        f = nx * nx + ny * ny - rho_n * (-math.expm1(-eps))
        df = 2.0 * (nx * gx + ny * gy) * c2 - rho_n * q
        return f, df, nx, ny

    f0, _, nx, ny = f_df(0.0)
    if f0 <= 0.0:
        return nx, ny  # e + h u = 0
    lo, hi = 0.0, max(2.0 * eps_guess, 1.0)
    fh, _, hx, hy = f_df(hi)
    while fh >= 0.0:
        lo, hi = hi, 2.0 * hi
        if hi > _EPS_LIMIT:
            return None
        fh, _, hx, hy = f_df(hi)
    x = eps_guess if lo < eps_guess < hi else 0.5 * (lo + hi)
    for _ in range(_NEWTON_ITERATIONS):
        f, df, nx, ny = f_df(x)
        if f < 0.0:
            hi, hx, hy = x, nx, ny
        elif f > 0.0:
            lo = x
        else:
            break
        nxt = x - f / df if df != 0.0 else 0.5 * (lo + hi)
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - x) <= _NEWTON_XTOL * (1.0 + x) or hi - lo <= _BRACKET_RTOL * (1.0 + hi):
            break
        x = nxt
    # return the root, moved minimally to the side where |e_n|^2 < rho_n (1 - exp(-eps))
    # holds in floating point (so mu_hat_n < 1 exactly); hi always satisfies it
    f, _, nx, ny = f_df(x)
    bump = max(abs(x) * _BUMP_RTOL, 1e-300)
    while f >= 0.0 and x + bump < hi:
        f, _, nx, ny = f_df(x + bump)
        bump *= _BUMP_GROWTH
    if f < 0.0:
        return nx, ny
    return hx, hy


def _doubling_step(
    law: FormationLaw,
    ex: float,
    ey: float,
    ux: float,
    uy: float,
    s: float,
    h: float,
    eps: float,
    rho: float,
) -> tuple[float, float, float, float] | None:
    """One substep ``[s, s + h]`` with its local error estimate (the stepper).

    Takes one step of ``h`` and two of ``h / 2`` (each by :func:`_implicit_step`, so each
    keeps ``mu_hat < 1``) and returns ``(enx, eny, err, rho_n)``: the error after the two
    half steps (the more accurate value, the one kept), the local error estimate in funnel
    units ``max(|de| / sqrt(rho_n), |d mu| / rho_n)`` (the method is second order, so it
    scales as ``h^3``) and ``rho(s + h)``. ``None`` if a step cannot be represented in
    float64 (``eps`` beyond ``_EPS_LIMIT``).

    Parameters
    ----------
    law
        The funnel in force.
    ex, ey
        The formation error ``e`` at ``s``.
    ux, uy
        The leader's velocity, held over the period.
    s, h
        Substep start and length (s).
    eps, rho
        ``eps(s)`` of Eq. (14) and ``rho(s)`` of Eq. (5).
    """
    s_n = s + h
    rho_n = law.rho(s_n)
    g0 = 0.5 * law.gain * eps / rho
    full = _implicit_step(ex, ey, ux, uy, h, rho_n, law.gain, eps, g0)
    rho_m = law.rho(s + 0.5 * h)
    half = _implicit_step(ex, ey, ux, uy, 0.5 * h, rho_m, law.gain, eps, g0)
    two = None
    if half is not None:
        mx, my = half
        mmu = mx * mx + my * my
        eps_m = math.log(rho_m / (rho_m - mmu))
        two = _implicit_step(
            mx, my, ux, uy, 0.5 * h, rho_n, law.gain, eps_m, 0.5 * law.gain * eps_m / rho_m
        )
    if full is None or two is None:
        return None
    (fx, fy), (enx, eny) = full, two
    err = max(
        math.hypot(enx - fx, eny - fy) / math.sqrt(rho_n),
        abs(enx * enx + eny * eny - fx * fx - fy * fy) / rho_n,
    )
    return enx, eny, err, rho_n


def _shrunk_step(h: float, h_min: float, tol: float, err: float) -> float:
    """The next try after a rejected substep: ``h SAFETY (tol / err)^(1/3)``, at least
    ``SHRINK_MIN h`` and ``h_min``."""
    return max(h_min, h * max(_STEP_SHRINK_MIN, _STEP_SAFETY * (tol / err) ** _ERROR_EXPONENT))


def _grown_step(h: float, dt: float, h_min: float, tol: float, err: float) -> float:
    """The next substep after an accepted one: ``h SAFETY (tol / err)^(1/3)``, at most
    ``GROW_MAX h`` (exactly that when ``err == 0``), within ``[h_min, dt]``."""
    grow = (
        _STEP_GROW_MAX
        if err == 0.0
        else min(_STEP_GROW_MAX, _STEP_SAFETY * (tol / err) ** _ERROR_EXPONENT)
    )
    return min(dt, max(h_min, h * grow))


def _make_filter(
    safety: SafetyFilter | None,
    workspace: Workspace | None,
    forbidden: Sequence[int],
    margin: float,
    keep_inside: bool,
) -> SafetyFilter | None:
    """The safety filter the caller asked for, or ``None``."""
    if safety is None and workspace is not None and (forbidden or keep_inside):
        return SafetyFilter(workspace, tuple(forbidden), margin, keep_inside=keep_inside)
    return safety


def integrate_follower(
    law: FormationLaw,
    t: float,
    dt: float,
    p_follower: Sequence[float],
    p_leader: Sequence[float],
    u_leader: Sequence[float],
    *,
    workspace: Workspace | None = None,
    forbidden: Sequence[int] = (),
    margin: float = defaults.SAFETY_MARGIN,
    safety: SafetyFilter | None = None,
    keep_inside: bool = True,
    tol: float = DEFAULT_TOL,
    h_init: float | None = None,
) -> FollowerStep:
    """Integrate the follower under Eq. (13) over ``[t, t + dt]`` (module docstring).

    The driver: it chooses the substeps (:func:`_doubling_step` is the stepper), moves the
    leader linearly, applies the safety filter to each substep and restarts the funnel
    when safety breaks it.

    Parameters
    ----------
    law
        The formation (Eq. (3)-(5), (13), (14)).
    t, dt
        Period start and length (s); ``dt > 0``.
    p_follower, p_leader
        Positions at ``t``.
    u_leader
        The leader's velocity, held over the period (the world moves the leader by
        ``dt * u_leader``).
    workspace, forbidden, margin
        Build the follower's :class:`~mascot.control.safety.SafetyFilter` from these
        (``forbidden``: region indices its task forbids; ``margin``:
        ``controller.safety_margin``). Without ``workspace`` no filter is applied.
    safety
        A ready filter instead (takes precedence).
    keep_inside
        With ``workspace``, also keep the follower inside ``pi_B`` (default).
    tol
        Accuracy per substep as a fraction of ``sqrt(rho)``.
    h_init
        First substep to try (e.g. ``h_next`` of the previous period); default ``dt``.

    Returns
    -------
    FollowerStep

    Raises
    ------
    BarrierViolationError
        If ``mu_hat >= 1`` at ``t`` and no safety filter is active (the precondition
        ``mu(t0) < rho(t0)`` of Lemma 2 failed; with a filter the funnel is restarted and
        ``barrier_broken`` reported, which is what happens when a caller does not pass back
        the ``law`` of a result whose barrier was broken), or if the funnel needs
        ``1 - mu_hat`` below what float64 can hold, or if ``mu_hat >= 1`` arises without a
        safety override (not expected: see the module docstring).
    ValueError
        On invalid arguments.
    """
    t = float(t)
    dt = float(dt)
    if not (math.isfinite(t) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"`t` must be finite and `dt` finite and > 0, got t={t!r}, dt={dt!r}")
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"`tol` must be finite and > 0, got {tol!r}")
    filt = _make_filter(safety, workspace, forbidden, margin, keep_inside)
    pfx, pfy = float(p_follower[0]), float(p_follower[1])
    plx0, ply0 = float(p_leader[0]), float(p_leader[1])
    ux, uy = float(u_leader[0]), float(u_leader[1])
    if not all(math.isfinite(v) for v in (pfx, pfy, plx0, ply0, ux, uy)):
        raise ValueError("positions and the leader velocity must be finite")
    cx, cy = law.offset
    cur = law
    ex, ey = plx0 - pfx - cx, ply0 - pfy - cy
    mu = ex * ex + ey * ey
    rho = cur.rho(t)
    max_mu_hat = mu / rho
    override = broken = False
    if not mu < rho:
        if filt is None:
            raise BarrierViolationError(law.leader, law.follower, t, mu / rho)
        # the funnel was broken by the safety filter earlier and the caller passed the old
        # law again (it should pass ``law`` of the previous result): restart it here
        broken = True
        cur = cur.restarted(t, mu)
        rho = cur.rho(t)
    eps = math.log(rho / (rho - mu))
    end = t + dt
    s = t
    h = dt if h_init is None else min(dt, max(float(h_init), _H_INIT_MIN_FRACTION * dt))
    h_min = _H_MIN_FRACTION * dt
    substeps = attempts = 0
    while s < end:
        left = end - s
        if left <= _END_FRACTION * dt:
            break
        if h >= left or left - h <= _SNAP_FRACTION * dt:
            h = left
        attempts += 1
        s_n = s + h
        trial = _doubling_step(cur, ex, ey, ux, uy, s, h, eps, rho)
        if trial is None:
            raise BarrierViolationError(law.leader, law.follower, s_n, 1.0)
        enx, eny, err, rho_n = trial
        # the leader moves linearly, the follower by (13), then the safety filter
        tau = s_n - t
        plx, ply = plx0 + tau * ux, ply0 + tau * uy
        nfx, nfy = plx - cx - enx, ply - cy - eny
        modified = False
        if filt is not None:
            (dx, dy), modified = filt.filter_displacement((pfx, pfy), (nfx - pfx, nfy - pfy), h)
            if modified:
                nfx, nfy = pfx + dx, pfy + dy
        # a filtered substep is accepted as it is: the estimate is that of the law the
        # filter replaced, and the filter is safe for any h
        if not modified and err > tol and h > h_min and attempts < _MAX_ATTEMPTS:
            h = _shrunk_step(h, h_min, tol, err)
            continue
        if modified:
            override = True
            err = 0.0
        pfx, pfy = nfx, nfy
        ex, ey = plx - pfx - cx, ply - pfy - cy
        mu = ex * ex + ey * ey
        if not mu < rho_n:
            if not modified:
                raise BarrierViolationError(law.leader, law.follower, s_n, mu / rho_n)
            broken = True
            cur = cur.restarted(s_n, mu)
            rho_n = cur.rho(s_n)
        max_mu_hat = max(max_mu_hat, mu / law.rho(s_n))
        eps = math.log(rho_n / (rho_n - mu))
        rho = rho_n
        s = s_n
        substeps += 1
        h = _grown_step(h, dt, h_min, tol, err)
    return FollowerStep(
        position=np.array([pfx, pfy]),
        max_mu_hat=max_mu_hat,
        mu_hat=mu / cur.rho(end),
        safety_override=override,
        barrier_broken=broken,
        law=cur,
        substeps=substeps,
        h_next=h,
    )
