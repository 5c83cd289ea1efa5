"""Benchmarks behind ``mascot bench`` (tables for docs/performance.md).

Timing lives here, at the edge; the library it measures never reads a clock. Every
figure is the median of repeated runs in one process after a warm-up.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "machine",
    "bench_plan",
    "bench_replan",
    "bench_sim",
    "load_instances",
    "replan_cases",
    "sim_scenarios",
]


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy

    try:
        import spot

        spot_version = spot.version()
    except ImportError:  # pragma: no cover
        spot_version = None
    return {
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()} {platform.machine()}",
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "spot": spot_version,
    }


def _median_ms(fn: Callable[[], Any], runs: int) -> tuple[float, Any]:
    out = fn()  # warm-up
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times), out


def load_instances(path: str | Path) -> list[dict[str, Any]]:
    """Instances in the schema of the planning benchmark (benchmarks/data/README.md).

    Parameters
    ----------
    path
        A JSON file of benchmark instances.
    """
    return json.loads(Path(path).read_text())["instances"]


def _workspace(inst: dict[str, Any]) -> Any:
    from .workspace import Region, Workspace

    return Workspace(
        tuple(inst["workspace"]["center"]),
        inst["workspace"]["radius"],
        tuple(Region(r["name"], tuple(r["center"]), r["radius"]) for r in inst["regions"]),
    )


def bench_plan(
    instances: Sequence[dict[str, Any]], *, runs: int = 7, objective: str = "optimal"
) -> list[dict[str, Any]]:
    """Initial planning, Spot translation included, per instance.

    Parameters
    ----------
    instances
        Instances as :func:`load_instances` returns them.
    runs
        Timed repetitions per instance (the median is reported).
    objective
        ``optimal`` (Eq. (3) over every accepting lasso) or ``restricted`` (the suffix starts at an
        accepting state, as P_MAS_TG).
    """
    from .planning import Product, StartState, TransitionSystem, optimal_run
    from .spot_adapter import cache, translate

    rows = []
    with cache.bypass():  # Spot translates in every run, as the baseline planner does
        for inst in instances:
            ws = _workspace(inst)

            def run(inst: dict[str, Any] = inst, ws: Any = ws) -> tuple[Any, Any, Any]:
                aut = translate(inst["formula"])
                prod = Product(aut, TransitionSystem(ws))
                start = StartState.initial(ws, inst["start"], aut.initial)
                return optimal_run(prod, start, objective=objective), aut, prod  # type: ignore[arg-type]

            ms, (plan, aut, prod) = _median_ms(run, runs)
            start = StartState.initial(ws, inst["start"], aut.initial)
            reached = int(np.isfinite(prod.forward(prod.arrivals_from(start)).dist).sum())
            rows.append(
                {
                    "name": inst["name"],
                    "M": len(inst["regions"]),
                    "cost": plan.cost,
                    "median_ms": ms,
                    "runs": runs,
                    "buchi_states": aut.num_states,
                    "product_states": reached,
                }
            )
    return rows


def bench_replan(
    cases: Sequence[tuple[str, Any, tuple[float, float], str, Sequence[str]]],
    *,
    runs: int = 7,
    pending: Sequence[int] = (0, 1, 2, 3),
) -> list[dict[str, Any]]:
    """Time to add one more service to an agent with 0-3 pending services.

    ``cases`` are ``(name, workspace, start, local task, service formulas)``; the first
    ``n`` services are made pending, and the time to confirm the next one (feasibility
    check and replan, translation of a new formula included) is measured.

    Parameters
    ----------
    cases
        ``(name, workspace, start, local task, service formulas)`` as :func:`replan_cases` returns
        them.
    runs
        Timed repetitions per case (the median is reported).
    pending
        The numbers of pending services to measure.
    """
    from .planning.adaptation import Planner
    from .spot_adapter import cache

    rows = []
    with cache.bypass():  # new spellings each run: Spot translates, none is kept
        for name, ws, start, task, services in cases:
            base = Planner("a", ws, task, start)
            for n in pending:
                p = Planner("a", ws, task, start)
                for k in range(n):
                    p.add_task(f"s{k}", f"s{k}", "service", "b", services[k], 0.0, start)
                formula = services[n]

                fresh = iter(range(1, 1_000_000))

                def add(
                    p: Planner = p,
                    formula: str = formula,
                    n: int = n,
                    fresh: Any = fresh,
                    start: tuple[float, float] = start,
                ) -> Planner:
                    # A new spelling of the same formula each run: its translation is timed too.
                    k = next(fresh)
                    f = "(" * k + formula + ")" * k
                    q = Planner.__new__(Planner)
                    q.__dict__.update(p.__dict__)
                    q.can_accept(f, start)
                    q.add_task(f"s{n}", f"s{n}", "service", "b", f, 0.0, start)
                    return q

                ms, q = _median_ms(add, runs)
                rows.append(
                    {
                        "case": name,
                        "pending": n,
                        "median_ms": ms,
                        "runs": runs,
                        "local_buchi_states": base.local.num_states,
                        "plan": q.plan.notation(),
                    }
                )
    return rows


def bench_sim(
    scenarios: Sequence[Any],
    *,
    runs: int = 3,
    on_scenario: Callable[[int, Any], None] | None = None,
) -> list[dict[str, Any]]:
    """Wall time, real-time factor and CPU time (of this process: a loaded machine inflates
    it less than the wall time) of whole runs (no files, no figures).

    Parameters
    ----------
    scenarios
        The scenarios to simulate.
    runs
        Timed runs per scenario (the median is reported), after one warm-up.
    on_scenario
        Called as ``on_scenario(k, scenario)`` before the ``k``-th scenario starts (the
        command line prints a status line).
    """
    from .sim.world import simulate

    rows = []
    for k, sc in enumerate(scenarios):
        if on_scenario is not None:
            on_scenario(k, sc)

        cpu: list[float] = []

        def timed(sc: Any = sc, cpu: list[float] = cpu) -> Any:
            c0 = time.process_time()
            out = simulate(sc)
            cpu.append(time.process_time() - c0)
            return out

        ms, _ = _median_ms(timed, runs)
        rows.append(
            {
                "scenario": sc.name,
                "agents": len(sc.agents),
                "regions": len(sc.regions),
                "horizon_s": sc.horizon,
                "wall_s": ms / 1000.0,
                "real_time_factor": sc.horizon / (ms / 1000.0),
                "cpu_s": statistics.median(cpu[1:]),  # the warm-up's left out
                "runs": runs,
            }
        )
    return rows


SERVICES = ["F {0}", "F({1} & F {2})", "F {3}", "F({4} & F {0})"]


def replan_cases(
    instances_path: str | Path,
) -> list[tuple[str, Any, tuple[float, float], str, list[str]]]:
    """The case study's four agents and the M = 30 benchmark layouts, with services.

    Parameters
    ----------
    instances_path
        A JSON file of benchmark instances (the M = 30 layouts are taken from it).
    """
    from .data import CASE_STUDY
    from .scenario import load_scenario

    cases = []
    sc = load_scenario(CASE_STUDY)
    ws = sc.workspace_geometry()
    for a in sc.agents:
        here = ws.region_at(a.start)
        # services over regions the agent may visit and is not in (none is met at once)
        allowed = [n for i, n in enumerate(ws.names) if n != "R0" and i != here]
        services = [f.format(*allowed) for f in SERVICES]
        cases.append((f"case study, agent {a.id}", ws, a.start, a.task, services))
    for inst in load_instances(instances_path):
        if len(inst["regions"]) == 30 and inst["group"] != "scale_formula":
            names = [r["name"] for r in inst["regions"]]
            services = [f.format(*names[10:15]) for f in SERVICES]
            cases.append(
                (inst["name"], _workspace(inst), tuple(inst["start"]), inst["formula"], services)
            )
    return cases


def sim_scenarios(
    agent_counts: Sequence[int] = (4, 8, 16, 32), regions: int = 30, horizon: float = 60.0
) -> list[Any]:
    """The case study and generated scenarios with N agents, M regions, 60 s.

    Parameters
    ----------
    agent_counts
        The numbers N of agents of the generated scenarios.
    regions
        The number M of regions of the generated scenarios.
    horizon
        The simulated horizon of each scenario (s).
    """
    import tomllib

    from .data import CASE_STUDY
    from .generate import generate, to_toml
    from .scenario import load_scenario, parse_scenario

    out = [load_scenario(CASE_STUDY)]
    for n in agent_counts:
        data = generate(n, regions, seed=n, horizon=horizon)
        out.append(parse_scenario(tomllib.loads(to_toml(data))))
    return out
