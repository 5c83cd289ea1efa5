"""The product automaton of Definition 3 (planning/product.py), judged against the product
written out state by state (tests/reference.py): every ``<pi, q>`` and every transition
enumerated in plain Python, shortest costs by textbook Dijkstra, no code shared with the
vectorised half-steps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot import spot_adapter
from mascot.planning import Product, StartState, TransitionSystem

from .reference import Node, dijkstra, product_predecessors, product_successors
from .strategies import formulas, layouts

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def products(draw):
    """A small workspace, a start point, and the product of a random task's automaton."""
    ws, start = draw(layouts(max_regions=4))
    aut = spot_adapter.translate(draw(formulas(ws.names)))
    return ws, start, aut, Product(aut, TransitionSystem(ws))


def _label(ws, i: int) -> str:
    return ws.regions[i].name


def _finite(a: np.ndarray) -> dict[Node, float]:
    return {
        (int(q), int(p)): float(a[q, p]) for q, p in zip(*np.nonzero(np.isfinite(a)), strict=True)
    }


def _assert_costs(got: np.ndarray, want: dict[Node, float]) -> None:
    assert _finite(got).keys() == want.keys()
    for node, cost in want.items():
        assert got[node] == pytest.approx(cost, rel=1e-9, abs=1e-12), node


# ------------------------------------------------------------------------------ arrivals


@SETTINGS
@given(products())
def test_arrivals_read_the_start_label_then_go_anywhere(inst):
    """From ``pi_0``: ``q' in delta(Q_0, L(pi_0))`` at every region, at ``|p - c_pi|``."""
    ws, start, aut, prod = inst
    i = ws.region_at(start)
    col = aut.column(None if i is None else _label(ws, i))
    want = {
        (q2, p): math.dist(start, r.center)
        for q in aut.initial
        for q2 in aut.succ[q][col]
        for p, r in enumerate(ws.regions)
    }
    _assert_costs(prod.arrivals_from(StartState.initial(ws, start, aut.initial)), want)


def test_a_start_that_has_read_its_label_keeps_its_states():
    ws, start, aut, prod = _fixed()
    got = prod.arrivals_from(StartState(start, "r0", frozenset({0}), read=True))
    assert _finite(got).keys() == {(0, p) for p in range(len(ws.regions))}


# ------------------------------------------------------------------------------ searches


@SETTINGS
@given(products())
def test_forward_costs_are_the_shortest_paths_of_the_product(inst):
    ws, start, aut, prod = inst
    init = prod.arrivals_from(StartState.initial(ws, start, aut.initial))
    search = prod.forward(init)
    _assert_costs(search.dist, dijkstra(_finite(init), lambda n: product_successors(aut, ws, n)))
    for (q, p), cost in _finite(search.dist).items():  # and each path is one of the product's
        path = prod.path_to(search, q, p)
        assert path[-1] == (q, p) and np.isfinite(init[path[0]])
        total = init[path[0]]
        for a, b in zip(path, path[1:], strict=False):
            step = dict(product_successors(aut, ws, a))
            assert b in step
            total += step[b]
        assert total == pytest.approx(cost, rel=1e-9, abs=1e-12)


@SETTINGS
@given(products())
def test_backward_costs_are_the_shortest_paths_to_the_target(inst):
    """Target: stop at any accepting product state, at the cost of its region's index (an
    arbitrary non-negative stopping cost)."""
    ws, _, aut, prod = inst
    target = np.full((aut.num_states, len(ws.regions)), np.inf)
    for q in aut.accepting:
        target[q] = np.arange(len(ws.regions), dtype=float)
    search = prod.backward(target)
    _assert_costs(
        search.dist, dijkstra(_finite(target), lambda n: product_predecessors(aut, ws, n))
    )
    for (q, p), cost in _finite(search.dist).items():
        path = prod.path_from(search, q, p)
        assert path[0] == (q, p) and np.isfinite(target[path[-1]])
        total = target[path[-1]]
        for a, b in zip(path, path[1:], strict=False):
            total += dict(product_successors(aut, ws, a))[b]
        assert total == pytest.approx(cost, rel=1e-9, abs=1e-12)


