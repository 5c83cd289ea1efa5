"""Planning time per instance in CPU time, against P_MAS_TG (docs/performance.md, "Planning").

``mascot bench plan`` reports the median wall time, which a shared machine's load inflates
several times over; this script times the same work (Spot's translation, the product, the
search: :func:`mascot.bench.bench_plan`'s ``run``) in CPU time of this process
(``time.process_time``), ``--runs`` times per instance after a warm-up, and prints the
minimum and the median, P_MAS_TG's better mode from the baseline, the speed-up of the
minimum and whether the plan's cost is the optimum (4 decimals). Spot translates in every
run (the cache of :mod:`mascot.spot_adapter.cache` is bypassed), as the baseline pays for
its own translation.

Run: ``.venv/bin/python benchmarks/plan_bench.py [--runs 30] [--max-m 100] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from typing import Any

from mascot.bench import _workspace, load_instances, machine
from mascot.data import BENCH_BASELINE, BENCH_INSTANCES
from mascot.planning import Product, StartState, TransitionSystem, optimal_run
from mascot.spot_adapter import cache, translate


def time_instance(inst: dict[str, Any], runs: int) -> dict[str, Any]:
    """CPU milliseconds (minimum, median) and the cost of one instance's plan.

    Parameters
    ----------
    inst
        One instance as :func:`mascot.bench.load_instances` returns it.
    runs
        Timed runs after one warm-up.
    """
    ws = _workspace(inst)

    def run() -> Any:
        aut = translate(inst["formula"])
        prod = Product(aut, TransitionSystem(ws))
        start = StartState.initial(ws, inst["start"], aut.initial)
        return optimal_run(prod, start, objective="optimal")

    plan = run()
    cpu = []
    for _ in range(runs):
        t0 = time.process_time()
        plan = run()
        cpu.append((time.process_time() - t0) * 1000.0)
    return {
        "name": inst["name"],
        "M": len(inst["regions"]),
        "cpu_min_ms": min(cpu),
        "cpu_median_ms": statistics.median(cpu),
        "cost": plan.cost,
    }


def main(argv: list[str] | None = None) -> int:
    """Time every instance and print a Markdown table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="timed runs per instance (default 30)")
    ap.add_argument("--max-m", type=int, default=10**9, help="only instances with M <= this")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    base = json.loads(BENCH_BASELINE.read_text())["instances"]
    rows = []
    with cache.bypass():
        for inst in load_instances(BENCH_INSTANCES):
            if len(inst["regions"]) <= args.max_m:
                r = time_instance(inst, max(1, args.runs))
                b = base[r["name"]]
                r["pmastg_ms"] = b["pmastg_ms_best"]
                r["speedup"] = b["pmastg_ms_best"] / r["cpu_min_ms"]
                r["optimum"] = b["optimum_cost"]
                r["at_optimum"] = round(r["cost"], 4) == b["optimum_cost"]
                rows.append(r)
    info = {**machine(), "load_average": os.getloadavg()}
    if args.json:
        print(json.dumps({"machine": info, "instances": rows}, indent=2))
        return 0 if all(r["at_optimum"] for r in rows) else 1
    print(f"machine: {info}")
    print("| instance | M | CPU min ms | CPU median ms | P_MAS_TG ms | speed-up | cost | optimum |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['name']} | {r['M']} | {r['cpu_min_ms']:.2f} | {r['cpu_median_ms']:.2f} | "
            f"{r['pmastg_ms']:.1f} | {r['speedup']:.1f}x | {r['cost']:.4f} | {r['optimum']:.4f} |"
        )
    for lo, hi in ((0, 15), (30, 10**9), (100, 100)):
        sp = [r["speedup"] for r in rows if lo <= r["M"] <= hi]
        if sp:
            print(f"M in [{lo}, {min(hi, 100)}]: slowest speed-up {min(sp):.1f}x")
    ok = all(r["at_optimum"] for r in rows)
    print("every cost at the optimum" if ok else "NOT every cost at the optimum")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
