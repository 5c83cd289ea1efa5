"""The optimal accepting run with prefix-suffix structure (Section IV-D1).

An accepting run of the product is a lasso ``R = R_pre (R_suf)^omega``: a path from the
start to a product state ``s`` and a cycle through ``s`` that visits an accepting state
``f``. Its cost is ``cost(R_pre) + w * cost(R_suf)`` (the paper uses ``w = 1``). The true
minimum over all such lassos is

    min_s  D(start, s) + w * C(s),   C(s) = min_{f in F} D(s, f) + D+(f, s),

where ``D+`` forbids the empty path (so ``s = f`` needs a real cycle). ``C`` depends on
the automaton and the workspace only, not on where the agent starts: it is computed once
(two batched searches, from and to every accepting product state) and reused by every
replan, which is then a single search (see :mod:`mascot.planning.adaptation`).

The restricted objective of P_MAS_TG and Algorithms 1-2 of the paper's reference [26] only
allows ``s in F`` (the suffix starts at an accepting state); ``objective="restricted"``
reproduces it for comparison. Its optimum can be higher and depends on the automaton.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .. import defaults
from ..automaton import strongly_connected_components
from ..errors import InfeasibleTaskError
from .fts import StartState
from .product import Product, Search

__all__ = ["Plan", "CycleCosts", "cycle_costs", "optimal_run", "plan_from_costs", "Objective"]

Objective = Literal["optimal", "restricted"]


@dataclass(frozen=True)
class Plan:
    """A plan ``tau = pi_0 prefix (suffix)^omega`` with its product run (Eq. (21)).

    Attributes
    ----------
    start_label
        The label read at ``pi_0`` (the region the agent starts in, or ``None``).
    prefix
        Regions to reach in order, after the start, before the loop.
    suffix
        The loop's regions, repeated forever; its first region follows the prefix.
    prefix_states, suffix_states
        The automaton state on arrival at each prefix/suffix region (the product run).
    prefix_cost, suffix_cost
        ``cost(R_pre)`` (from the start point through the first suffix region) and
        ``cost(R_suf)`` (the loop, closing edge included).
    cost
        ``prefix_cost + suffix_weight * suffix_cost``.
    """

    start_position: tuple[float, float]
    start_label: str | None
    prefix: tuple[str, ...]
    suffix: tuple[str, ...]
    prefix_states: tuple[int, ...]
    suffix_states: tuple[int, ...]
    prefix_cost: float
    suffix_cost: float
    suffix_weight: float
    cost: float

    def notation(self, name: str = "tau") -> str:
        """The paper's notation, e.g. ``tau_2 = R3 (R2 R5)^w``.

        Parameters
        ----------
        name
            The plan's symbol, e.g. ``tau_2``.
        """
        head = [self.start_label] if self.start_label is not None else ["p0"]
        pre = " ".join(head + list(self.prefix))
        return f"{name} = {pre} ({' '.join(self.suffix)})^w"

    def word(self) -> tuple[list[str | None], list[str]]:
        """The trace as a lasso of labels: ``([L(pi_0), *prefix], suffix)``."""
        return [self.start_label, *self.prefix], list(self.suffix)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready ``{"prefix": [...], "suffix": [...]}`` in region names."""
        return {"prefix": list(self.prefix), "suffix": list(self.suffix)}


@dataclass(frozen=True)
class _CycleGroup:
    """Batched cycle searches inside one strongly connected part of the automaton."""

    product: Product | None  # the product restricted to the component's states
    states: np.ndarray  # component state -> automaton state
    sources: np.ndarray  # accepting product states f, flat in the restricted product
    fwd: Search | None  # D+(f, .) for every f (leading axis); None: self-loop everywhere
    bwd: Search | None  # D(., f) for every f (optimal objective only)


@dataclass(frozen=True)
class CycleCosts:
    """``C(s)`` for every product state ``s = <pi, q>`` and how to rebuild its cycle.

    ``cost[q, pi]`` is ``w * min_f (D(s, f) + D+(f, s))`` (``inf`` when no accepting cycle
    passes through ``s``). A product cycle projects onto a cycle of the automaton, so it
    stays inside one strongly connected component; the searches run per component that
    holds an accepting state, on that component's states only.
    """

    cost: np.ndarray
    group: np.ndarray  # component index per product state (-1: none)
    source: np.ndarray  # best f per product state, as an index into that group's sources
    groups: tuple[_CycleGroup, ...]
    suffix_weight: float
    objective: str
    product: Product = field(repr=False)


