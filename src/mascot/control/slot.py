"""Beyond the paper: the follower's slot along the leader's Eq. (12) path (the confirm check).

Section IV-C lets an agent confirm a request only after checking that it can carry it out.
For a formation the check must cover the geometry: the follower holds ``p_j = p_i - c_ij``
(Eq. (3)), so where the leader goes its *slot* goes too, and a slot that runs into the
workspace boundary or into a region the follower's task forbids makes the follower's
safety filter override law (13) and can break the funnel (docs/control.md section 9.11).

What the leader will do while it leads is deterministic and known to the follower once
the request carries it: the goals its plan visits until the formation task is done
(``FormationRequest.goals``) and its body margin; the field is ``Phi^f`` of Eq. (12)
(:func:`~mascot.control.leader.leader_field`, inflated for the follower's own forbidden
regions, which the follower knows), driven by the navigation law (11) with the rate limit
(A2) (:class:`~mascot.control.flows.NavigationFlow`, the very flow the leader runs), every
parameter of which is the scenario's controller. :func:`lead_path` replays that path from
where the follower senses its leader, and :func:`replay_unholdable` runs the follower's
own flow (law (13) sampled, its guard and its safety filter, which keeps it inside
``pi_B`` and outside its forbidden regions, each by the margin) behind that path: it says
why the funnel would be lost (the filter would push the error out of it), or ``None``.
The follower confirms only on ``None``: it is the formation itself, replayed.

Public API
----------
lead_path(workspace, goals, start, k, *, speed, slow_radius, dt, leader_change, margin,
          dwell, follower_forbidden=(), offset=(0, 0), max_time=60.0, u_prev=None)
    -> list[(t, goal, point)]
replay_unholdable(path, law, flow, follower, forbidden) -> str | None
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..workspace import Workspace
from .flows import FormationFlow, Lead, NavigationFlow, SafetyOverride
from .formation import FormationLaw

__all__ = ["lead_path", "replay_unholdable", "LEAD_MAX_TIME"]

Point = tuple[float, float]

#: How long (s) the replay follows the leader at most; a formation still running then is
#: judged on that part of its path only (docs/control.md section 9.11).
LEAD_MAX_TIME = 60.0


def lead_path(
    workspace: Workspace,
    goals: Sequence[str],
    start: Sequence[float],
    k: float,
    *,
    speed: float,
    slow_radius: float,
    dt: float,
    leader_change: float,
    margin: float,
    dwell: float,
    follower_forbidden: Sequence[str] = (),
    offset: Sequence[float] = (0.0, 0.0),
    max_time: float = LEAD_MAX_TIME,
    u_prev: tuple[float, float] | None = None,
) -> list[tuple[float, str, Point]]:
    """The leader's control point, period by period, while it leads (Eq. (11)-(12), (A2)).

    Each goal is left for the next once the point has been inside it for the dwell time
    (the event monitor's entry, Section IV-B); the path ends when the last goal is
    entered so, or at ``max_time``.

    Parameters
    ----------
    workspace
        The leader's navigation workspace (regions grown by its body margin).
    goals
        The regions its plan visits, in order, until the formation task is done.
    start
        The leader's control point at the formation start.
    k, speed, slow_radius, dt, leader_change, margin
        The controller's ``k`` of Eq. (10), law (11)'s speed and slow-down radius, the
        period, ``delta_L`` of (A2) and the clearance ``Phi^f`` keeps for the follower.
    dwell
        The dwell time ``delta_d`` (s).
    follower_forbidden
        The follower's forbidden regions (names), as its confirmation carries them.
    offset
        ``c_ij``.
    max_time
        The longest stretch replayed (s).
    u_prev
        The leader's velocity of the period before (its rate limit (A2) starts from it);
        ``None``: unknown (the first period is not rate-limited).

    Returns
    -------
    list
        ``(t - t_0^f, goal, point)`` per period, the start first.

    Raises
    ------
    ValueError
        If a goal is not a region of ``workspace``.
    """
    flow = NavigationFlow(
        workspace,
        k,
        speed=speed,
        slow_radius=slow_radius,
        dt=dt,
        leader_change=leader_change,
        safety_margin=margin,
    )
    lead = Lead("check", (float(offset[0]), float(offset[1])), tuple(follower_forbidden))
    p: Point = (float(start[0]), float(start[1]))
    idx = [workspace.index(g) for g in goals]
    out: list[tuple[float, str, Point]] = [(0.0, goals[0], p)] if goals else []
    need = max(1, math.ceil(dwell / dt - 1e-9))
    steps = int(max_time / dt)
    n = 0
    for name, g in zip(goals, idx, strict=True):
        inside = 0
        region = workspace.regions[g]
        while inside < need and n < steps:
            vel, _ = flow.command(p, g, lead, u_prev)
            u_prev = vel.u
            p = (p[0] + dt * vel.u[0], p[1] + dt * vel.u[1])
            n += 1
            out.append((n * dt, name, p))
            inside = inside + 1 if region.contains(p) else 0
    return out


def replay_unholdable(
    path: Sequence[tuple[float, str, Point]],
    law: FormationLaw,
    flow: FormationFlow,
    follower: Sequence[float],
    forbidden: Sequence[int],
) -> str | None:
    """Why the formation ``law`` is not shown to hold its funnel behind a leader that moves
    along ``path``, or ``None`` when it is.

    The follower's own flow (``flow``: the sampled law (13) with its guard and its safety
    filter, :class:`~mascot.control.flows.FormationFlow`) is run from ``follower`` period by
    period against the leader's control point on ``path``, the follower's control point
    moved by ``dt u`` (what its robot model does at the samples, docs/control.md section
    10). The formation is shown to hold when the filter never changes law (13)'s motion:
    then Theorem S2 of section 9.4 applies at every sample (``mu/rho <= 0.9025`` from a
    start inside the target). Where the filter would act, safety wins over the funnel
    and its bound is void: that is the reason returned (with ``mu/rho`` at the first
    override, or where the funnel would be lost).

    Parameters
    ----------
    path
        :func:`lead_path`'s output (times relative to ``law.t0``).
    law
        The formation the request asks for, its funnel starting at ``law.t0``.
    flow
        A fresh :class:`~mascot.control.flows.FormationFlow` with the follower's workspace,
        bounds, margin and safety setting.
    follower
        The follower's control point at ``law.t0``.
    forbidden
        The follower's forbidden region indices.
    """
    px, py = float(follower[0]), float(follower[1])
    dt = flow.bounds.dt
    for t, goal, leader in path:
        mu, rho = law.mu(leader, (px, py)), law.rho(law.t0 + t)
        where = f"at t0 + {t:.2f} s, on the leader's way to {goal}"
        if mu >= rho:
            return f"the follower could not hold the funnel (mu/rho = {mu / rho:.3g}) {where}"
        vel, acts = flow.command(law.t0 + t, (px, py), law, "replay", "replay", leader, forbidden)
        if any(isinstance(a, SafetyOverride) for a in acts):
            return (
                "the follower could not hold the funnel with its safety filter unused: it "
                "would have to leave its place p - offset (the workspace boundary or a "
                f"region its task forbids) {where}"
            )
        px, py = px + dt * vel.u[0], py + dt * vel.u[1]
    return None
