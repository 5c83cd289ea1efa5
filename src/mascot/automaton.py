"""Büchi automata compiled to successor tables over region labels.

Regions are disjoint (Section III-A), so the label of a position is one region or none.
An automaton over 2^AP therefore only ever reads ``|AP| + 1`` letters, its *columns*:
column 0 is "no proposition true", column ``i`` (1-based) is "exactly ``props[i-1]`` true".
:class:`Automaton` stores ``delta(q, column)`` as a table, so the product search never
evaluates a BDD guard; the table is compiled once from Spot's automaton
(:mod:`mascot.spot_adapter`) and is plain immutable data after that.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Automaton", "NO_REGION", "can_reach", "strongly_connected_components"]

NO_REGION = 0
"""Column index of the empty label (a position in free space, or a region outside AP)."""


@dataclass(frozen=True)
class Automaton:
    """A state-based Büchi automaton ``B = (Q, 2^AP, delta, Q0, F)`` restricted to one-hot labels.

    Parameters
    ----------
    formula
        The LTL formula it was translated from (for messages).
    props
        The atomic propositions; column ``i + 1`` is "only ``props[i]`` true".
    initial
        ``Q0``.
    accepting
        ``F``.
    succ
        ``succ[q][c]`` is the tuple of successors ``delta(q, column c)``.
    """

    formula: str
    props: tuple[str, ...]
    initial: tuple[int, ...]
    accepting: frozenset[int]
    succ: tuple[tuple[tuple[int, ...], ...], ...]

    def __post_init__(self) -> None:
        n = len(self.succ)
        ncol = len(self.props) + 1
        for q, row in enumerate(self.succ):
            if len(row) != ncol:
                raise ValueError(f"state {q}: {len(row)} columns, expected {ncol}")
            for targets in row:
                for t in targets:
                    if not 0 <= t < n:
                        raise ValueError(f"state {q}: successor {t} out of range")
        if not self.initial or any(not 0 <= q < n for q in self.initial):
            raise ValueError("initial states out of range")

    @property
    def num_states(self) -> int:
        """``|Q|``."""
        return len(self.succ)

    @property
    def num_columns(self) -> int:
        """``|AP| + 1``."""
        return len(self.props) + 1

    def column(self, prop: str | None) -> int:
        """The column read at a position labelled ``prop`` (``None``: no region).

        Parameters
        ----------
        prop
            A region name, or ``None`` for a position in no region.
        """
        if prop is None:
            return NO_REGION
        try:
            return self.props.index(prop) + 1
        except ValueError:
            return NO_REGION  # a region this formula does not mention reads as "none"

    def columns_for(self, region_names: Sequence[str]) -> np.ndarray:
        """Column of every region, in region order (``int`` array of length M).

        Parameters
        ----------
        region_names
            The region names of the workspace, in region order (M of them).
        """
        return np.array([self.column(n) for n in region_names], dtype=np.intp)

    def step(self, states: Iterable[int], col: int) -> frozenset[int]:
        """``delta(S, column)`` for a set of states ``S`` (the subset construction, one letter).

        Parameters
        ----------
        states
            The current set of states ``S``.
        col
            The column of the letter read (see :meth:`column`).
        """
        out: set[int] = set()
        for q in states:
            out.update(self.succ[q][col])
        return frozenset(out)

    def is_deterministic(self) -> bool:
        """At most one initial state and one successor per (state, column)."""
        return len(self.initial) == 1 and all(len(t) <= 1 for row in self.succ for t in row)

    def graph(self, columns: Iterable[int] | None = None) -> dict[int, set[int]]:
        """The state graph ``q -> q'`` over the given columns (all columns by default).

        Parameters
        ----------
        columns
            The columns whose edges count; ``None`` for all of them.
        """
        cols = range(self.num_columns) if columns is None else sorted(set(columns))
        return {q: {t for c in cols for t in self.succ[q][c]} for q in range(self.num_states)}

    def restrict(self, states: Sequence[int]) -> Automaton:
        """The sub-automaton on ``states`` (renumbered in the given order; first is initial).

        Parameters
        ----------
        states
            The states kept, in their new order; the first becomes the initial state.
        """
        keep = {q: i for i, q in enumerate(states)}
        succ = tuple(
            tuple(
                tuple(keep[t] for t in self.succ[q][c] if t in keep)
                for c in range(self.num_columns)
            )
            for q in states
        )
        return Automaton(
            formula=self.formula,
            props=self.props,
            initial=(0,),
            accepting=frozenset(keep[q] for q in self.accepting if q in keep),
            succ=succ,
        )

    def has_accepting_run(self, first: Iterable[int], later: Iterable[int]) -> bool:
        """Whether some word ``c0 c1 c2 ...`` is accepted, ``c0`` in ``first`` and every later
        letter in ``later`` (columns). Büchi acceptance: an accepting state on a cycle over
        ``later`` is reachable after the first letter.

        With ``later`` the columns of the regions and ``first`` those plus
        :data:`NO_REGION`, these are the traces of Definition 2's transition system from an
        unknown start: the feasibility of a task judged on its own automaton, without
        building a product.

        Parameters
        ----------
        first
            Columns the first letter may take.
        later
            Columns every later letter may take.
        """
        cols = sorted(set(later))
        after_first: set[int] = set()
        for c in set(first):
            after_first |= self.step(self.initial, c)
        if not after_first:
            return False
        graph = self.graph(cols)
        seen = set(after_first)
        stack = list(after_first)
        while stack:
            q = stack.pop()
            for t in graph[q]:
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        sub = {q: graph[q] & seen for q in seen}
        return bool(_states_on_cycles(sub) & self.accepting)

    def universal_states(self) -> frozenset[int]:
        """States from which every word over the columns is accepted.

        For a co-safe (sc-LTL) task these are the states that mean "done": reaching one
        means the trace read so far is a good prefix, as Remark 4.31 of [18] and the proof
        of Lemma 3 assume of accepting states. Requires a deterministic automaton; a state is
        universal iff every column has a successor along every path from it and no cycle
        avoids ``F``.
        """
        if not self.is_deterministic():
            raise ValueError("universal_states needs a deterministic automaton")
        n, ncol = self.num_states, self.num_columns
        # A state is bad if some column has no successor (the word dies) or it lies on a
        # cycle of non-accepting states; universal = cannot reach a bad state.
        bad = {q for q in range(n) if any(len(self.succ[q][c]) == 0 for c in range(ncol))}
        rejecting = [q for q in range(n) if q not in self.accepting]
        # Find non-accepting states on cycles within the non-accepting subgraph.
        graph = {
            q: {t for c in range(ncol) for t in self.succ[q][c] if t not in self.accepting}
            for q in rejecting
        }
        bad |= _states_on_cycles(graph)
        # any state that can reach a bad state is not universal
        reach_bad = can_reach(self.graph(), bad)
        return frozenset(q for q in range(n) if not reach_bad[q])


def can_reach(graph: dict[int, set[int]], targets: set[int]) -> tuple[bool, ...]:
    """For every vertex ``0..n-1`` of ``graph``, whether it can reach ``targets``.

    Parameters
    ----------
    graph
        Successor sets of the vertices ``0..n-1``.
    targets
        The vertices to reach.
    """
    n = len(graph)
    preds: dict[int, set[int]] = {q: set() for q in range(n)}
    for q, succ in graph.items():
        for t in succ:
            preds[t].add(q)
    seen = set(targets)
    stack = list(targets)
    while stack:
        q = stack.pop()
        for p in preds[q]:
            if p not in seen:
                seen.add(p)
                stack.append(p)
    return tuple(q in seen for q in range(n))


def strongly_connected_components(graph: dict[int, set[int]]) -> list[list[int]]:
    """Tarjan's strongly connected components of ``graph`` (iterative; edges to vertices
    outside ``graph`` are ignored).

    Parameters
    ----------
    graph
        Successor sets of the vertices.
    """
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    comps: list[list[int]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in graph:
                    continue
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                comps.append(sorted(comp))
    return comps


def _states_on_cycles(graph: dict[int, set[int]]) -> set[int]:
    """Vertices that lie on a cycle (a self-loop counts)."""
    out: set[int] = set()
    for comp in strongly_connected_components(graph):
        if len(comp) > 1 or comp[0] in graph[comp[0]]:
            out.update(comp)
    return out