def cycle_costs(
    product: Product,
    *,
    suffix_weight: float = defaults.SUFFIX_WEIGHT,
    objective: Objective = defaults.OBJECTIVE,
) -> CycleCosts:
    """Cost of the cheapest accepting cycle through every product state.

    Per strongly connected component of the automaton that holds an accepting state, two
    batched searches over its accepting product states ``f = <pi_f, q_f>``: forward from
    the successors of ``f`` (``D+(f, .)``) and backward to ``f`` (``D(., f)``).

    Parameters
    ----------
    product
        The product automaton ``P_i`` (Definition 3).
    suffix_weight
        The weight ``gamma`` of the suffix cost in the plan cost (Eq. (3)).
    objective
        ``optimal`` (Eq. (3) over every accepting lasso) or ``restricted`` (the suffix starts at an
        accepting state, as P_MAS_TG).
    """
    if suffix_weight <= 0:
        raise ValueError(f"suffix_weight must be > 0, got {suffix_weight}")
    if objective not in ("optimal", "restricted"):
        raise ValueError(f"objective must be 'optimal' or 'restricted', got {objective!r}")
    aut = product.automaton
    q_n, m = product.num_states, product.num_regions
    cost = np.full((q_n, m), np.inf)
    group = np.full((q_n, m), -1, dtype=np.intp)
    source = np.full((q_n, m), -1, dtype=np.intp)
    groups: list[_CycleGroup] = []
    used_columns = set(product.columns.tolist())
    for comp in strongly_connected_components(aut.graph(used_columns)):
        acc = [i for i, q in enumerate(comp) if q in aut.accepting]
        if not acc:
            continue
        if len(comp) == 1 and all(comp[0] in aut.succ[comp[0]][c] for c in used_columns):
            # An accepting state that loops on every label (the "done" state of a co-safe
            # task): staying put is a zero-cost accepting cycle at every region.
            q = comp[0]
            cost[q] = 0.0
            group[q] = len(groups)
            source[q] = np.arange(m)
            groups.append(
                _CycleGroup(None, np.array(comp, dtype=np.intp), np.arange(m), None, None)
            )
            continue
        # the product restricted to the component (the whole product when it is all of it)
        sub = product if len(comp) == q_n else Product(aut.restrict(comp), product.fts)
        k = len(comp)
        f_idx = (np.array(acc, dtype=np.intp)[:, None] * m + np.arange(m)[None, :]).ravel()
        n_src = f_idx.size
        flat = np.full((n_src, k * m), np.inf)
        flat[np.arange(n_src), f_idx] = 0.0
        # one source per row, as a (n_src, k, m) block of the product's states
        onehot = flat.reshape(n_src, k, m)
        fwd = sub.forward(sub.step(onehot))  # D+(f, .)
        bwd = None
        if objective == "restricted":
            total = np.full((n_src, k * m), np.inf)
            total[np.arange(n_src), f_idx] = fwd.dist.reshape(n_src, -1)[np.arange(n_src), f_idx]
        else:
            bwd = sub.backward(onehot)  # D(., f)
            total = (fwd.dist + bwd.dist).reshape(n_src, -1)
        best = np.argmin(total, axis=0)
        val = total[best, np.arange(k * m)].reshape(k, m)
        states = np.array(comp, dtype=np.intp)
        better = val * suffix_weight < cost[states]
        rows, cols = np.nonzero(better)
        cost[states[rows], cols] = suffix_weight * val[rows, cols]
        group[states[rows], cols] = len(groups)
        source[states[rows], cols] = best.reshape(k, m)[rows, cols]
        groups.append(_CycleGroup(sub, states, f_idx, fwd, bwd))
    return CycleCosts(cost, group, source, tuple(groups), suffix_weight, objective, product)


def optimal_run(
    product: Product,
    start: StartState,
    *,
    suffix_weight: float = defaults.SUFFIX_WEIGHT,
    objective: Objective = defaults.OBJECTIVE,
    agent: str | None = None,
) -> Plan:
    """The optimal accepting run of ``product`` from ``start`` and its plan (Section IV-D1).

    Parameters
    ----------
    product
        The product automaton ``P_i`` (Definition 3).
    start
        The start state ``pi_0`` and the automaton states the run starts from.
    suffix_weight
        The weight ``gamma`` of the suffix cost in the plan cost (Eq. (3)).
    objective
        ``optimal`` (Eq. (3) over every accepting lasso) or ``restricted`` (the suffix starts at an
        accepting state, as P_MAS_TG).
    agent
        The agent's id, for the log and the plan (``None``: anonymous).

    Raises
    ------
    InfeasibleTaskError
        When no accepting run exists.
    """
    cyc = cycle_costs(product, suffix_weight=suffix_weight, objective=objective)
    return plan_from_costs(product, start, cyc, agent=agent)


