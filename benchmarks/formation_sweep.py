"""Formation sweep: every formation's funnel at every sample, across scenarios.

Runs the case study, scenarios/repeat_requests.toml, the unicycle case study and generated
scenarios (``mascot generate`` with formations toward followers with forbidden regions and a
mix of robot models), writes each run, and reports per run: the largest ``mu/rho`` of every
formation recomputed from trajectory.csv (at the control points, Eq. (3)-(5)), the number of
funnel restarts and safety overrides, and whether ``mascot verify`` is clean.

    python benchmarks/formation_sweep.py [--seeds 20] [--agents 6] [--regions 20]
                                         [--horizon 40] [--out DIR] [--json]

The numbers are in docs/control.md (section 9.10).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
FIXED = ("paper_case_study.toml", "repeat_requests.toml", "paper_case_study_unicycle.toml")


def funnel_ratios(run_dir: Path) -> dict[str, float]:
    """Largest ``mu/rho`` of each confirmed formation round, recomputed from trajectory.csv.

    Parameters
    ----------
    run_dir
        A run directory (summary.json, trajectory.csv).
    """
    summary = json.loads((run_dir / "summary.json").read_text())
    sc = summary["scenario"]
    offsets = {
        a["id"]: float(a["robot"]["offset"])
        if a.get("robot", {}).get("model") == "unicycle"
        else 0.0
        for a in sc["agents"]
    }
    points: dict[tuple[str, str], tuple[float, float]] = {}
    with open(run_dir / "trajectory.csv") as f:
        for row in csv.DictReader(f):
            b = offsets[row["agent"]]
            th = float(row["theta"]) if row.get("theta") else 0.0
            points[(row["t"], row["agent"])] = (
                float(row["x"]) + b * math.cos(th),
                float(row["y"]) + b * math.sin(th),
            )
    times = sorted({t for t, _ in points}, key=float)
    specs = {r["name"]: r for r in sc["requests"]}
    out = {}
    for q in summary["requests"]:
        if q["kind"] != "formation" or q["confirmed_at"] is None:
            continue
        spec = specs[q["name"]]
        t0 = float(q["confirmed_at"])
        t1 = float(q["finished_at"]) if q["finished_at"] is not None else math.inf
        worst = 0.0
        for ts in times:
            t = float(ts)
            if t < t0 - 1e-9 or t > t1 + 1e-9:
                continue
            pl, pf = points[(ts, q["from"])], points[(ts, q["to"])]
            ex = pl[0] - pf[0] - spec["offset"][0]
            ey = pl[1] - pf[1] - spec["offset"][1]
            rho = (spec["rho0"] - spec["rho_inf"]) * math.exp(-spec["rate"] * (t - t0)) + spec[
                "rho_inf"
            ]
            worst = max(worst, (ex * ex + ey * ey) / rho)
        out[q["round"]] = worst
    return out


def run_one(sc: Any, out: Path) -> dict[str, Any]:
    """Simulate, write and judge one scenario.

    Parameters
    ----------
    sc
        A validated scenario.
    out
        The run directory.
    """
    from mascot.sim.run import write_outputs
    from mascot.sim.world import simulate
    from mascot.verify import verify_run

    t0 = time.perf_counter()
    res = simulate(sc)
    wall = time.perf_counter() - t0
    write_outputs(res, out, figures=False)
    report = verify_run(out)
    kinds = [e["type"] for e in res.events]
    ratios = funnel_ratios(out)
    return {
        "scenario": sc.name,
        "agents": len(sc.agents),
        "unicycles": sum(a.robot.model == "unicycle" for a in sc.agents),
        "formations": len(ratios),
        "toward_forbidden": sum(
            1 for r in sc.requests if r.kind == "formation" and "G !" in sc.agent(r.to).task
        ),
        "max_mu_over_rho": max(ratios.values(), default=None),
        "ratios": ratios,
        "restarts": kinds.count("funnel_restarted"),
        "safety_overrides": kinds.count("safety_override"),
        "verify_ok": report.ok,
        "violations": [f"{v.agent} {v.t:.2f} {v.what}" for v in report.violations],
        "wall_s": wall,
        "real_time_factor": sc.horizon / wall,
    }


def scenarios(seeds: int, agents: int, regions: int, horizon: float) -> list[Any]:
    """The fixed scenarios and ``seeds`` generated ones (forbidden followers, unicycles).

    Parameters
    ----------
    seeds
        How many generated scenarios.
    agents, regions, horizon
        Their size and horizon.
    """
    return [scenario(i, agents, regions, horizon) for i in range(len(FIXED) + seeds)]


def scenario(index: int, agents: int, regions: int, horizon: float) -> Any:
    """Scenario ``index`` of :func:`scenarios`: one of :data:`FIXED`, then generated seed
    ``index - len(FIXED) + 1`` (built alone, so that a test of one need not draw them all).

    Parameters
    ----------
    index
        Its position in :func:`scenarios`.
    agents, regions, horizon
        The generated scenarios' size and horizon.
    """
    from mascot.generate import generate, to_toml
    from mascot.scenario import load_scenario, parse_scenario

    if index < len(FIXED):
        return load_scenario(ROOT / "scenarios" / FIXED[index])
    s = index - len(FIXED) + 1
    data = generate(agents, regions, s, horizon=horizon, forbidden_followers=0.5, unicycles=0.5)
    return parse_scenario(tomllib.loads(to_toml(data)), source=f"generated seed {s}")


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--agents", type=int, default=6)
    ap.add_argument("--regions", type=int, default=20)
    ap.add_argument("--horizon", type=float, default=40.0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    base = args.out or Path(tempfile.mkdtemp(prefix="formation_sweep_"))
    rows = []
    for sc in scenarios(args.seeds, args.agents, args.regions, args.horizon):
        row = run_one(sc, base / sc.name)
        rows.append(row)
        if not args.json:
            m = row["max_mu_over_rho"]
            print(
                f"{row['scenario']:40s} agents {row['agents']:2d} (unicycles {row['unicycles']}) "
                f"formations {row['formations']:2d} (toward G! {row['toward_forbidden']}) "
                f"max mu/rho "
                f"{'-' if m is None else f'{m:.3f}'} restarts {row['restarts']} "
                f"overrides {row['safety_overrides']} "
                f"verify {'ok' if row['verify_ok'] else 'FAIL'}"
                f" x{row['real_time_factor']:.1f}"
            )
    if args.json:
        print(json.dumps(rows, indent=1))
    bad = [r for r in rows if not r["verify_ok"] or (r["max_mu_over_rho"] or 0) >= 1]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
