"""Robot models: how a commanded control-point velocity moves a robot over one period.

The paper's agents are single integrators, ``p' = u`` (Eq. (1)). A differential-drive robot
is a unicycle with state ``(x, y, theta)`` and inputs ``(v, omega)``::

    x' = v cos(theta),   y' = v sin(theta),   theta' = omega.

It is driven through the **control point** at a fixed distance ``b > 0`` ahead of the axle,
``q = (x, y) + b (cos theta, sin theta)``, whose velocity is

    q' = [[cos theta, -b sin theta], [sin theta, b cos theta]] [v, omega]^T      (near-identity)

a matrix of determinant ``b != 0``; so any desired ``q'`` is produced by exactly one
``(v, omega)`` and the control point *is* a single integrator: the navigation law (11) and
the formation laws apply to ``q`` unchanged.

Sampled data. A robot holds ``(v, omega)`` over a period ``dt``; then the heading turns
during the period and the continuous-time inverse no longer moves ``q`` by exactly
``dt q'``. :func:`displacement_inputs` solves the held-input problem in closed form instead:
with ``h = omega dt / 2`` and the body-frame displacement ``(d_x, d_y)`` (the displacement
rotated by ``-theta``), the exact step of the unicycle (:func:`unicycle_step`) moves the
control point by ``R(theta + h) [v dt sinc(h), 2 b sin(h)]^T``, which equals the desired
displacement exactly when

    tan(h) = d_y / (2 b + d_x),   v = (cos(h) d_x + sin(h) d_y) / (dt sinc(h)),

taking the root with ``|h| <= pi/2`` (the least turn). So a unicycle through
:meth:`Unicycle.step` is, at the samples, *exactly* the single integrator ``q += dt u`` as
long as its limits are not active. When ``|v| > v_max`` or ``|omega| > omega_max`` the
displacement is scaled by the largest ``sigma`` in ``[0, 1]`` that respects both (found by
bisection): the control point moves in the commanded direction, less far.

Regions and ranges refer to the robot's body (its axle point ``(x, y)``), which lies within
``b`` of the control point: a control point kept out of a region inflated by ``b`` keeps
the body out of the region, one kept inside a goal region shrunk by ``b`` keeps the body
inside, and two bodies are within ``|q_i - q_j| + b_i + b_j`` of each other
(:meth:`Unicycle.body_margin`).

Public API
----------
SingleIntegrator(max_speed=inf), Unicycle(offset, max_v=inf, max_omega=inf)
    ``control_point(state)``, ``step(state, u, dt) -> RobotStep``, ``body_margin()``.
RobotStep
    ``(state, point, velocity, inputs, saturated)``.
robot_model(kind, **params)
    ``"single_integrator"`` or ``"unicycle"``.
inflate_regions(workspace, margin)
    Every region grown by ``margin`` (the body margin of a unicycle), capped by the room.
unicycle_step(state, v, omega, dt)
    The exact flow with held inputs.
point_velocity(theta, v, omega, offset), velocity_inputs(theta, u, offset)
    The near-identity map and its inverse (continuous time).
saturate_inputs(v, omega, max_v, max_omega)
    Uniform scaling into the limits.
displacement_inputs(theta, dq, dt, offset)
    The exact sampled-data inverse.

All functions are pure and deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from ..workspace import Region, Workspace

__all__ = [
    "SingleIntegrator",
    "Unicycle",
    "RobotStep",
    "robot_model",
    "unicycle_step",
    "point_velocity",
    "velocity_inputs",
    "saturate_inputs",
    "displacement_inputs",
    "ROBOT_KINDS",
    "inflate_regions",
]

#: The robot models a scenario may name.
ROBOT_KINDS = ("single_integrator", "unicycle")
# Below this |x| sinc(x) = sin(x)/x uses its Taylor series (relative error < 1e-17).
_SINC_SERIES_BELOW = 1e-4
# Bisection steps for the saturation scale of the exact sampled inverse (2^-50 resolution).
_SATURATION_BISECTIONS = 50


def _sinc(x: float) -> float:
    if abs(x) < _SINC_SERIES_BELOW:
        return 1.0 - x * x / 6.0
    return math.sin(x) / x


def _limit(name: str, v: float) -> float:
    v = float(v)
    if not (v > 0 and (math.isfinite(v) or v == math.inf)):
        raise ValueError(f"`{name}` must be > 0 (inf for no limit), got {v!r}")
    return v


class RobotStep(NamedTuple):
    """One period of a robot model (:meth:`SingleIntegrator.step`, :meth:`Unicycle.step`)."""

    state: tuple[float, ...]
    """The state at ``t + dt``: ``(x, y)`` or ``(x, y, theta)``."""
    point: tuple[float, float]
    """The control point at ``t + dt``."""
    velocity: tuple[float, float]
    """The control-point velocity achieved on average, ``(point - point_0) / dt``."""
    inputs: tuple[float, float]
    """The inputs held: ``u`` for a single integrator, ``(v, omega)`` for a unicycle."""
    saturated: bool
    """A limit was active (the command was scaled down)."""


@dataclass(frozen=True)
class SingleIntegrator:
    """The paper's agent, Eq. (1): ``p' = u``, optionally with a speed limit.

    Parameters
    ----------
    max_speed
        ``|u|`` limit (m/s); ``inf`` for none.
    """

    max_speed: float = math.inf
    kind: ClassVar[str] = "single_integrator"

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_speed", _limit("max_speed", self.max_speed))

    def control_point(self, state: Sequence[float]) -> tuple[float, float]:
        """The position itself.

        Parameters
        ----------
        state
            ``(x, y)`` (m).
        """
        return float(state[0]), float(state[1])

    def body_margin(self) -> float:
        """Distance between the control point and the body: 0."""
        return 0.0

    def step(self, state: Sequence[float], u: Sequence[float], dt: float) -> RobotStep:
        """``p += dt u`` with ``u`` scaled into ``max_speed``.

        Parameters
        ----------
        state
            ``(x, y)``.
        u
            The commanded velocity.
        dt
            The period (s).

        Returns
        -------
        RobotStep
        """
        ux, uy = float(u[0]), float(u[1])
        n = math.hypot(ux, uy)
        sat = n > self.max_speed
        if sat:
            ux, uy = ux * self.max_speed / n, uy * self.max_speed / n
        x, y = float(state[0]) + dt * ux, float(state[1]) + dt * uy
        return RobotStep((x, y), (x, y), (ux, uy), (ux, uy), sat)


@dataclass(frozen=True)
class Unicycle:
    """A differential-drive robot driven through a point ``offset`` ahead of its axle.

    Parameters
    ----------
    offset
        ``b > 0`` (m).
    max_v
        ``|v|`` limit (m/s); ``inf`` for none.
    max_omega
        ``|omega|`` limit (rad/s); ``inf`` for none.

    Raises
    ------
    ValueError
        If ``offset`` is not finite and > 0 or a limit is not > 0.
    """

    offset: float
    max_v: float = math.inf
    max_omega: float = math.inf
    kind: ClassVar[str] = "unicycle"

    def __post_init__(self) -> None:
        b = float(self.offset)
        if not (math.isfinite(b) and b > 0):
            raise ValueError(f"`offset` must be finite and > 0, got {self.offset!r}")
        object.__setattr__(self, "offset", b)
        object.__setattr__(self, "max_v", _limit("max_v", self.max_v))
        object.__setattr__(self, "max_omega", _limit("max_omega", self.max_omega))

    def control_point(self, state: Sequence[float]) -> tuple[float, float]:
        """``q = (x, y) + b (cos theta, sin theta)``.

        Parameters
        ----------
        state
            ``(x, y, theta)`` (m, m, rad).
        """
        x, y, th = float(state[0]), float(state[1]), float(state[2])
        return x + self.offset * math.cos(th), y + self.offset * math.sin(th)

    def body_margin(self) -> float:
        """Distance between the control point and the body: ``b`` (inflate regions by it)."""
        return self.offset

    def within_limits(self, v: float, omega: float) -> bool:
        """``|v| <= max_v`` and ``|omega| <= max_omega``.

        Parameters
        ----------
        v
            The forward speed (m/s).
        omega
            The turn rate (rad/s).
        """
        return abs(v) <= self.max_v and abs(omega) <= self.max_omega

    def step(self, state: Sequence[float], u: Sequence[float], dt: float) -> RobotStep:
        """Hold the inputs that move the control point by ``dt u`` (exactly, within limits).

        Parameters
        ----------
        state
            ``(x, y, theta)``.
        u
            The commanded control-point velocity (the navigation or formation law's).
        dt
            The period (s).

        Returns
        -------
        RobotStep
            ``saturated`` when the displacement had to be scaled into the limits.
        """
        th = float(state[2])
        dqx, dqy = dt * float(u[0]), dt * float(u[1])
        v, om = displacement_inputs(th, (dqx, dqy), dt, self.offset)
        sat = False
        if not self.within_limits(v, om):
            sat = True
            lo, hi = 0.0, 1.0
            v, om = 0.0, 0.0
            for _ in range(_SATURATION_BISECTIONS):
                mid = 0.5 * (lo + hi)
                vm, omm = displacement_inputs(th, (mid * dqx, mid * dqy), dt, self.offset)
                if self.within_limits(vm, omm):
                    lo, v, om = mid, vm, omm
                else:
                    hi = mid
        new = unicycle_step(state, v, om, dt)
        q0 = self.control_point(state)
        q1 = self.control_point(new)
        vel = ((q1[0] - q0[0]) / dt, (q1[1] - q0[1]) / dt)
        return RobotStep(new, q1, vel, (v, om), sat)


def robot_model(kind: str, **params: float) -> SingleIntegrator | Unicycle:
    """The robot model named ``kind`` (one of :data:`ROBOT_KINDS`).

    Parameters
    ----------
    kind
        ``"single_integrator"`` (the paper, default of a scenario) or ``"unicycle"``.
    **params
        The model's fields (``max_speed``; ``offset``, ``max_v``, ``max_omega``).

    Raises
    ------
    ValueError
        For an unknown kind or invalid parameters.
    """
    if kind == "single_integrator":
        return SingleIntegrator(**params)
    if kind == "unicycle":
        return Unicycle(**params)
    raise ValueError(f"robot model must be one of {', '.join(ROBOT_KINDS)}, got {kind!r}")


def unicycle_step(
    state: Sequence[float], v: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """The exact flow of the unicycle over ``dt`` with ``(v, omega)`` held.

    ``theta' = theta + omega dt`` and the axle moves along the arc, whose chord is
    ``v dt sinc(omega dt / 2)`` in the direction ``theta + omega dt / 2`` (also exact, with
    no division, at ``omega = 0``).

    Parameters
    ----------
    state
        ``(x, y, theta)``.
    v, omega
        Inputs (m/s, rad/s).
    dt
        Duration (s).

    Returns
    -------
    tuple
        ``(x, y, theta)`` at the end (``theta`` not wrapped).
    """
    x, y, th = float(state[0]), float(state[1]), float(state[2])
    half = 0.5 * omega * dt
    chord = v * dt * _sinc(half)
    mid = th + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), th + omega * dt


def point_velocity(theta: float, v: float, omega: float, offset: float) -> tuple[float, float]:
    """The control point's velocity ``q'`` for inputs ``(v, omega)`` (near-identity map).

    Parameters
    ----------
    theta
        Heading (rad).
    v, omega
        Inputs.
    offset
        ``b``.
    """
    c, s = math.cos(theta), math.sin(theta)
    return c * v - offset * s * omega, s * v + offset * c * omega


def velocity_inputs(theta: float, u: Sequence[float], offset: float) -> tuple[float, float]:
    """The inputs ``(v, omega)`` whose control-point velocity is ``u`` (continuous time).

    ``v = cos(theta) u_x + sin(theta) u_y``, ``omega = (-sin(theta) u_x + cos(theta) u_y) / b``:
    the inverse of :func:`point_velocity`.

    Parameters
    ----------
    theta
        Heading (rad).
    u
        The desired ``q'``.
    offset
        ``b > 0``.
    """
    c, s = math.cos(theta), math.sin(theta)
    ux, uy = float(u[0]), float(u[1])
    return c * ux + s * uy, (-s * ux + c * uy) / offset


def saturate_inputs(
    v: float, omega: float, max_v: float, max_omega: float
) -> tuple[float, float, float]:
    """Scale ``(v, omega)`` by the largest ``sigma <= 1`` that respects both limits.

    Uniform scaling keeps the direction of the control point's velocity (the near-identity
    map is linear in the inputs).

    Parameters
    ----------
    v, omega
        Desired inputs.
    max_v, max_omega
        Limits (``inf`` for none).

    Returns
    -------
    tuple
        ``(sigma v, sigma omega, sigma)``.
    """
    sigma = 1.0
    if abs(v) > max_v:
        sigma = min(sigma, max_v / abs(v))
    if abs(omega) > max_omega:
        sigma = min(sigma, max_omega / abs(omega))
    return sigma * v, sigma * omega, sigma


def displacement_inputs(
    theta: float, dq: Sequence[float], dt: float, offset: float
) -> tuple[float, float]:
    """The held inputs ``(v, omega)`` that move the control point by exactly ``dq`` in ``dt``.

    The closed form of the module docstring (least turn, ``|omega dt| <= pi``).

    Parameters
    ----------
    theta
        Heading at the start (rad).
    dq
        The desired control-point displacement over the period.
    dt
        The period (s), > 0.
    offset
        ``b > 0``.
    """
    c, s = math.cos(theta), math.sin(theta)
    dqx, dqy = float(dq[0]), float(dq[1])
    dxb, dyb = c * dqx + s * dqy, -s * dqx + c * dqy
    h = math.atan2(dyb, 2.0 * offset + dxb)
    if h > 0.5 * math.pi:
        h -= math.pi
    elif h < -0.5 * math.pi:
        h += math.pi
    a = math.cos(h) * dxb + math.sin(h) * dyb
    return a / (dt * _sinc(h)), 2.0 * h / dt


#: Share of the room to the nearest other region (split between the two) or to the
#: workspace boundary that :func:`inflate_regions` may use.
INFLATE_ROOM = 0.45


def inflate_regions(workspace: Workspace, margin: float) -> Workspace:
    """The workspace a control point ``margin`` ahead of the body navigates in: every
    region grown by ``margin`` (a control point outside the grown disk keeps the body
    outside the region; docs/control.md, "Body versus control point").

    The growth of a region is capped at :data:`INFLATE_ROOM` of the room to its nearest
    neighbour and (twice that share) of the room to the workspace boundary, so the grown
    regions stay disjoint and inside ``pi_B``; where the cap acts, the body keeps out by
    the capped amount only (the verifier checks the body itself).

    Parameters
    ----------
    workspace
        The real workspace.
    margin
        The body margin (m), ``>= 0``.

    Returns
    -------
    Workspace
        Same region names, order and centres; ``workspace`` itself when ``margin == 0``.
    """
    if margin <= 0.0:
        return workspace
    regs = workspace.regions
    out = []
    for i, r in enumerate(regs):
        room = (
            2.0
            * INFLATE_ROOM
            * (workspace.radius - math.dist(r.center, workspace.center) - r.radius)
        )
        for j, q in enumerate(regs):
            if j != i:
                gap = math.dist(r.center, q.center) - r.radius - q.radius
                room = min(room, INFLATE_ROOM * gap)
        out.append(Region(r.name, r.center, r.radius + max(0.0, min(margin, room))))
    return Workspace(workspace.center, workspace.radius, tuple(out))
