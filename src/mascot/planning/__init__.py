"""Discrete planning (Section IV-D): transition system, product, optimal runs, adaptation."""

from __future__ import annotations

from collections.abc import Sequence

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
    workspace: Workspace,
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
        The workspace (regions and their centres).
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
    """
    from ..spot_adapter import translate

    aut = translate(formula)
    product = Product(aut, TransitionSystem(workspace))
    return optimal_run(
        product,
        StartState.initial(workspace, start, aut.initial),
        suffix_weight=suffix_weight,
        objective=objective,
        agent=agent,
    )
