"""Plan adaptation (Section IV-D2) judged by Spot: Lemmas 3-4, Theorems 2-3, Case III."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mascot import spot_adapter
from mascot.errors import InfeasibleTaskError
from mascot.planning.adaptation import Planner, intersection
from mascot.workspace import Region, Workspace

from .strategies import cosafe_formulas, layouts

LOCAL_TASKS = [
    "GF {0} & GF {1}",
    "F({0} & F {1})",
    "GF {0} & G !{2}",
    "FG {1}",
    "F {0} & GF {1}",
]


@st.composite
def adaptation_runs(draw):
    """A layout, a local task, and a sequence of operations on the agent's planner:
    ('service', formula) arrivals and ('visit', follow_plan?, region index) region entries."""
    ws, start = draw(layouts(min_regions=3, max_regions=4))
    names = ws.names
    task = draw(st.sampled_from(LOCAL_TASKS)).format(*names)
    ops = draw(
        st.lists(
            st.one_of(
                st.tuples(st.just("service"), cosafe_formulas(names)),
                st.tuples(st.just("visit"), st.booleans(), st.integers(0, len(names) - 1)),
            ),
            min_size=1,
            max_size=8,
        )
    )
    return ws, start, task, ops


class Agent:
    """Drives a Planner like the agent does, keeping the trace for the judge."""

    def __init__(self, ws, start, task):
        self.ws = ws
        self.planner = Planner("a", ws, task, start)
        self.task = task
        i = ws.region_at(start)
        self.trace = [None if i is None else ws.regions[i].name]  # L(pi_0)
        self.position = start
        self.receipt = {}  # key -> index into trace where the task's trace starts
        self.formula = {}
        self.finished = []  # (key, trace length at finish)
        self.t = 0.0

    def label_here(self):
        i = self.ws.region_at(self.position)
        return None if i is None else self.ws.regions[i].name

    def add(self, key, formula):
        # a task's trace starts with the label of where the agent is (region or none),
        # then every region entered after the receipt
        self.receipt[key] = (len(self.trace), self.label_here())
        done = self.planner.add_task(key, key, "service", "p", formula, self.t, self.position)
        self.formula[key] = formula
        for f in done:
            self.finished.append((f.key, len(self.trace)))

    def visit(self, region):
        self.t += 1.0
        self.position = self.ws.regions[self.ws.index(region)].center
        self.trace.append(region)
        for f in self.planner.on_region(region, self.t, self.position):
            self.finished.append((f.key, len(self.trace)))

    def task_trace(self, key, upto=None):
        after, here = self.receipt[key]
        return [here, *self.trace[after:upto]]


def _run(ws, start, task, ops, check):
    ag = Agent(ws, start, task)
    n = 0
    for op in ops:
        if op[0] == "service":
            key = f"s{n}"
            n += 1
            if not ag.planner.can_accept(op[1], ag.position):
                before = (ag.planner.plan, ag.planner.progress)
                with pytest.raises(InfeasibleTaskError):
                    ag.planner.add_task(key, key, "service", "p", op[1], ag.t, ag.position)
                assert (ag.planner.plan, ag.planner.progress) == before  # unchanged
                continue
            ag.add(key, op[1])
        else:
            _, follow, idx = op
            region = ag.planner.next_goal() if follow else ws.names[idx]
            if not follow and not ag.planner.local.step(
                ag.planner.progress.local, ag.planner.local.column(region)
            ):
                continue  # a region the local task forbids (the controller never goes there)
            try:
                ag.visit(region)
            except InfeasibleTaskError:
                return ag  # a detour the local task cannot recover from (e.g. F G r)
        check(ag)
    return ag


def _judge(ag):
    plan = ag.planner.plan
    # (i) Lemma 3/4, Theorem 1: the whole trace since t = 0 then the new plan is a word of
    # the local task.
    assert spot_adapter.accepts_lasso(ag.task, ag.trace + list(plan.prefix), list(plan.suffix))
    pending = {t.key for t in ag.planner.pending()}
    for key in pending:
        # (ii) Theorem 2: the task's trace since receipt, then the new plan's prefix, is a
        # good prefix of the service formula.
        tr = ag.task_trace(key) + list(plan.prefix)
        assert spot_adapter.prefix_verdict(ag.formula[key], tr) == "satisfied", (key, tr)
        # ... and its trace so far is not yet one (else it would have finished)
        assert spot_adapter.prefix_verdict(ag.formula[key], ag.task_trace(key)) != "satisfied"
    # (iv) finish events fire exactly when the trace since receipt first became a good prefix
    for key, at in ag.finished:
        tr = ag.task_trace(key, upto=at)
        assert spot_adapter.prefix_verdict(ag.formula[key], tr) == "satisfied"
        if len(tr) > 1:
            assert spot_adapter.prefix_verdict(ag.formula[key], tr[:-1]) != "satisfied"


TIE = (
    Workspace(
        (0.0, 0.0),
        3.0,
        (
            Region("r0", (0.0, 0.0), 0.1),
            Region("r1", (2.85, 0.0), 0.1),
            Region("r2", (0.5633, 0.0), 0.1),
        ),
    ),
    (1.649100133406095, 0.0),
    "F(r0 & F r1)",
    [("service", "F(r0)")],
)
"""Found by hypothesis: the start, r2 and r0 on a line, so that r0 costs the same direct and
by way of r2 but for an ulp; the later, cheaper round left ``<r1, q>``'s cost as it was and
the walk back needed a predecessor of the same round (Product.path_to)."""


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(adaptation_runs())
@example(TIE)
def test_adaptation_keeps_every_task(run):
    ws, start, task, ops = run
    try:
        Planner("a", ws, task, start)
    except InfeasibleTaskError:
        return
    _run(ws, start, task, ops, _judge)


def _line():
    from mascot.workspace import Region, Workspace

    regions = tuple(Region(f"R{i}", (-2.0 + i, 0.0), 0.3) for i in range(5))
    return Workspace((0.0, 0.0), 3.0, regions)


def test_layers_are_in_receipt_order_and_accept_only_in_the_last():
    """Definition 5: layer c -> c + 1 only when task c is done; F in the last layer only."""
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (0.0, 1.0))
    p.add_task("k1", "S1", "service", "b", "F R4", 0.0, (0.0, 1.0))
    p.add_task("k2", "S2", "service", "c", "F R3", 0.0, (0.0, 1.0))
    aut, exit_state = intersection(p.local, p.progress)
    assert [t.name for t in p.pending()] == ["S1", "S2"]
    for q in aut.accepting:
        assert exit_state[q] >= 0  # last layer
    # walk the planned prefix and watch the layer index
    tasks = p.pending()
    names = [t.name for t in tasks]
    finished = []
    for region in p.plan.prefix:
        for f in p.on_region(region, 1.0, ws.regions[ws.index(region)].center):
            finished.append(f.name)
    assert sorted(finished) == sorted(names)
    assert not p.pending()


def test_incidental_service_is_reported_when_met():
    """A later request met on the way is done when its trace is a good prefix, even if
    an earlier layer is still open (Definition 5 (ii): every component reads every label)."""
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (-2.0, 0.0))  # starts in R0
    p.add_task("k1", "far", "service", "b", "F R4", 0.0, (-2.0, 0.0))
    p.add_task("k2", "near", "service", "c", "F R2", 0.0, (-2.0, 0.0))
    done = p.on_region("R2", 1.0, (0.0, 0.0))
    assert [d.name for d in done] == ["near"]
    assert [t.name for t in p.pending()] == ["far"]


def test_request_met_where_the_agent_is_finishes_at_once():
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (1.0, 0.0))  # inside R3
    before = p.plan
    done = p.add_task("k", "S", "service", "b", "F R3", 2.5, (1.0, 0.0))
    assert [(d.name, d.t) for d in done] == [("S", 2.5)]
    assert not p.pending() and p.plan == before


def test_case_iii_second_request_from_the_same_neighbour():
    """Case III: after a neighbour's request is finished, its next one is the newest layer."""
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (0.0, 1.0))
    p.add_task("b#1", "Sb", "service", "b", "F R4", 0.0, (0.0, 1.0))
    p.add_task("c#1", "Sc", "service", "c", "F R3", 0.0, (0.0, 1.0))
    p.on_region("R4", 1.0, (2.0, 0.0))  # b's first request done
    assert [t.key for t in p.pending()] == ["c#1"]
    p.add_task("b#2", "Sb", "service", "b", "F R2", 2.0, (2.0, 0.0))
    assert [t.key for t in p.pending()] == ["c#1", "b#2"]  # moved to the last layer
    # an unfinished earlier request is never dropped by a new one from the same neighbour
    p.add_task("b#3", "Sb", "service", "b", "F R0", 3.0, (2.0, 0.0))
    assert [t.key for t in p.pending()] == ["c#1", "b#2", "b#3"]
    # and a duplicate (same key) is idempotent
    p.add_task("b#3", "Sb", "service", "b", "F R0", 3.0, (2.0, 0.0))
    assert len(p.pending()) == 3


