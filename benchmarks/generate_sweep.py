"""Generated scenarios across sizes: every request finished, verify clean, funnels held.

    python benchmarks/generate_sweep.py [--seeds 8] [--sizes 4x15,8x30,16x30,16x60]
        [--json benchmarks/results/generate_sweep.json]

For each size (N agents x M regions) and seed, ``mascot generate`` (screening by
simulation, horizon auto) writes a scenario; the file is then simulated afresh and judged
from its run files by ``mascot verify``, independently of the screening. Prints one row per
scenario and a total; the table goes into docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from mascot.generate import to_toml
from mascot.runfiles import atomic_write_text, load_run
from mascot.scenario import load_scenario
from mascot.sim.run import write_outputs
from mascot.sim.screen import ScreeningError, generate_checked
from mascot.sim.world import simulate
from mascot.verify import verify_run


def one(agents: int, regions: int, seed: int, tmp: Path) -> dict:
    """Generate, simulate afresh, verify; the figures of one row."""
    t0 = time.perf_counter()
    try:
        data = generate_checked(agents, regions, seed)
    except ScreeningError as e:
        return {"N": agents, "M": regions, "seed": seed, "error": str(e)[:120]}
    t_gen = time.perf_counter() - t0
    path = tmp / f"n{agents}_m{regions}_s{seed}.toml"
    atomic_write_text(path, to_toml(data))
    sc = load_scenario(path)
    out = tmp / path.stem
    write_outputs(simulate(sc), out, figures=False)
    report = verify_run(out)
    run = load_run(out)
    finished = sum(e["finished_at"] is not None for e in run.requests)
    worst = max(run.summary["max_normalised_error"].values(), default=0.0)
    return {
        "N": agents,
        "M": regions,
        "seed": seed,
        "requests": len(run.requests),
        "finished": finished,
        "horizon": sc.horizon,
        "max_mu_over_rho": round(worst, 4),
        "violations": len(report.violations),
        "generate_s": round(t_gen, 2),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="seeds per size (1..S)")
    ap.add_argument("--sizes", default="4x15,8x30,16x30,16x60", help="NxM,NxM,...")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, m in sizes:
            for seed in range(1, args.seeds + 1):
                rows.append(one(n, m, seed, Path(tmp)))
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    table = Table(title="generated scenarios, screened by simulation")
    cols = ["N", "M", "seed", "requests", "finished", "horizon", "max_mu_over_rho"]
    cols += ["violations", "generate_s"]
    for c in cols:
        table.add_column(c, justify="right")
    for r in rows:
        table.add_row(
            *(str(r.get(c, r.get("error", "")) if c == "requests" else r.get(c, "")) for c in cols)
        )
    Console(width=120).print(table)
    ok = [r for r in rows if "error" not in r]
    clean = [r for r in ok if r["violations"] == 0 and r["finished"] == r["requests"]]
    clean = [r for r in clean if r["max_mu_over_rho"] < 1.0]
    print(f"{len(clean)} of {len(rows)} scenarios clean: every request finished, funnels held")
    if args.json:
        atomic_write_text(args.json, json.dumps(rows, indent=1) + "\n")
    return 0 if len(clean) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
