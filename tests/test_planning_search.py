"""The optimal accepting run (planning/search.py, Section IV-D1): cycle costs against the
product written out state by state (tests/reference.py), plans whose costs are the lengths
of their words and whose words Spot's word automata accept (Eq. (3))."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot import spot_adapter
from mascot.errors import InfeasibleTaskError
from mascot.planning import (
    Product,
    StartState,
    TransitionSystem,
    cycle_costs,
    optimal_run,
    plan_from_costs,
    plan_task,
)
from mascot.workspace import Region, Workspace

from .reference import dijkstra, product_successors
from .strategies import formulas, layouts

SETTINGS = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def products(draw):
    ws, start = draw(layouts(max_regions=4))
    f = draw(formulas(ws.names))
    if draw(st.booleans()):  # a patrol of two regions too: a loop that costs something
        f = f"GF {ws.names[0]} & GF {ws.names[1]} & ({f})"
    aut = spot_adapter.translate(f)
    return ws, start, f, aut, Product(aut, TransitionSystem(ws))


def _brute_cycle_costs(aut, ws, objective: str, weight: float) -> np.ndarray:
    """``C(s) = w * min_f D(s, f) + D+(f, s)`` over accepting ``f`` (``s = f`` only, for the
    restricted objective), every ``D`` a Dijkstra on the explicit product."""
    m = len(ws.regions)
    nodes = [(q, p) for q in range(aut.num_states) for p in range(m)]

    def edges(n):
        return product_successors(aut, ws, n)

    from_node = {n: dijkstra({n: 0.0}, edges) for n in nodes}
    plus = {  # D+(f, .): at least one transition
        f: dijkstra({n: c for n, c in edges(f)}, edges) for f in nodes if f[0] in aut.accepting
    }
    cost = np.full((aut.num_states, m), np.inf)
    for s in nodes:
        for f, d_plus in plus.items():
            if objective == "restricted":
                c = d_plus.get(s, math.inf) if s == f else math.inf
            else:
                c = from_node[s].get(f, math.inf) + d_plus.get(s, math.inf)
            cost[s] = min(cost[s], weight * c)
    return cost


@SETTINGS
@given(products(), st.sampled_from(["optimal", "restricted"]), st.sampled_from([0.5, 1.0, 3.0]))
def test_cycle_costs_are_the_cheapest_accepting_cycles(inst, objective, weight):
    ws, _, _, aut, prod = inst
    got = cycle_costs(prod, suffix_weight=weight, objective=objective).cost
    want = _brute_cycle_costs(aut, ws, objective, weight)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], rtol=1e-9)


@SETTINGS
@given(products(), st.sampled_from([0.5, 1.0, 3.0]))
def test_a_plan_costs_the_length_of_its_word_and_satisfies_its_task(inst, weight):
    ws, start, f, aut, prod = inst
    try:
        plan = optimal_run(prod, StartState.initial(ws, start, aut.initial), suffix_weight=weight)
    except InfeasibleTaskError:
        return  # test_planning.py judges infeasibility with Spot
    centre = {r.name: r.center for r in ws.regions}
    walk = [start, *(centre[r] for r in plan.prefix), centre[plan.suffix[0]]]
    loop = [centre[r] for r in (*plan.suffix, plan.suffix[0])]
    assert plan.prefix_cost == pytest.approx(sum(map(math.dist, walk, walk[1:])), rel=1e-9)
    assert plan.suffix_cost == pytest.approx(sum(map(math.dist, loop, loop[1:])), rel=1e-9)
    assert plan.cost == pytest.approx(plan.prefix_cost + weight * plan.suffix_cost, rel=1e-12)
    assert len(plan.prefix_states) == len(plan.prefix)
    assert len(plan.suffix_states) == len(plan.suffix)
    assert spot_adapter.accepts_lasso(f, *plan.word())


@SETTINGS
@given(products(), st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)))
def test_cycle_costs_serve_every_start(inst, other):
    """``C`` does not depend on the start: one set of cycle costs gives the plan a fresh
    search gives, from any start."""
    ws, _, _, aut, prod = inst
    cycles = cycle_costs(prod)
    start = StartState.initial(ws, other, aut.initial)
    try:
        fresh = optimal_run(prod, start)
    except InfeasibleTaskError:
        with pytest.raises(InfeasibleTaskError):
            plan_from_costs(prod, start, cycles)
        return
    assert plan_from_costs(prod, start, cycles) == fresh


def test_the_plan_of_a_two_region_patrol():
    """From (0, -1), ``GF r0 & GF r1`` patrols r0 and r1, entering at the nearer r0."""
    plan = plan_task(_ws(), (0.0, -1.0), "GF r0 & GF r1")
    assert (plan.prefix, plan.suffix) == ((), ("r0", "r1"))
    assert plan.prefix_cost == pytest.approx(math.sqrt(2.0))
    assert plan.suffix_cost == pytest.approx(2.0 * math.hypot(2.0, 0.5))
    heavy = plan_task(_ws(), (0.0, -1.0), "GF r0 & GF r1", suffix_weight=3.0)
    assert heavy.cost == pytest.approx(math.sqrt(2.0) + 3.0 * 2.0 * math.hypot(2.0, 0.5))
    assert plan.notation("tau_1") == "tau_1 = p0 (r0 r1)^w"
    assert plan.word() == ([None], ["r0", "r1"])
    assert plan.to_dict() == {"prefix": [], "suffix": ["r0", "r1"]}


@pytest.mark.parametrize(
    "kwargs, match",
    [({"suffix_weight": 0.0}, "suffix_weight must be > 0"), ({"objective": "best"}, "objective")],
)
def test_bad_search_arguments_are_refused(kwargs, match):
    prod = Product(spot_adapter.translate("GF r0"), TransitionSystem(_ws()))
    with pytest.raises(ValueError, match=match):
        cycle_costs(prod, **kwargs)


def _ws() -> Workspace:
    return Workspace(
        (0.0, 0.0), 3.0, (Region("r0", (-1.0, 0.0), 0.3), Region("r1", (1.0, 0.5), 0.3))
    )
