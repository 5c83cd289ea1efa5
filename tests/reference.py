"""An independent, exhaustive reference for the product and the optimal lasso (for tests
only).

Builds the product of Definition 3 explicitly and runs textbook Dijkstra (heapq) from the
start, from every product state and from every accepting state: no code shared with
mascot.planning. Exponential in nothing, but slow: small instances only.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

Node = tuple[int, int]
"""A product state ``<pi, q>`` as the pair ``(q, pi)``, as mascot.planning stores it."""


def product_successors(aut, ws, node: Node) -> list[tuple[Node, float]]:
    """Definition 3: ``<pi_c, q_m> -> <pi_d, q_n>`` iff ``q_n in delta(q_m, L(pi_c))``, at
    cost ``W(pi_c, pi_d)``, the distance between the centres."""
    q, p = node
    col = aut.column(ws.regions[p].name)
    return [
        ((q2, p2), math.dist(ws.regions[p].center, r.center))
        for q2 in aut.succ[q][col]
        for p2, r in enumerate(ws.regions)
    ]


def product_predecessors(aut, ws, node: Node) -> list[tuple[Node, float]]:
    """The transitions of Definition 3 into ``node``, by scanning every state."""
    nodes = [(q, p) for q in range(aut.num_states) for p in range(len(ws.regions))]
    return [(n, c) for n in nodes for m, c in product_successors(aut, ws, n) if m == node]


def dijkstra(sources: dict[Node, float], edges) -> dict[Node, float]:
    """Cheapest cost of every node reachable from ``sources`` (node -> starting cost) along
    ``edges(node) -> [(node, cost), ...]``."""
    best: dict[Node, float] = {}
    heap = [(c, n) for n, c in sources.items()]
    heapq.heapify(heap)
    while heap:
        c, n = heapq.heappop(heap)
        if n in best:
            continue
        best[n] = c
        for m, w in edges(n):
            if m not in best:
                heapq.heappush(heap, (c + w, m))
    return best


def optimal_lasso_cost(aut, ws, start, *, objective="optimal", weight=1.0):
    """min over lassos of cost(prefix) + weight * cost(loop), or inf."""
    m = len(ws.regions)
    centers = np.array([r.center for r in ws.regions])
    dist = lambda a, b: math.dist(centers[a], centers[b])  # noqa: E731
    cols = [aut.column(r.name) for r in ws.regions]
    at = ws.region_at(start)
    c0 = aut.column(None if at is None else ws.regions[at].name)

    def succ(node):
        if node == "init":
            for q in aut.initial:
                for q2 in aut.succ[q][c0]:
                    for p in range(m):
                        yield (q2, p), math.dist(start, centers[p])
        else:
            q, p = node
            for q2 in aut.succ[q][cols[p]]:
                for p2 in range(m):
                    yield (q2, p2), dist(p, p2)

    def dijkstra(sources):
        best = {}
        heap = [(c, i, n) for i, (n, c) in enumerate(sources)]
        heapq.heapify(heap)
        k = len(heap)
        while heap:
            c, _, n = heapq.heappop(heap)
            if n in best:
                continue
            best[n] = c
            for n2, w in succ(n):
                if n2 not in best:
                    k += 1
                    heapq.heappush(heap, (c + w, k, n2))
        return best

    d_init = dijkstra(list(succ("init")))
    accepting = [n for n in d_init if n[0] in aut.accepting]
    plus = {f: dijkstra(list(succ(f))) for f in accepting}  # at least one step
    best = math.inf
    if objective == "restricted":
        for f in accepting:
            if f in plus[f]:
                best = min(best, d_init[f] + weight * plus[f][f])
        return best
    for s, ds in d_init.items():
        from_s = dijkstra([(s, 0.0)])
        for f in accepting:
            if f in from_s and s in plus[f]:
                best = min(best, ds + weight * (from_s[f] + plus[f][s]))
    return best
