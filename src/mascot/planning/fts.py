"""The finite transition system of one agent (Definition 2).

``T_i = (Pi_i, ->, R, L, Pi_i0, W)`` with ``Pi_i = {pi_0} u Pi``: the regions plus the
start state ``pi_0 = B(p_i(0), 0)``; transitions ``(Pi x Pi) u ({pi_0} x Pi)`` (self-loops
included, nothing back into ``pi_0``); ``L(pi_l) = R_l``; ``W`` the Euclidean distance
between centres (from the start point for ``pi_0``).

The relation is complete, so it is never stored as a graph: the weights are one ``M x M``
matrix and one length-``M`` vector.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..workspace import Workspace

__all__ = ["TransitionSystem", "StartState"]


@dataclass(frozen=True)
class TransitionSystem:
    """Definition 2 for every start of one workspace: the region part ``Pi x Pi`` and ``W``.

    The start state ``pi_0`` differs per agent and per replan, so it is a separate
    :class:`StartState`; the region-to-region part is shared.
    """

    workspace: Workspace
    weights: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        w = self.workspace.distance_matrix()
        w.flags.writeable = False
        object.__setattr__(self, "weights", w)

    @property
    def names(self) -> tuple[str, ...]:
        """Region names, the labels ``L(pi_l)``."""
        return self.workspace.names

    @property
    def num_regions(self) -> int:
        """``M``."""
        return len(self.workspace.regions)


@dataclass(frozen=True)
class StartState:
    """The state ``pi_0`` of Definition 2, and the automaton states the run starts from.

    Parameters
    ----------
    position
        Where the agent is (``p_i(0)`` for the initial plan, ``p_i(t)`` when replanning).
    label
        The label of ``pi_0``: the region containing the position (``None`` in free space).
    states
        Automaton states before reading ``label`` (``Q_0`` for the initial plan), or, with
        ``read=True``, after reading it: when replanning, the states reached by the whole
        trace so far (see :mod:`mascot.planning.adaptation`).
    """

    position: tuple[float, float]
    label: str | None
    states: frozenset[int]
    read: bool = False
    """True when ``states`` have already read ``label`` (a replan from a tracked trace)."""

    @staticmethod
    def initial(
        workspace: Workspace, position: Sequence[float], states: Sequence[int]
    ) -> StartState:
        """The start of the initial plan: ``pi_0`` labelled by the region that contains it.

        Parameters
        ----------
        workspace
            The workspace (regions and their centres).
        position
            The agent's initial position ``p_i(0)`` (m).
        states
            The automaton's initial states ``Q_0``.
        """
        idx = workspace.region_at(position)
        label = None if idx is None else workspace.regions[idx].name
        return StartState(
            position=(float(position[0]), float(position[1])),
            label=label,
            states=frozenset(states),
        )
