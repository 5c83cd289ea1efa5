"""Run the benchmarks behind docs/performance.md (``make bench``).

Prints rich tables and writes ``benchmarks/results/*.json`` and the log-log plots
``docs/img/plan_time_vs_M.png`` and ``docs/img/sim_time_vs_N.png`` with fitted exponents.
No test depends on these numbers.

    .venv/bin/python benchmarks/run_all.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
IMG = ROOT / "docs" / "img"


def _fit(x: np.ndarray, y: np.ndarray) -> float:
    """Exponent of the least-squares line through log y against log x."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def _plot(
    path: Path, title: str, xlabel: str, series: dict[str, tuple[list[float], list[float]]]
) -> dict[str, float]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    exps = {}
    for label, (x, y) in series.items():
        xa, ya = np.asarray(x, float), np.asarray(y, float)
        e = _fit(xa, ya)
        exps[label] = e
        ax.loglog(xa, ya, "o-", label=f"{label} (slope {e:.2f})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("time (ms)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return exps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer runs, smaller simulations")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "src"))
    from mascot import bench

    RESULTS.mkdir(parents=True, exist_ok=True)
    runs = 3 if args.quick else 7
    instances = bench.load_instances(ROOT / "benchmarks" / "data" / "planning_instances.json")
    baseline = json.loads((ROOT / "benchmarks" / "data" / "baseline.json").read_text())["instances"]

    plan = bench.bench_plan(instances, runs=max(runs, 5))
    (RESULTS / "plan.json").write_text(
        json.dumps({"machine": bench.machine(), "instances": plan}, indent=2)
    )
    ours = {r["name"]: r for r in plan}
    series = {}
    for task in ("A2", "A4"):
        names = [f"scaleM_{task}_M{m}" for m in (7, 15, 30, 60, 100)]
        ms = [ours[n]["M"] for n in names]
        series[f"mascot, {task}"] = (ms, [ours[n]["median_ms"] for n in names])
        series[f"P_MAS_TG, {task}"] = (ms, [baseline[n]["pmastg_ms_best"] for n in names])
    exps = _plot(
        IMG / "plan_time_vs_M.png", "planning time against the number of regions", "M", series
    )
    (RESULTS / "plan_exponents.json").write_text(json.dumps(exps, indent=2))

    replan = bench.bench_replan(
        bench.replan_cases(ROOT / "benchmarks" / "data" / "planning_instances.json"), runs=runs
    )
    (RESULTS / "replan.json").write_text(
        json.dumps({"machine": bench.machine(), "cases": replan}, indent=2)
    )

    counts = (4, 8) if args.quick else (4, 8, 16, 32, 64)
    sims = bench.bench_sim(
        bench.sim_scenarios(counts, horizon=20.0 if args.quick else 60.0), runs=1
    )
    (RESULTS / "sim.json").write_text(
        json.dumps({"machine": bench.machine(), "runs": sims}, indent=2)
    )
    gen = [r for r in sims if r["scenario"].startswith("generated")]
    if len(gen) >= 2:
        sexp = _plot(
            IMG / "sim_time_vs_N.png",
            "simulation wall time against the number of agents (M = 30)",
            "N",
            {
                "mascot run (no files)": (
                    [r["agents"] for r in gen],
                    [1000 * r["wall_s"] for r in gen],
                )
            },
        )
        (RESULTS / "sim_exponents.json").write_text(json.dumps(sexp, indent=2))

    from rich.console import Console
    from rich.table import Table

    con = Console()
    t = Table(title="planning")
    for c in ("instance", "M", "|Q|", "ms", "P_MAS_TG ms", "speed-up", "cost", "optimum"):
        t.add_column(c)
    for r in plan:
        b = baseline[r["name"]]
        t.add_row(
            r["name"],
            str(r["M"]),
            str(r["buchi_states"]),
            f"{r['median_ms']:.2f}",
            f"{b['pmastg_ms_best']:.1f}",
            f"{b['pmastg_ms_best'] / r['median_ms']:.1f}x",
            f"{r['cost']:.4f}",
            f"{b['optimum_cost']:.4f}",
        )
    con.print(t)
    t = Table(title="replanning: one more service")
    for c in ("case", "pending", "ms"):
        t.add_column(c)
    for r in replan:
        t.add_row(r["case"], str(r["pending"]), f"{r['median_ms']:.2f}")
    con.print(t)
    t = Table(title="simulation")
    for c in ("scenario", "N", "M", "horizon s", "wall s", "x real time", "CPU s"):
        t.add_column(c)
    for r in sims:
        t.add_row(
            r["scenario"],
            str(r["agents"]),
            str(r["regions"]),
            f"{r['horizon_s']:.0f}",
            f"{r['wall_s']:.2f}",
            f"{r['real_time_factor']:.1f}",
            f"{r['cpu_s']:.2f}",
        )
    con.print(t)
    con.print(f"exponents: planning {exps}")

    for script in ("control_bench.py", "verify_bench.py", "runtime_bench.py", "wire_bench.py"):
        extra = ["--no-choose-k"] if script == "control_bench.py" and args.quick else []
        subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *extra], check=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
