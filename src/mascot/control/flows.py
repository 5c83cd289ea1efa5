"""The flows of the hybrid controller's two modes (Section IV-E, Figure 2) as objects.

``f(q_nav) = -grad Phi`` is :class:`NavigationFlow` (the navigation law (11) on the
navigation function (10), or on ``Phi^f`` of Eq. (12) while the agent leads a formation);
``f(q_form)`` is :class:`FormationFlow` (the follower law (13) in sampled data,
:func:`~mascot.control.sampled.follower_command`). The discrete part of the automaton is
:mod:`mascot.control.hybrid`; the agent (:class:`~mascot.agent.Agent`) takes its edges and
calls the flow of the mode it is in, once per control period.

Each flow owns what it keeps between periods (the fields it built, the follower's memory
and the funnel in force) and returns ``(Velocity, actions)``: the velocity to hold over the
period and, in order, what the flow signals for the record (:data:`FlowAction`; the agent
logs each as the event of the same name). A flow reads no clock and no global: it is given
the time, the robot's own control point and what the robot senses or was told.

Public API
----------
Velocity, Lead, NavigationFlow, FormationFlow, FunnelRestarted, SafetyOverride,
LeaderUnsensed, FlowAction
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

from ..epsilons import TIME_EPS
from ..workspace import Workspace
from .formation import FormationLaw
from .leader import leader_field
from .navigation import (
    STEP_FRACTION,
    NavigationField,
    avoid_set,
    check_law_parameters,
    law11,
)
from .safety import SafetyFilter
from .sampled import FollowerMemory, SampledBounds, follower_command, limit_velocity_change

__all__ = [
    "Velocity",
    "Lead",
    "NavigationFlow",
    "FormationFlow",
    "FunnelRestarted",
    "SafetyOverride",
    "LeaderUnsensed",
    "FlowAction",
]

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Velocity:
    """The velocity command held over the period, in every mode: the navigation law (11)
    in ``nav``, the sampled follower law (13) of :mod:`mascot.control.sampled` in
    ``form``. It is the velocity of the robot's control point."""

    u: tuple[float, float]


# ------------------------------------------------------------------------ actions


@dataclass(frozen=True)
class FunnelRestarted:
    """The sensed error was outside the funnel in force, so a new funnel starts from it
    (:meth:`~mascot.control.formation.FormationLaw.restarted`: Eq. (5) holds again with
    ``rho0`` above the error)."""

    type: ClassVar[str] = "funnel_restarted"
    peer: str
    request: str
    rho0: float
    reason: str


@dataclass(frozen=True)
class SafetyOverride:
    """The follower's safety filter changed the formation motion (safety wins over the
    funnel bound of :mod:`mascot.control.sampled`); signalled when it starts."""

    type: ClassVar[str] = "safety_override"
    peer: str
    request: str
    reason: str


@dataclass(frozen=True)
class LeaderUnsensed:
    """The leader is beyond the communication radius ``r`` (Section III-A): the follower
    dead-reckons, then holds still; signalled when it starts."""

    type: ClassVar[str] = "leader_unsensed"
    peer: str
    request: str
    reason: str


FlowAction = FunnelRestarted | SafetyOverride | LeaderUnsensed
"""What a flow signals for the record; ``type`` is the event's name, the fields (in
order) its payload."""


# ------------------------------------------------------------------------ navigation


@dataclass(frozen=True)
class Lead:
    """The formation round the agent leads, as its confirmation told it.

    Attributes
    ----------
    key
        The round's key (``"<request name>#<round>"``).
    offset
        The request's formation offset ``c_ij`` (Eq. (3): the follower holds
        ``p_j = p_i - c_ij``).
    follower_forbidden
        The regions the follower's tasks forbid (names), from its confirmation.
    """

    key: str
    offset: tuple[float, float] = (0.0, 0.0)
    follower_forbidden: tuple[str, ...] = ()


