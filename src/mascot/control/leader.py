"""The formation leader's side: its navigation field at the formation start, Eq. (12).

At the confirmation time ``t_0^f`` the leader ``i`` rebuilds its navigation function as
``Phi^f`` of Eq. (12): it avoids every region but its goal ``pi_g`` and, if it lies inside a
region ``pi_s`` at ``t_0^f``, that region (:func:`~mascot.control.navigation.avoid_set` with
``formation_leader=True``). This differs from the field of the leg it was on, whose start
region is where the *leg* began, not where the leader is at ``t_0^f``.

Beyond the paper, the leader can give its follower room: with the follower's forbidden
regions (sent in the confirmation) it builds ``Phi^f`` on the workspace returned by
:func:`~mascot.control.safety.inflate_for_follower` (those regions inflated by
``|c_ij| + margin``, never over the leader's position, never its goal or ``pi_s``), so
that the converged follower's slot ``p_i - c_ij`` stays out of them and the follower's
safety filter rarely has to break a funnel.

Public API
----------
leader_field(workspace, goal, p_leader, k, *, follower_forbidden=(), offset=(0, 0),
             margin=0.02) -> NavigationField
    ``Phi^f`` of Eq. (12), optionally on the inflated workspace.
"""

from __future__ import annotations

from collections.abc import Sequence

from .. import defaults
from ..workspace import Workspace
from .navigation import NavigationField, avoid_set
from .safety import inflate_for_follower

__all__ = ["leader_field"]


def leader_field(
    workspace: Workspace,
    goal: int,
    p_leader: Sequence[float],
    k: float,
    *,
    follower_forbidden: Sequence[int] = (),
    offset: Sequence[float] = (0.0, 0.0),
    margin: float = defaults.SAFETY_MARGIN,
) -> NavigationField:
    """The formation leader's navigation field ``Phi^f`` at ``t_0^f``, Eq. (12).

    Parameters
    ----------
    workspace
        The real workspace.
    goal
        Index of the leader's current goal ``pi_g``.
    p_leader
        The leader's position at ``t_0^f`` (it decides ``pi_s``).
    k
        The navigation function's exponent (``controller.k`` or ``choose_k``'s; a layout
        with inflated regions is not re-certified: see docs/control.md).
    follower_forbidden
        The follower's forbidden region indices (its ``G !R``); empty: no inflation.
    offset
        ``c_ij`` (the follower holds ``p_j = p_i - c_ij``).
    margin
        Extra clearance for the follower's slot (m).

    Returns
    -------
    NavigationField
        On the inflated workspace when ``follower_forbidden`` is given (same region names,
        order and centres), else on ``workspace``.

    Raises
    ------
    ValueError
        If ``goal`` is not a region index or the leader is outside the free space.
    """
    start = workspace.region_at(p_leader)
    if start == goal:
        start = None
    ws = workspace
    keep = (goal,) if start is None else (goal, start)
    forbidden = tuple(int(i) for i in follower_forbidden if int(i) not in keep)
    if forbidden:
        ws = inflate_for_follower(
            workspace, forbidden, offset, margin=margin, position=p_leader, keep=keep
        )
    return NavigationField(ws, goal, avoid_set(ws, goal, start, formation_leader=True), k)
