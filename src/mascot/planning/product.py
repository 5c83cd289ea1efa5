"""The weighted product automaton ``P = T x B`` (Definition 3), explored on the fly.

A product state ``<pi, q>`` is stored as the pair (automaton state ``q``, region ``pi``).
``<pi_c, q_m> -> <pi_d, q_n>`` iff ``q_n in delta(q_m, L(pi_c))``: the label of the state
being *left* is read, and any region may be next (the relation of Definition 2 is
complete), at cost ``W(pi_c, pi_d)``. A transition therefore splits into two vectorised
half-steps:

* *read*: at region ``pi`` the automaton moves ``q -> q'`` on ``L(pi)`` (sparse, from the
  successor table; costs nothing);
* *move*: from ``pi`` to every ``pi'`` at cost ``W(pi, pi')`` (a min-plus product with the
  ``M x M`` weight matrix).

Distances are arrays ``dist[..., q, pi]``; a leading batch axis runs many searches at once.
Only states with a finite distance are ever relaxed, so unreachable parts of
``Pi x Q`` cost nothing. Searches are Bellman-Ford rounds restricted to the states that
changed in the previous round; with metric weights, a shortest path need not repeat an
automaton state (a repeat can be short-cut by the triangle inequality), so at most
``|Q| + 1`` rounds are needed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..automaton import Automaton
from .fts import StartState, TransitionSystem

__all__ = ["Product", "Search"]


@dataclass(frozen=True)
class Search:
    """Result of a (possibly batched) search: costs and the round each cost was settled in.

    ``dist[..., q, pi]`` is the cheapest cost found for ``<pi, q>``; ``rounds`` is the
    Bellman-Ford round that set it (0 for a source), which makes path recovery exact.
    """

    dist: np.ndarray
    rounds: np.ndarray


@dataclass(frozen=True)
class Product:
    """Definition 3 for one automaton over one transition system.

    Parameters
    ----------
    automaton
        The Büchi automaton (of the local task, or the intersection of Definitions 4-5).
    fts
        The transition system (regions and weights).
    """

    automaton: Automaton
    fts: TransitionSystem
    columns: np.ndarray = field(init=False, repr=False, compare=False)
    _preds: tuple[tuple[tuple[int, int], ...], ...] = field(init=False, repr=False, compare=False)
    _regions_of: tuple[list[int], ...] = field(init=False, repr=False, compare=False)
    _made: dict[str, Any] = field(init=False, repr=False, compare=False)  # made on first use
    _edges: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)
    _columns: list[int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        aut, m = self.automaton, self.fts.num_regions
        cols = aut.columns_for(self.fts.names)
        object.__setattr__(self, "columns", cols)
        # The read relation: (q, pi) -> (q', pi) for q' in delta(q, L(pi)), as flat indices.
        # One automaton edge (q, c, q') per entry of the successor table (a few dozen at
        # small M), then every (edge, region) pair with L(pi) = c at once: a fixed number
        # of array calls whatever the sizes, where a loop per edge pays numpy's per-call
        # cost or Python's per-element cost.
        edges = [
            (q, c, t)
            for q in range(aut.num_states)
            for c in range(aut.num_columns)
            for t in aut.succ[q][c]
        ]
        preds: list[list[tuple[int, int]]] = [[] for _ in range(aut.num_states)]
        for q, c, t in edges:
            preds[t].append((q, c))
        object.__setattr__(self, "_preds", tuple(tuple(p) for p in preds))
        col_list = cols.tolist()
        object.__setattr__(self, "_columns", col_list)
        by_col: list[list[int]] = [[] for _ in range(aut.num_columns)]
        for pi, c in enumerate(col_list):
            by_col[c].append(pi)
        object.__setattr__(self, "_regions_of", tuple(by_col))
        e = np.array(edges, dtype=np.intp).reshape(-1, 3)
        e_i, pi_i = np.nonzero(e[:, 1, None] == cols[None, :])
        src_a = e[e_i, 0] * m + pi_i
        dst_a = e[e_i, 2] * m + pi_i
        object.__setattr__(self, "_edges", (src_a, dst_a))
        object.__setattr__(self, "_made", {})

    # ------------------------------------------------------------------ sizes
    @property
    def num_states(self) -> int:
        """``|Q|`` of the automaton."""
        return self.automaton.num_states

    @property
    def num_regions(self) -> int:
        """``M``."""
        return self.fts.num_regions

    @property
    def weights(self) -> np.ndarray:
        """``W`` between regions."""
        return self.fts.weights

    # ------------------------------------------------------------ half-steps
    def read(self, dist: np.ndarray) -> np.ndarray:
        """Forward read: ``out[..., q', pi] = min { dist[..., q, pi] : q' in delta(q, L(pi)) }``.

        Parameters
        ----------
        dist
            Costs ``dist[..., q, pi]`` before reading the labels.
        """
        return _reduce(dist, self._grouping("forward"), self.num_states, self.num_regions)

    def read_back(self, dist: np.ndarray) -> np.ndarray:
        """Backward read: ``out[..., q, pi] = min {dist[..., q', pi] : q' in delta(q, L(pi))}``.

        Parameters
        ----------
        dist
            Costs ``dist[..., q', pi]`` after reading the labels.
        """
        return _reduce(dist, self._grouping("backward"), self.num_states, self.num_regions)

    def _grouping(self, direction: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The read relation sorted for ``minimum.reduceat``, made on first use (a small
        product's searches take dense steps and never read it)."""
        g = self._made.get("read " + direction)
        if g is None:
            src, dst = self._edges
            # forward read: reduce over sources grouped by destination; backward: the reverse
            g = _grouping(dst, src) if direction == "forward" else _grouping(src, dst)
            self._made["read " + direction] = g
        return g

    def move(self, dist: np.ndarray) -> np.ndarray:
        """Min-plus product with ``W``: ``out[..., q, pi'] = min_pi dist[..., q, pi] + W[pi, pi']``.

        ``W`` is symmetric, so the same product serves the backward search.

        Parameters
        ----------
        dist
            Costs ``dist[..., q, pi]`` at the current states.
        """
        return _minplus(dist, self.weights)

    # --------------------------------------------------------------- searches
    def forward(self, init: np.ndarray) -> Search:
        """Cheapest runs from the arrival costs ``init[..., q, pi]`` (batched).

        Parameters
        ----------
        init
            Arrival costs ``init[..., q, pi]`` (``inf`` where not a source).
        """
        if _is_small(init, self.num_states * self.num_regions):
            return self._fixpoint(init, self._dense_step("forward"))
        return self._fixpoint(init, lambda d: self.move(self.read(d)))

    def step(self, dist: np.ndarray) -> np.ndarray:
        """One forward step, ``move(read(dist))``: the costs one transition later.

        Parameters
        ----------
        dist
            Costs ``dist[..., q, pi]`` before the step.
        """
        if _is_small(dist, self.num_states * self.num_regions):
            return self._dense_step("forward")(dist)
        return self.move(self.read(dist))

    def backward(self, target: np.ndarray) -> Search:
        """Cheapest runs to a target: ``target[..., q, pi]`` is the cost of stopping there.

        Parameters
        ----------
        target
            Stopping costs ``target[..., q, pi]`` (``inf`` where not a target).
        """
        if _is_small(target, self.num_states * self.num_regions):
            return self._fixpoint(target, self._dense_step("backward"))
        return self._fixpoint(target, lambda d: self.read_back(self.move(d)))

    def _dense_step(self, direction: str) -> Callable[[np.ndarray], np.ndarray]:
        """One search step (read then move, or move then read back) as one min-plus product.

        The product's transition matrix ``A[<pi, q>, <pi', q'>] = W(pi, pi')`` where
        ``q' in delta(q, L(pi))`` (``inf`` elsewhere), for the forward step, and for the
        backward one ``B[<pi', q'>, <pi, q>] = W(pi', pi)`` on the same transitions.
        Reading takes a minimum before the move adds ``W`` and IEEE addition is monotone,
        so ``min(d) + w == min(d + w)`` exactly: the same costs as the two half-steps,
        in two array calls a step instead of a dozen (used below :data:`DENSE_LIMIT`).
        """
        a = self._made.get("dense " + direction)
        if a is None:
            q_n, m = self.num_states, self.num_regions
            src, dst = self._edges
            w = self.weights if direction == "forward" else self.weights.T
            a = np.full((q_n * m, q_n, m), np.inf)
            # forward: row <pi, q> (the read's source), columns <pi', q'> for every pi'
            # backward: row <pi', q'> for every pi', column <pi, q>; built as the transpose
            # of the same layout with W read the other way round
            a[src, dst // m, :] = w[src % m, :]
            a = a.reshape(q_n * m, q_n * m)
            if direction == "backward":
                a = np.ascontiguousarray(a.T)
            self._made["dense " + direction] = a
        n = a.shape[0]

        def step(d: np.ndarray) -> np.ndarray:
            rows = d.reshape(-1, n)
            out = np.minimum.reduce(rows[:, :, None] + a[None, :, :], axis=1)
            return out.reshape(d.shape)

        return step

    def _fixpoint(self, dist: np.ndarray, relax: Callable[[np.ndarray], np.ndarray]) -> Search:
        dist = np.array(dist, dtype=float, copy=True)
        rounds = np.zeros(dist.shape, dtype=np.int32)
        frontier = dist
        for k in range(1, dist.size + 2):
            cand = relax(frontier)
            better = cand < dist
            if not better.any():
                return Search(dist=dist, rounds=rounds)
            # masked copies: the same values as boolean indexing, without the gathers
            np.copyto(dist, cand, where=better)
            np.copyto(rounds, k, where=better)
            np.copyto(cand, np.inf, where=~better)
            frontier = cand
        raise RuntimeError("Bellman-Ford did not converge")  # pragma: no cover

    def path_to(self, search: Search, q: int, pi: int) -> list[tuple[int, int]]:
        """Product states from the first one after the source to ``<pi, q>`` (forward search).

        Walks back along ``dist[pred] + W == dist``, to a predecessor settled in an earlier
        round where there is one. There may be none: a later round can lower the
        predecessor's cost by less than adding ``W`` keeps (a tie of two routes, one
        rounded an ulp below the other), and ``<pi, q>`` then keeps its cost and its
        round. The predecessor over a move of positive cost is taken then. Each step lowers
        the round (zero-cost self-loops of Definition 2) or the cost, so the walk cannot
        loop.

        Parameters
        ----------
        search
            The result of :meth:`forward`.
        q
            The automaton state of the end.
        pi
            The transition-system state (region index) of the end.
        """
        # Python floats and ints: the same sums and comparisons as float64, without a
        # numpy call per predecessor (the walk visits a few states of a few regions each).
        dist, rounds = search.dist.tolist(), search.rounds.tolist()
        w = self.weights
        path = [(q, pi)]
        while rounds[q][pi] > 0:
            d, k = dist[q][pi], rounds[q][pi]
            w_to = w[:, pi].tolist()
            preds = [(q0, self._regions_of[c]) for q0, c in self._preds[q]]
            hit = _shortest_step(preds, dist, rounds, w_to, d, k)
            if hit is None:  # pragma: no cover - a state of finite cost has a predecessor
                raise RuntimeError("no predecessor on a shortest path")
            q, pi = hit
            path.append((q, pi))
        return path[::-1]

    def path_from(self, search: Search, q: int, pi: int) -> list[tuple[int, int]]:
        """Product states from ``<pi, q>`` to the target of a backward search, both included
        (the walk of :meth:`path_to`, forward along ``W + dist[succ] == dist``).

        Parameters
        ----------
        search
            The result of :meth:`backward`.
        q
            The automaton state of the start.
        pi
            The transition-system state (region index) of the start.
        """
        dist, rounds = search.dist.tolist(), search.rounds.tolist()
        w, succ, cols = self.weights, self.automaton.succ, self._columns
        path = [(q, pi)]
        while rounds[q][pi] > 0:
            d, k = dist[q][pi], rounds[q][pi]
            w_from = w[pi].tolist()
            regions = range(len(w_from))
            succs = [(q1, regions) for q1 in succ[q][cols[pi]]]
            hit = _shortest_step(succs, dist, rounds, w_from, d, k)
            if hit is None:  # pragma: no cover - a state of finite cost has a successor
                raise RuntimeError("no successor on a shortest path")
            q, pi = hit
            path.append((q, pi))
        return path

    def arrivals_from(self, start: StartState) -> np.ndarray:
        """Arrival costs at ``<pi, q'>`` one step after the start state ``pi_0``.

        ``q' in delta(S, L(pi_0))`` for the start states ``S`` (or ``q' in S`` when they have
        read ``L(pi_0)`` already), at cost ``|p - c_pi|``.

        Parameters
        ----------
        start
            The start state ``pi_0`` and its automaton states (Definition 2).
        """
        init = np.full((self.num_states, self.num_regions), np.inf)
        position = np.asarray(start.position, dtype=float)
        if start.read:
            targets = frozenset(start.states)
        else:
            targets = self.automaton.step(start.states, self.automaton.column(start.label))
        if targets:
            d0 = self.fts.workspace.distances_from(position)
            init[sorted(targets)] = d0
        return init


DENSE_LIMIT = 32_768
"""Largest ``rows x (|Q| M)^2`` for which a search step is one dense min-plus product with
the product's transition matrix (:meth:`Product._dense_step`): below it the broadcast's
temporary (at most 256 KB) costs less than the dozen array calls of the two sparse
half-steps; above it the half-steps, whose work grows with the transitions only, win."""


def _is_small(dist: np.ndarray, n: int) -> bool:
    """Whether a search over ``dist[..., q, pi]`` (``n = |Q| M`` states) takes dense steps."""
    return (dist.size // max(n, 1)) * n * n <= DENSE_LIMIT


def _grouping(key: np.ndarray, other: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sort edges by ``key`` for ``minimum.reduceat``: (other sorted, group starts, keys)."""
    order = np.argsort(key, kind="stable")
    k = key[order]
    if k.size == 0:
        return other[order], np.zeros(0, np.intp), k
    starts = np.flatnonzero(np.concatenate(([True], k[1:] != k[:-1])))  # np.unique's index
    return other[order], starts, k[starts]


def _reduce(
    dist: np.ndarray, grouping: tuple[np.ndarray, np.ndarray, np.ndarray], q_n: int, m: int
) -> np.ndarray:
    gather, starts, keys = grouping
    lead = dist.shape[:-2]
    flat = dist.reshape(lead + (q_n * m,))
    out = np.full(lead + (q_n * m,), np.inf)
    if keys.size:
        out[..., keys] = np.minimum.reduceat(flat[..., gather], starts, axis=-1)
    return out.reshape(dist.shape)


def _minplus(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``out[r, pi'] = min_pi a[r, pi] + w[pi, pi']`` over the last axis of ``a``.

    Every candidate is the one addition ``a[r, pi] + w[pi, pi']`` and ``min`` is exact, so
    the result does not depend on how the work is split. Small products are one broadcast;
    larger ones a loop over the finite columns ``pi`` with two buffers of the result's size,
    which stays in the cache where the ``rows x M x M`` temporary of a broadcast does not
    (about 6x faster at M = 100).
    """
    shape = a.shape
    m = shape[-1]
    rows = a.reshape(-1, m)
    if rows.size * m <= 20_000:  # small: one broadcast beats selecting the live rows
        return np.minimum.reduce(rows[:, :, None] + w[None, :, :], axis=1).reshape(shape)
    finite = np.isfinite(rows)
    live = np.flatnonzero(finite.any(axis=1))
    out = np.full(rows.shape, np.inf)
    if live.size == 0:
        return out.reshape(shape)
    sub = rows[live] if live.size < rows.shape[0] else rows
    acc = np.full(sub.shape, np.inf)
    tmp = np.empty(sub.shape)
    for pi in np.flatnonzero(finite[live].any(axis=0)).tolist():
        np.add(sub[:, pi : pi + 1], w[pi], out=tmp)
        np.minimum(acc, tmp, out=acc)
    out[live] = acc
    return out.reshape(shape)


def _shortest_step(
    neighbours: Sequence[tuple[int, Iterable[int]]],
    dist: list[list[float]],
    rounds: list[list[int]],
    w: list[float],
    d: float,
    k: int,
) -> tuple[int, int] | None:
    """The neighbour ``<p, q'>`` of a state of cost ``d`` settled in round ``k`` on one of
    its shortest paths (``dist[q'][p] + w[p] == d``), for the walks of
    :meth:`Product.path_to` and :meth:`Product.path_from`: the first one settled in an
    earlier round, else the first over a move of positive cost, else ``None``.

    Parameters
    ----------
    neighbours
        ``(q', regions p)`` to look at, in order.
    dist, rounds
        The search's costs and rounds (Python lists, ``[q][p]``).
    w
        ``W`` between the state's region and each region ``p``.
    d, k
        The state's cost and round.
    """
    for earlier in (True, False):
        for q1, regions in neighbours:
            d1, r1 = dist[q1], rounds[q1]
            for p in regions:
                wp = w[p]
                if (r1[p] < k if earlier else wp > 0) and d1[p] + wp == d:
                    return q1, p
    return None