class NavigationFlow:
    """``f(q_nav) = -grad Phi``: the navigation law (11) towards the goal region.

    Away from a formation the field is the navigation function (10) of the leg (goal and
    the region the leg started in, which the field does not avoid). While the agent leads a
    formation its field is ``Phi^f`` of Eq. (12), built where it stands when the formation
    (or a new goal of it) starts (:func:`~mascot.control.leader.leader_field`), and its
    velocity changes by at most ``leader_change`` per period (assumption (A2),
    :func:`~mascot.control.sampled.limit_velocity_change`), after which the discrete guard
    of law (11) (a step at most half the clearance) is applied again.

    Parameters
    ----------
    workspace
        The regions the control point keeps to.
    k
        The navigation parameter ``k`` of Eq. (10).
    speed, slow_radius, dt
        The law (11)'s speed, the radius of its slow-down near the goal and the period.
    leader_change
        ``delta_L`` (m/s per period) of assumption (A2), for a leader.
    safety_margin
        The clearance ``Phi^f`` keeps from the follower's forbidden regions.
    """

    def __init__(
        self,
        workspace: Workspace,
        k: float,
        *,
        speed: float,
        slow_radius: float,
        dt: float,
        leader_change: float,
        safety_margin: float,
    ) -> None:
        self.workspace = workspace
        self.k = k
        self.speed = speed
        self.slow_radius = slow_radius
        self.dt = dt
        self.leader_change = leader_change
        self.safety_margin = safety_margin
        check_law_parameters(speed, slow_radius, dt)
        self._fields: dict[tuple[int, int | None], NavigationField] = {}
        self._leg: tuple[int, int | None] | None = None  # (goal, start region of the leg)
        self._leg_fld: NavigationField | None = None  # the field of _leg, once asked
        self._last: tuple[NavigationField, Point, tuple[float, float, float]] | None = None
        """The last evaluation of a leg's law (11): its field, point and result. A robot
        parked at its goal's centre stays at one point period after period (in the 64
        agents' run of the benchmarks, 16 % of the agent periods), and a point equal to the
        last is the same floats, unless a coordinate is 0.0, which equals -0.0."""
        self._lead_fields: dict[tuple[str, int], NavigationField | None] = {}

    def new_leg(self) -> None:
        """Start the next leg from where the agent is (after a formation)."""
        self._leg = None

    def command(
        self,
        point: Point,
        goal: int,
        lead: Lead | None = None,
        u_prev: tuple[float, float] | None = None,
        *,
        keep_change: bool = False,
    ) -> tuple[Velocity, tuple[FlowAction, ...]]:
        """The period's velocity towards region ``goal`` (Eq. (11)-(12)).

        Parameters
        ----------
        point
            The agent's control point.
        goal
            The goal region's index.
        lead
            The formation the agent leads, if any.
        u_prev
            The velocity held over the last period (for (A2) while leading).
        keep_change
            Keep to (A2) without leading: a follower may still follow the agent (its
            release is not acknowledged yet, :meth:`Protocol.releasing
            <mascot.agent.protocol.Protocol.releasing>`).

        Returns
        -------
        tuple
            The velocity, and no actions (the navigation flow signals nothing).
        """
        ws = self.workspace
        if self._leg is None or self._leg[0] != goal:
            here = ws.region_at(point)
            self._leg = (goal, None if here == goal else here)
            self._leg_fld = None
        speed, slow, dt = self.speed, self.slow_radius, self.dt
        got = None
        if lead is not None:
            lead_fld = self._leader_field(lead, goal, point)
            if lead_fld is not None:
                try:  # Phi^f where the leader is in its free space (one evaluation)
                    got = law11(lead_fld, point, speed, slow, dt, STEP_FRACTION)
                except ValueError:
                    got = None  # outside it: the leg's field
        try:
            if got is None:
                fld = self._leg_fld
                if fld is None:
                    fld = self._leg_fld = self._leg_field(goal)
                last = self._last
                if last is not None and last[0] is fld and last[1] == point and all(point):
                    got = last[2]  # the law is a function of the point: the same command
                else:
                    got = law11(fld, point, speed, slow, dt, STEP_FRACTION)
                    self._last = (fld, point, got)
            ux, uy, clear = got
        except ValueError:
            # Outside the field's free space (e.g. released inside a region that is not
            # the leg's start): rebuild the leg from the region the agent is in.
            here = ws.region_at(point)
            fld = NavigationField(
                ws, goal, avoid_set(ws, goal, None if here == goal else here), self.k
            )
            self._leg = (goal, here)
            self._leg_fld = None
            ux, uy, clear = law11(fld, point, speed, slow, dt, STEP_FRACTION)
        if lead is not None or keep_change:
            ux, uy = limit_velocity_change((ux, uy), u_prev, self.leader_change)
            cap = 0.5 * clear / self.dt
            n = math.hypot(ux, uy)
            if n > cap:
                ux, uy = ux * cap / n, uy * cap / n
        return Velocity((ux, uy)), ()

    def _leg_field(self, goal: int) -> NavigationField:
        """The Eq. (10) field of the leg to ``goal`` from its start region, built once."""
        assert self._leg is not None
        fkey = (goal, self._leg[1])
        fld = self._fields.get(fkey)
        if fld is None:
            ws = self.workspace
            fld = NavigationField(ws, goal, avoid_set(ws, goal, self._leg[1]), self.k)
            self._fields[fkey] = fld
        return fld

    def _leader_field(self, lead: Lead, goal: int, point: Point) -> NavigationField | None:
        """``Phi^f`` of Eq. (12) for the round led towards ``goal``, built once at its start
        (inflated for the follower's forbidden regions); ``None`` when the leader is not in
        its free space then (the leg's field is used)."""
        if (lead.key, goal) in self._lead_fields:
            return self._lead_fields[(lead.key, goal)]
        fld: NavigationField | None = None
        try:
            fld = leader_field(
                self.workspace,
                goal,
                point,
                self.k,
                follower_forbidden=[self.workspace.index(n) for n in lead.follower_forbidden],
                offset=lead.offset,
                margin=self.safety_margin,
            )
        except ValueError:
            fld = None
        self._lead_fields[(lead.key, goal)] = fld
        return fld


# ------------------------------------------------------------------------- formation


