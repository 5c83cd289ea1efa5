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
where the follower senses its leader; :func:`slot_unholdable` says why the slot along it
leaves the follower's allowed set (``pi_B`` shrunk by the margin, outside every forbidden
region grown by the margin), or ``None``.

Public API
----------
lead_path(workspace, goals, start, k, *, speed, slow_radius, dt, leader_change, margin,
          dwell, follower_forbidden=(), offset=(0, 0), max_time=60.0) -> list[(t, goal, point)]
slot_unholdable(path, offset, workspace, forbidden, margin) -> str | None
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..workspace import Workspace
from .flows import Lead, NavigationFlow

__all__ = ["lead_path", "slot_unholdable", "LEAD_MAX_TIME"]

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
    u_prev: tuple[float, float] | None = None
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


def slot_unholdable(
    path: Sequence[tuple[float, str, Point]],
    offset: Sequence[float],
    workspace: Workspace,
    forbidden: Sequence[int],
    margin: float,
) -> str | None:
    """Why the follower's slot ``p_i - c_ij`` along ``path`` leaves its allowed set, or
    ``None`` when it stays inside ``pi_B`` shrunk by ``margin`` and outside every
    forbidden region grown by ``margin`` at every period.

    Parameters
    ----------
    path
        :func:`lead_path`'s output.
    offset
        ``c_ij``.
    workspace
        The follower's navigation workspace (regions grown by its body margin).
    forbidden
        The follower's forbidden region indices.
    margin
        The follower's safety margin (m).
    """
    ox, oy = float(offset[0]), float(offset[1])
    cx, cy = workspace.center
    rin = float(workspace.radius) - margin
    disks = [
        (workspace.regions[i].name, *workspace.regions[i].center, workspace.regions[i].radius)
        for i in forbidden
    ]
    for t, goal, (px, py) in path:
        sx, sy = px - ox, py - oy
        out = math.hypot(sx - cx, sy - cy) - rin
        if out > 0:
            return (
                f"the follower's place p - offset would leave the workspace (by {out:.3g} m, "
                f"margin {margin:g} m) at t0 + {t:.2f} s, on the leader's way to {goal}"
            )
        for name, ax, ay, r in disks:
            into = r + margin - math.hypot(sx - ax, sy - ay)
            if into > 0:
                return (
                    f"the follower's place p - offset would come within the margin {margin:g} m "
                    f"of {name}, which its task forbids, at t0 + {t:.2f} s, on the leader's "
                    f"way to {goal}"
                )
    return None
