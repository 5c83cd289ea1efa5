"""``mascot plan SCENARIO``: each agent's initial plan (Section IV-D1)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..errors import InfeasibleTaskError, ScenarioError
    from ..scenario import Scenario

__all__ = ["configure", "run", "initial_plans", "in_file", "OBJECTIVES"]

OBJECTIVES = {
    "optimal": "the least prefix + suffix cost over every accepting run (the library default)",
    "restricted": "the suffix loops through an accepting state, as the paper's reference "
    "implementation does; it reproduces the paper's plans (docs/planning.md)",
}
"""What each ``planner.objective`` means, printed under ``mascot plan``'s table."""


def in_file(scenario: Scenario, err: InfeasibleTaskError) -> ScenarioError:
    """An infeasible local task, reported against the scenario file's field.

    Parameters
    ----------
    scenario
        The scenario planned.
    err
        The planner's error.
    """
    from ..errors import ScenarioError

    for i, a in enumerate(scenario.agents):
        if a.id == err.agent:
            return ScenarioError(scenario.source, f"agents[{i}].task (agent {a.id})", err.reason)
    return ScenarioError(scenario.source, "", str(err))


def initial_plans(scenario: Scenario) -> list[dict[str, Any]]:
    """Each agent's initial plan (Section IV-D1) with the time it took, as JSON data.

    Parameters
    ----------
    scenario
        A loaded scenario.

    Raises
    ------
    ScenarioError
        A local task with no accepting run, named by its field.
    """
    from ..errors import InfeasibleTaskError
    from ..planning import plan_task

    ws = scenario.workspace_geometry()
    out = []
    for a in scenario.agents:
        t0 = time.perf_counter()
        try:
            plan = plan_task(
                ws,
                a.start,
                a.task,
                **scenario.planner.options(),
                agent=a.id,
            )
        except InfeasibleTaskError as err:
            raise in_file(scenario, err) from None
        ms = (time.perf_counter() - t0) * 1000.0
        out.append(
            {
                "id": a.id,
                "start_region": plan.start_label,
                "prefix": list(plan.prefix),
                "suffix": list(plan.suffix),
                "cost": plan.cost,
                "plan_ms": ms,
                "notation": plan.notation(f"tau_{a.id}"),
            }
        )
    return out


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot plan``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def print_plans(scenario: Scenario, plans: list[dict[str, Any]], out: Any) -> None:
    """The plans as a table, with a line saying what the objective means.

    Parameters
    ----------
    scenario
        The scenario planned.
    plans
        :func:`initial_plans`'s result.
    out
        A rich console or a :class:`~mascot.cli.plain.PlainConsole`.
    """
    from .plain import PlainConsole, PlainTable

    objective = scenario.planner.objective
    table = PlainTable(
        f"initial plans: {scenario.name} (objective: {objective})",
        [("agent", "left"), ("plan", "left"), ("cost", "right"), ("planning", "right")],
        [(p["id"], p["notation"], f"{p['cost']:.3f}", f"{p['plan_ms']:.1f} ms") for p in plans],
    )
    out.print(table if isinstance(out, PlainConsole) else table.rich())
    if any(p["start_region"] is None for p in plans):
        out.print("p0 = the start position, outside every region (a state of no region)")
    if objective in OBJECTIVES:
        out.print(f"objective {objective}: {OBJECTIVES[objective]}")


def run(args: argparse.Namespace) -> int:
    """``mascot plan SCENARIO [--json]``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..scenario import load_scenario

    sc = load_scenario(args.scenario)
    plans = initial_plans(sc)
    if args.json:
        agents = [{k: v for k, v in p.items() if k != "notation"} for p in plans]
        print(json.dumps({"scenario": sc.resolved(), "agents": agents}, indent=2))
        return 0
    from .plain import PlainConsole, plain_width

    # off a terminal the table and lines are written as rich writes them, without rich
    width = plain_width()
    if width is not None:
        out: Any = PlainConsole(width, quiet=bool(args.quiet))
    else:
        from .console import console

        out = console(bool(args.quiet))
    print_plans(sc, plans, out)
    return 0