def test_infeasible_request_is_refused_and_nothing_changes():
    ws = _line()
    p = Planner("a", ws, "GF R0 & G !R4", (0.0, 1.0))
    before = (p.plan, p.progress, p.cursor)
    assert not p.can_accept("F R4", (0.0, 1.0))
    with pytest.raises(InfeasibleTaskError):
        p.add_task("k", "S", "service", "b", "F R4", 1.0, (0.0, 1.0))
    assert (p.plan, p.progress, p.cursor) == before
    assert p.can_accept("F R3", (0.0, 1.0))


def test_replan_starts_where_the_agent_is():
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (0.0, 1.0))
    p.add_task("k", "S", "service", "b", "F R4", 0.0, (1.9, -1.0))
    assert p.plan.start_position == (1.9, -1.0)
    assert p.next_goal() == "R4"


def test_formation_task_of_the_leader_is_a_layer():
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (0.0, 1.0))
    p.add_task("F#1", "F", "formation", "f", "F R3", 0.0, (0.0, 1.0))
    assert p.next_goal() == "R3"
    (done,) = p.on_region("R3", 1.0, (1.0, 0.0))
    assert (done.kind, done.peer) == ("formation", "f")


def test_lead_goals_are_the_plan_with_the_formation_task_until_it_is_done():
    """What a formation request carries (docs/control.md 9.11): the goals the plan would
    visit with the task added, cut where the task is done; the planner is unchanged."""
    ws = _line()
    p = Planner("a", ws, "GF R0 & GF R1", (0.0, 1.0))
    before = (p.plan, p.progress)
    goals = p.lead_goals("F(R3 & F R4)", (0.0, 1.0))
    assert goals and goals[-1] == "R4" and "R3" in goals
    assert goals.index("R3") < len(goals) - 1
    assert (p.plan, p.progress) == before
    # met where the agent is: nothing to lead to
    inside = ws.regions[ws.index("R2")].center
    q = Planner("a", ws, "GF R0 & GF R1", inside)
    assert q.lead_goals("F R2", inside) == ()