def plan_from_costs(
    product: Product,
    start: StartState,
    cycles: CycleCosts,
    *,
    exit_state: np.ndarray | None = None,
    agent: str | None = None,
) -> Plan:
    """Best lasso from ``start`` given the cycle costs of a (possibly other) product.

    Parameters
    ----------
    product
        The product the prefix runs in.
    cycles
        Cycle costs; ``cycles.product`` is where the loop runs.
    exit_state
        For a prefix product other than ``cycles.product`` (the layered intersection of
        Definition 5): ``exit_state[q]`` is the state of ``cycles.product`` that prefix state
        ``q`` continues as, or ``-1`` where the loop may not start (not the last layer).
        ``None`` means both are the same product.
    start
        The start state ``pi_0`` and the automaton states the run starts from.
    agent
        The agent's id, for the log and the plan (``None``: anonymous).
    """
    m = product.num_regions
    init = product.arrivals_from(start)
    search = product.forward(init)
    if exit_state is None:
        exit_map = np.arange(product.num_states)
        exit_cost = cycles.cost
    else:
        exit_map = np.asarray(exit_state, dtype=np.intp)
        exit_cost = np.full((product.num_states, m), np.inf)
        ok = exit_map >= 0
        exit_cost[ok] = cycles.cost[exit_map[ok]]
    total = search.dist + exit_cost
    flat = int(np.argmin(total))
    if not np.isfinite(total.flat[flat]):
        raise InfeasibleTaskError(agent, product.automaton.formula)
    q_s, pi_s = divmod(flat, m)
    prefix_nodes = product.path_to(search, q_s, pi_s)  # ends at s
    loop_nodes = _loop(cycles, int(exit_map[q_s]), pi_s)
    # Zero-cost self-loops <pi, q> -> <pi, q'> only let the automaton read L(pi) again;
    # the agent stays put. Drop them from the projection (cost unchanged).
    loop_nodes = _destutter(loop_nodes, cyclic=True)
    pre = _destutter(prefix_nodes[:-1], cyclic=False)
    if pre and pre[-1][1] == pi_s and exit_map[pre[-1][0]] >= 0:
        # A self-loop into the loop's first region, already in the last layer: drop it.
        # Outside the last layer it is the step that meets the last contingent task, and
        # the prefix keeps it so that it alone shows where every task is met.
        pre.pop()
    prefix_nodes = [*pre, prefix_nodes[-1]]
    names = product.fts.names
    w = product.weights
    pos = np.asarray(start.position, dtype=float)
    d0 = product.fts.workspace.distances_from(pos)
    pre_cost = float(d0[prefix_nodes[0][1]])
    for (_, a), (_, b) in zip(prefix_nodes, prefix_nodes[1:], strict=False):
        pre_cost += float(w[a, b])
    regions = [p for _, p in loop_nodes]
    suf_cost = float(sum(w[a, b] for a, b in zip(regions, regions[1:] + regions[:1], strict=True)))
    weight = cycles.suffix_weight
    return Plan(
        start_position=(float(pos[0]), float(pos[1])),
        start_label=start.label,
        prefix=tuple(names[p] for _, p in prefix_nodes[:-1]),
        suffix=tuple(names[p] for p in regions),
        prefix_states=tuple(q for q, _ in prefix_nodes[:-1]),
        suffix_states=tuple(q for q, _ in loop_nodes),
        prefix_cost=pre_cost,
        suffix_cost=suf_cost,
        suffix_weight=weight,
        cost=pre_cost + weight * suf_cost,
    )


def _destutter(nodes: list[tuple[int, int]], *, cyclic: bool) -> list[tuple[int, int]]:
    """Drop each product state whose region repeats the previous one (keep the first)."""
    out: list[tuple[int, int]] = []
    for node in nodes:
        if not out or out[-1][1] != node[1]:
            out.append(node)
    if cyclic:
        while len(out) > 1 and out[-1][1] == out[0][1]:
            out.pop()
    return out


def _loop(cycles: CycleCosts, q_s: int, pi_s: int) -> list[tuple[int, int]]:
    """The accepting cycle ``s -> f -> s`` as product states, starting at ``s``."""
    g = cycles.groups[int(cycles.group[q_s, pi_s])]
    if g.fwd is None or g.product is None:
        return [(q_s, pi_s)]  # the zero-cost self-loop
    b = int(cycles.source[q_s, pi_s])
    m = cycles.product.num_regions
    sub_q = int(np.flatnonzero(g.states == q_s)[0])
    f_q, f_pi = divmod(int(g.sources[b]), m)
    if g.bwd is None or (sub_q, pi_s) == (f_q, f_pi):
        to_f = [(sub_q, pi_s)]  # restricted objective: s is f
    else:
        to_f = g.product.path_from(Search(g.bwd.dist[b], g.bwd.rounds[b]), sub_q, pi_s)
    back = g.product.path_to(Search(g.fwd.dist[b], g.fwd.rounds[b]), sub_q, pi_s)
    return [(int(g.states[q]), p) for q, p in to_f + back[:-1]]