def test_a_batch_of_searches_is_each_search():
    ws, start, aut, prod = _fixed()
    rng = np.random.default_rng(7)
    inits = rng.uniform(0.0, 3.0, size=(3, aut.num_states, len(ws.regions)))
    inits[rng.random(inits.shape) < 0.7] = np.inf
    batch = prod.forward(inits)
    for k in range(3):
        np.testing.assert_array_equal(batch.dist[k], prod.forward(inits[k]).dist)


# ---------------------------------------------------------------------------- half-steps


def test_read_and_move_are_their_definitions():
    """``read``: ``out[q', pi] = min{dist[q, pi] : q' in delta(q, L(pi))}``; ``read_back``
    the reverse; ``move``: ``out[q, pi'] = min_pi dist[q, pi] + W[pi, pi']``."""
    ws, _, aut, prod = _fixed()
    n, m = aut.num_states, len(ws.regions)
    rng = np.random.default_rng(3)
    dist = rng.uniform(0.0, 5.0, size=(n, m))
    dist[rng.random((n, m)) < 0.3] = np.inf
    fwd, back = np.full((n, m), np.inf), np.full((n, m), np.inf)
    for q in range(n):
        for p in range(m):
            for q2 in aut.succ[q][aut.column(_label(ws, p))]:
                fwd[q2, p] = min(fwd[q2, p], dist[q, p])
                back[q, p] = min(back[q, p], dist[q2, p])
    w = [[math.dist(a.center, b.center) for b in ws.regions] for a in ws.regions]
    moved = [[min(dist[q, p] + w[p][p2] for p in range(m)) for p2 in range(m)] for q in range(n)]
    np.testing.assert_array_equal(prod.read(dist), fwd)
    np.testing.assert_array_equal(prod.read_back(dist), back)
    np.testing.assert_allclose(prod.move(dist), moved, rtol=1e-12)


def _fixed():
    """Three regions and ``GF r0 & GF r1 & G !r2``: a two-state loop and a sink."""
    from mascot.workspace import Region, Workspace

    ws = Workspace(
        (0.0, 0.0),
        3.0,
        (
            Region("r0", (-1.0, 0.0), 0.3),
            Region("r1", (1.0, 0.5), 0.3),
            Region("r2", (0.0, 1.5), 0.3),
        ),
    )
    aut = spot_adapter.translate("GF r0 & GF r1 & G !r2")
    return ws, (0.0, -1.0), aut, Product(aut, TransitionSystem(ws))


# ------------------------------------------------------------- dense and sparse steps


@SETTINGS
@given(products(), st.integers(1, 3), st.integers(0, 2**32 - 1))
def test_dense_steps_are_the_half_steps_bit_for_bit(inst, batch, seed):
    """Below ``DENSE_LIMIT`` a search step is one min-plus product with the product's
    transition matrix; it must give the same costs and rounds, to the last bit, as the two
    half-steps (which path recovery, hence the plan, depends on)."""
    ws, _, aut, prod = inst
    rng = np.random.default_rng(seed)
    init = rng.uniform(0.0, 4.0, size=(batch, aut.num_states, len(ws.regions)))
    init[rng.random(init.shape) < 0.6] = np.inf
    pairs = (
        (prod._dense_step("forward"), lambda d: prod.move(prod.read(d))),
        (prod._dense_step("backward"), lambda d: prod.read_back(prod.move(d))),
    )
    for dense, sparse in pairs:
        for d in (init, init[0]):
            np.testing.assert_array_equal(dense(d), sparse(d))
            a, b = prod._fixpoint(d, dense), prod._fixpoint(d, sparse)
            np.testing.assert_array_equal(a.dist, b.dist)
            np.testing.assert_array_equal(a.rounds, b.rounds)


@SETTINGS
@given(products())
def test_the_dense_threshold_does_not_change_the_plan(inst):
    """``optimal_run`` with every search dense and with none: the same plan."""
    from unittest import mock

    from mascot.errors import InfeasibleTaskError
    from mascot.planning import optimal_run
    from mascot.planning import product as product_module

    ws, start, aut, _ = inst
    plans = []
    for limit in (0, 10**12):
        with mock.patch.object(product_module, "DENSE_LIMIT", limit):
            prod = Product(aut, TransitionSystem(ws))
            try:
                plans.append(optimal_run(prod, StartState.initial(ws, start, aut.initial)))
            except InfeasibleTaskError:  # infeasible: both must say so
                plans.append(None)
    assert plans[0] == plans[1]