@dataclass
class _Round:
    """The follower's state in ``q_form`` for round ``key``."""

    key: str
    law: FormationLaw
    """The funnel in force (the confirmed one, or its restart)."""
    memory: FollowerMemory
    overridden: bool = False
    unsensed: bool = False


class FormationFlow:
    """``f(q_form)``: the sampled follower law (13) of :mod:`mascot.control.sampled`,
    computed on the robot from what it senses.

    The follower knows its own control point, the leader's control point only when it
    sensed it within ``r`` this period, and its
    :class:`~mascot.control.sampled.FollowerMemory` (reset at the confirmation, started
    from the leader's sighting of the period before when there is one); it differences its
    own sightings for the leader's velocity (assumption (A3)). Its safety filter is part of
    the command. When the sensed error is outside the funnel in force (safety won, or the
    leader came back from beyond ``r`` farther than the funnel), a new funnel starts from it
    (:class:`FunnelRestarted`).

    Parameters
    ----------
    workspace
        The regions the control point keeps to (the safety filter's).
    bounds
        The period and the speed bounds the follower assumes.
    safety_margin
        The safety filter's margin.
    follower_safety
        Whether the follower keeps out of its own forbidden regions (the workspace
        boundary is kept either way).
    """

    def __init__(
        self,
        workspace: Workspace,
        bounds: SampledBounds,
        *,
        safety_margin: float,
        follower_safety: bool = True,
    ) -> None:
        self.workspace = workspace
        self.bounds = bounds
        self.safety_margin = safety_margin
        self.follower_safety = follower_safety
        self._safety: dict[tuple[int, ...], SafetyFilter] = {}
        self._round: _Round | None = None
        self._sighted: tuple[float, Mapping[str, Point]] = (-math.inf, {})
        """When the neighbours were last sensed outside ``q_form``, and where."""

    def sight(self, t: float, points: Mapping[str, Point]) -> None:
        """A period outside ``q_form``: remember where each neighbour was sensed at ``t``
        (a formation confirmed now starts its memory from it) and end any round.

        Parameters
        ----------
        t
            The time (s).
        points
            The control points of the neighbours sensed.
        """
        self._round = None
        # kept, not copied (asked only when a formation starts): the period's mapping
        self._sighted = (t, points)

    def command(
        self,
        t: float,
        point: Point,
        law: FormationLaw,
        key: str,
        request: str,
        leader: Point | None,
        forbidden: Sequence[int] = (),
    ) -> tuple[Velocity, tuple[FlowAction, ...]]:
        """The period's velocity in formation round ``key`` (law (13), sampled).

        Parameters
        ----------
        t
            The time (s).
        point
            The follower's control point.
        law
            The confirmed formation.
        key, request
            The round's key and its request's name.
        leader
            The leader's control point if sensed this period, else ``None``.
        forbidden
            The regions the follower's tasks forbid now (indices).

        Returns
        -------
        tuple
            The velocity, and what happened for the record: :class:`FunnelRestarted`,
            :class:`SafetyOverride` and :class:`LeaderUnsensed`, in that order, each when
            it happens (the last two when they start).
        """
        f = self._round
        if f is None or f.key != key:
            seen_at, seen = self._sighted
            q = seen.get(law.leader)
            mem = FollowerMemory()
            if q is not None and abs(t - self.bounds.dt - seen_at) <= TIME_EPS:
                mem = FollowerMemory(q, seen_at, None)
            f = self._round = _Round(key, law, mem)
        actions: list[FlowAction] = []
        cur = f.law
        if leader is not None:
            mu, rho = cur.mu(leader, point), cur.rho(t)
            if mu >= rho:
                why = (
                    "safety pushed the error out of the funnel"
                    if f.overridden
                    else "the leader was sensed outside the funnel"
                )
                cur = f.law = cur.restarted(t, mu)
                f.memory = FollowerMemory()
                actions.append(FunnelRestarted(law.leader, request, cur.rho0, why))
        cmd = follower_command(
            cur,
            self.bounds,
            t,
            point,
            leader,
            f.memory,
            safety=self._safety_filter(tuple(forbidden)),
        )
        f.memory = cmd.memory
        self._sighted = (-math.inf, {})
        if cmd.safety_override and not f.overridden:
            actions.append(
                SafetyOverride(
                    law.leader, request, "follower safety filter changed the formation motion"
                )
            )
        f.overridden = cmd.safety_override
        if not cmd.sensed and not f.unsensed:
            actions.append(
                LeaderUnsensed(
                    law.leader,
                    request,
                    "leader beyond the communication radius: dead reckoning, then holding still",
                )
            )
        f.unsensed = not cmd.sensed
        return Velocity(cmd.velocity), tuple(actions)

    def _safety_filter(self, forbidden: tuple[int, ...]) -> SafetyFilter:
        """The safety filter of the follower's forbidden regions (none without
        ``follower_safety``) and the workspace boundary, built once per set."""
        if not self.follower_safety:
            forbidden = ()
        if forbidden not in self._safety:
            self._safety[forbidden] = SafetyFilter(self.workspace, forbidden, self.safety_margin)
        return self._safety[forbidden]
