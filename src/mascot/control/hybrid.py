"""The hybrid control automaton of Section IV-E (Figure 2).

``H_cont = (Q, P, Init, f, D, O, E, G)`` with ``Q = {q_nav, q_form}``,
``Init = q_nav x p_i(0)``, the flows ``f(q_nav) = -grad Phi`` (Eq. (11)/(12), via
:func:`~mascot.control.navigation.nav_velocity`) and ``f(q_form)`` = the follower law (13)
in sampled data, computed on the robot (via :func:`~mascot.control.sampled.follower_command`),
the external events

* ``o1``: ``R_g = T``, the agent entered its goal region  -> :class:`GoalReached`
* ``o2``: ``o^f_ij = T``, it confirmed a formation request -> :class:`FormationConfirmed`
* ``o3``: ``z_ji = T``, it received the release            -> :class:`ReleaseReceived`

and the edges and guards ``G(q_nav, q_nav) = o1``, ``G(q_nav, q_form) = o2``,
``G(q_form, q_nav) = o3``. Events without an edge are handled as follows:

* ``o1`` in ``q_form``: no mode change; the next goal is remembered for the release (the
  planner may advance while the follower passes through its goal);
* ``o2`` in ``q_form``: :class:`~mascot.errors.ProtocolError` (Section IV-C forbids serving
  two formations at once);
* ``o3`` in ``q_nav``: :class:`~mascot.errors.ProtocolError` (nothing to release).

The state machine is pure: :func:`transition` returns a new :class:`HybridState`. It is
the agent's mode: :class:`~mascot.agent.Agent` holds one :class:`HybridState`
(``Agent.hybrid``) and changes it only through :func:`transition`.

Public API
----------
Mode, HybridState, GoalReached, FormationConfirmed, ReleaseReceived, initial_state(goal),
transition(state, event)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from ..errors import ProtocolError
from .formation import FormationLaw

__all__ = [
    "Mode",
    "HybridState",
    "GoalReached",
    "FormationConfirmed",
    "ReleaseReceived",
    "HybridEvent",
    "initial_state",
    "transition",
]


class Mode(enum.Enum):
    """The discrete states ``Q`` of Figure 2 (values as written in ``trajectory.csv``)."""

    NAV = "nav"
    FORM = "form"


@dataclass(frozen=True)
class GoalReached:
    """``o1``: the goal region was entered; ``next_goal`` is the planner's next region."""

    next_goal: int | None


@dataclass(frozen=True)
class FormationConfirmed:
    """``o2``: the agent confirmed the formation request described by ``law``; ``key`` is
    the request round (``r^f_ji`` of Section IV-C)."""

    law: FormationLaw
    key: str = ""


@dataclass(frozen=True)
class ReleaseReceived:
    """``o3``: the leader released the formation; ``next_goal`` overrides the remembered
    goal when given (e.g. after replanning). A formation given up because the leader went
    silent (a fault, beyond the paper) takes the same edge."""

    next_goal: int | None = None


HybridEvent = GoalReached | FormationConfirmed | ReleaseReceived


@dataclass(frozen=True)
class HybridState:
    """The discrete part of the hybrid state.

    Attributes
    ----------
    mode
        ``q_nav`` or ``q_form``.
    goal
        The navigation goal (region index) in ``q_nav``, and the goal to resume after the
        release in ``q_form``; ``None`` when the plan gives none.
    law
        The formation followed in ``q_form`` (``None`` in ``q_nav``).
    key
        The request round of that formation in ``q_form`` (``None`` in ``q_nav``).
    """

    mode: Mode
    goal: int | None
    law: FormationLaw | None = None
    key: str | None = None

    def __post_init__(self) -> None:
        if (self.mode is Mode.FORM) != (self.law is not None):
            raise ValueError("a formation law is given exactly in form mode")
        if self.mode is Mode.NAV and self.key is not None:
            raise ValueError("a formation key is given only in form mode")


def initial_state(goal: int | None) -> HybridState:
    """``Init = q_nav x p_i(0)``: navigation towards the first goal of the plan.

    Parameters
    ----------
    goal
        The first goal of the plan (region index), or None when there is none.
    """
    return HybridState(Mode.NAV, goal, None)


def transition(state: HybridState, event: HybridEvent) -> HybridState:
    """The discrete transition of Figure 2 taken on ``event``.

    Parameters
    ----------
    state
        The current state.
    event
        ``o1`` (:class:`GoalReached`), ``o2`` (:class:`FormationConfirmed`) or ``o3``
        (:class:`ReleaseReceived`).

    Returns
    -------
    HybridState
        The new state (see the module docstring for events without an edge).

    Raises
    ------
    ProtocolError
        On ``o2`` in ``q_form`` or ``o3`` in ``q_nav``.
    TypeError
        On an unknown event.
    """
    if isinstance(event, GoalReached):  # G(q_nav, q_nav) = o1
        return HybridState(state.mode, event.next_goal, state.law, state.key)
    if isinstance(event, FormationConfirmed):  # G(q_nav, q_form) = o2
        if state.mode is Mode.FORM:
            assert state.law is not None
            raise ProtocolError(
                f"agent {event.law.follower} confirmed a formation with {event.law.leader} "
                f"while following {state.law.leader} (Section IV-C: one formation at a time)"
            )
        return HybridState(Mode.FORM, state.goal, event.law, event.key)
    if isinstance(event, ReleaseReceived):  # G(q_form, q_nav) = o3
        if state.mode is Mode.NAV:
            raise ProtocolError("release received in nav mode: no formation to release")
        goal = state.goal if event.next_goal is None else event.next_goal
        return HybridState(Mode.NAV, goal, None)
    raise TypeError(f"unknown hybrid event {event!r}")
