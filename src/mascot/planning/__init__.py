"""Discrete planning (Section IV-D): transition system, product, optimal runs, adaptation."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .. import defaults
from ..workspace import Workspace
from .fts import StartState, TransitionSystem
from .product import Product, Search
from .search import CycleCosts, Objective, Plan, cycle_costs, optimal_run, plan_from_costs

__all__ = [
    "TransitionSystem",
    "StartState",
    "Product",
    "Search",
    "Plan",
    "CycleCosts",
    "Objective",
    "cycle_costs",
    "optimal_run",
    "plan_from_costs",
    "plan_task",
]


def plan_task(
    workspace: Workspace | Any,
    start: Sequence[float],
    formula: str,
    *,
    suffix_weight: float = defaults.SUFFIX_WEIGHT,
    objective: Objective = defaults.OBJECTIVE,
    agent: str | None = None,
) -> Plan:
    """Initial plan of one agent (Section IV-D1): translate, build the product, search.

    Parameters
    ----------
    workspace
        The workspace (regions and their centres): a :class:`~mascot.workspace.Workspace`,
        or a scenario, whose ``workspace_geometry()`` it is (a scenario's ``workspace``
        table alone holds the disc, not the regions, and is refused with a ``TypeError``
        saying so).
    start
        The agent's initial position ``p_i(0)`` (m).
    formula
        The local task ``phi_i``, an LTL formula in Spot syntax.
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
        When no accepting run exists on this workspace.
    TypeError
        When ``workspace`` is neither a workspace nor a scenario.

    Examples
    --------
    >>> from mascot.planning import plan_task
    >>> from mascot.workspace import Region, Workspace
    >>> regions = (Region("A", (1.0, 0.0), 0.3), Region("B", (-1.0, 0.0), 0.3))
    >>> ws = Workspace((0.0, 0.0), 3.0, regions)
    >>> plan = plan_task(ws, (0.0, 1.0), "GF A & GF B")
    >>> plan.notation(), round(plan.prefix_cost, 3), plan.suffix_cost
    ('tau = p0 (A B)^w', 1.414, 4.0)
    >>> plan.word(), plan.to_dict()
    (([None], ['A', 'B']), {'prefix': [], 'suffix': ['A', 'B']})
    """
    from ..spot_adapter import translate

    workspace = _geometry(workspace)
    aut = translate(formula)
    product = Product(aut, TransitionSystem(workspace))
    return optimal_run(
        product,
        StartState.initial(workspace, start, aut.initial),
        suffix_weight=suffix_weight,
        objective=objective,
        agent=agent,
    )


def _geometry(workspace: Any) -> Workspace:
    """The geometric workspace of what a user holds: a workspace or a scenario."""
    if isinstance(workspace, Workspace):
        return workspace
    geometry = getattr(workspace, "workspace_geometry", None)
    if callable(geometry):
        return geometry()
    raise TypeError(
        f"plan_task needs a Workspace or a scenario, not {type(workspace).__name__}"
        " (a scenario's workspace table holds only the disc: pass the scenario, or"
        " scenario.workspace_geometry())"
    )
