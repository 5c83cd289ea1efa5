"""The hybrid control automaton of Figure 2 (mascot.control.hybrid)."""

from __future__ import annotations

import pytest

from mascot.control.formation import FormationLaw
from mascot.control.hybrid import (
    FormationConfirmed,
    GoalReached,
    HybridState,
    Mode,
    ReleaseReceived,
    initial_state,
    transition,
)
from mascot.errors import ProtocolError

LAW = FormationLaw("4", "3", (0.3, 0.0), 7.0, 1e-4, 10.0, 2.0, 0.1)


def test_init_is_nav_towards_the_first_goal():
    s = initial_state(5)
    assert s == HybridState(Mode.NAV, 5, None)
    assert s.mode.value == "nav"


def test_edges_and_guards_of_figure_2():
    s = initial_state(5)
    s = transition(s, GoalReached(4))  # o1: (q_nav, q_nav), next goal
    assert (s.mode, s.goal, s.law) == (Mode.NAV, 4, None)
    s = transition(s, FormationConfirmed(LAW))  # o2: (q_nav, q_form)
    assert (s.mode, s.goal, s.law) == (Mode.FORM, 4, LAW)
    s = transition(s, GoalReached(3))  # o1 in q_form: no edge; goal remembered
    assert (s.mode, s.goal, s.law) == (Mode.FORM, 3, LAW)
    s = transition(s, ReleaseReceived())  # o3: (q_form, q_nav), resume the goal
    assert (s.mode, s.goal, s.law) == (Mode.NAV, 3, None)
    s = transition(transition(s, FormationConfirmed(LAW)), ReleaseReceived(next_goal=6))
    assert (s.mode, s.goal) == (Mode.NAV, 6)


def test_events_without_an_edge_are_protocol_errors():
    form = transition(initial_state(1), FormationConfirmed(LAW))
    with pytest.raises(ProtocolError, match="one formation at a time"):
        transition(form, FormationConfirmed(LAW))
    with pytest.raises(ProtocolError, match="release received in nav mode"):
        transition(initial_state(1), ReleaseReceived())
    with pytest.raises(TypeError):
        transition(initial_state(1), "o1")  # type: ignore[arg-type]


def test_states_are_consistent_and_immutable():
    with pytest.raises(ValueError):
        HybridState(Mode.FORM, 1, None)
    with pytest.raises(ValueError):
        HybridState(Mode.NAV, 1, LAW)
    s = initial_state(1)
    with pytest.raises(AttributeError):
        s.goal = 2  # type: ignore[misc]


def test_the_formation_round_is_part_of_the_state():
    s = transition(initial_state(2), FormationConfirmed(LAW, "F43#1"))
    assert (s.mode, s.key) == (Mode.FORM, "F43#1")
    assert transition(s, GoalReached(3)).key == "F43#1"  # o1 in q_form keeps the formation
    back = transition(s, ReleaseReceived())
    assert (back.mode, back.key, back.law) == (Mode.NAV, None, None)
    with pytest.raises(ValueError, match="only in form mode"):
        HybridState(Mode.NAV, 2, None, "F43#1")
