"""Plans on random layouts and formulas, judged by Spot and by an exhaustive search."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot import spot_adapter
from mascot.errors import InfeasibleTaskError
from mascot.planning import Product, StartState, TransitionSystem, optimal_run, plan_task
from mascot.planning.words import canonical_lasso, same_word

from .reference import optimal_lasso_cost
from .strategies import cosafe_formulas, formulas, layouts

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def instances(draw, cosafe=False):
    ws, start = draw(layouts(max_regions=4))
    names = ws.names
    f = draw(cosafe_formulas(names) if cosafe else formulas(names))
    return ws, start, f


def _start_label(ws, start):
    i = ws.region_at(start)
    return None if i is None else ws.regions[i].name


@pytest.mark.slow
@settings(SETTINGS, max_examples=100)
@given(instances(), st.sampled_from(["optimal", "restricted"]))
def test_plan_is_word_and_optimal(inst, objective):
    ws, start, f = inst
    aut = spot_adapter.translate(f)
    ref = optimal_lasso_cost(aut, ws, start, objective=objective)
    try:
        plan = optimal_run(
            Product(aut, TransitionSystem(ws)),
            StartState.initial(ws, start, aut.initial),
            objective=objective,
        )
    except InfeasibleTaskError:
        assert math.isinf(ref)
        # Spot, on its own, finds no trace of the transition system that satisfies f
        assert not spot_adapter.satisfiable_on(f, _start_label(ws, start), ws.names)
        return
    assert plan.cost == pytest.approx(ref, rel=1e-9, abs=1e-9)
    assert spot_adapter.accepts_lasso(f, *plan.word())
    assert plan.start_label == _start_label(ws, start)


@SETTINGS
@given(instances(cosafe=True))
def test_cosafe_plan_ends_staying_put(inst):
    """sc-LTL tasks: the loop is one region, the agent stays there (cost 0), like tau_3."""
    ws, start, f = inst
    try:
        plan = plan_task(ws, start, f)
    except InfeasibleTaskError:
        assert not spot_adapter.satisfiable_on(f, _start_label(ws, start), ws.names)
        return
    assert len(plan.suffix) == 1
    assert plan.suffix_cost == 0.0
    assert spot_adapter.accepts_lasso(f, *plan.word())


def test_infeasible_task_is_reported_with_agent():
    ws, start = _tiny()
    with pytest.raises(InfeasibleTaskError, match=r"agent 7: task 'F r1 & G !r1' is infeasible"):
        plan_task(ws, start, "F r1 & G !r1", agent="7")


def test_suffix_weight_changes_the_tradeoff():
    """w > 1 makes the loop dearer: the cost function is prefix + w * suffix."""
    ws, start = _tiny()
    p1 = plan_task(ws, start, "GF r0 & GF r1")
    p3 = plan_task(ws, start, "GF r0 & GF r1", suffix_weight=3.0)
    assert p3.cost == pytest.approx(p3.prefix_cost + 3.0 * p3.suffix_cost)
    assert p3.cost >= p1.cost


def test_canonical_lasso():
    assert canonical_lasso(["a", "b"], ["b", "a", "b"]) == ((), ("a", "b"))
    assert canonical_lasso(["x", "x", "y"], ["y"]) == (("x",), ("y",))
    assert canonical_lasso([], ["a", "b", "a", "b"]) == ((), ("a", "b"))
    assert same_word((["c"], ["a", "b"]), (["c", "a"], ["b", "a"]))
    assert not same_word(([], ["a", "b"]), ([], ["a", "c"]))


def _tiny():
    from mascot.workspace import Region, Workspace

    ws = Workspace((0.0, 0.0), 3.0, (Region("r0", (-1.0, 0.0), 0.3), Region("r1", (1.0, 0.5), 0.3)))
    return ws, (0.0, -1.0)


def test_plan_task_takes_a_scenario_and_says_which_object_it_wants():
    import mascot

    sc = mascot.load_case_study()
    spec = sc.agent("1")
    by_scenario = mascot.plan_task(sc, spec.start, spec.task)
    by_geometry = mascot.plan_task(sc.workspace_geometry(), spec.start, spec.task)
    assert by_scenario.to_dict() == by_geometry.to_dict()
    with pytest.raises(TypeError, match=r"not WorkspaceSpec \(a scenario's workspace table"):
        mascot.plan_task(sc.workspace, spec.start, spec.task)
