"""The wall time of a campaign at one worker and at every core, and the speed-up.

    python benchmarks/sweep_bench.py [CAMPAIGN] [--workers 1,2,4] [--dask] [--json FILE]

Without a campaign file: 40 generated 4 x 15 cases (radio range 1.0 and 2.0 m x seeds
1-20, 10 s each), the campaign of the issue's check. Each worker count runs the whole
campaign into a fresh folder (``mascot sweep`` in a child process, as a user runs it);
the tables are compared (they must be identical but for the wall-time columns), and the
wall times, the speed-up over one worker and the machine are printed. The speed-up is the
number to report, with the machine: on a machine whose cores are shared with other work it
is below the core count.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

DEFAULT = """\
name = "sweep_bench"
description = "40 generated 4 x 15 cases: radio range x seed"

[base.generate]
agents = 4
regions = 15
horizon = 10.0

[grid]
comm_radius = [1.0, 2.0]
seed = { start = 1, count = 20 }
"""


def _stable(folder: Path) -> list[dict[str, str]]:
    with open(folder / "results.csv", newline="") as f:
        return [
            {k: v for k, v in r.items() if k not in ("wall_s", "attempts")}
            for r in csv.DictReader(f)
        ]


def sweep(campaign: Path, out: Path, workers: int, dask: bool) -> float:
    """Run ``mascot sweep`` once; its wall time (s).

    Parameters
    ----------
    campaign
        The campaign file.
    out
        A fresh folder.
    workers
        ``--workers``.
    dask
        Run on a Dask LocalCluster of that many workers.
    """
    cmd = [sys.executable, "-m", "mascot", "-q", "sweep", str(campaign), "--out", str(out)]
    cmd += ["--workers", str(workers)] + (["--dask"] if dask else [])
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if done.returncode not in (0, 1):
        raise SystemExit(f"sweep_bench: mascot sweep failed: {done.stderr.strip()}")
    return wall


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    from mascot.bench import machine
    from mascot.campaign.pool import default_workers

    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("campaign", type=Path, nargs="?", help="campaign file (default: 40 cases)")
    ap.add_argument("--workers", default=None, help="worker counts, e.g. 1,2,4 (default 1,all)")
    ap.add_argument("--dask", action="store_true", help="also on a Dask LocalCluster")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers as JSON")
    args = ap.parse_args(argv)
    cores = default_workers()
    counts = [int(x) for x in args.workers.split(",")] if args.workers else sorted({1, cores})
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="sweep_bench_") as tmp:
        campaign = args.campaign
        if campaign is None:
            campaign = Path(tmp) / "campaign.toml"
            campaign.write_text(DEFAULT)
        first: list[dict[str, str]] | None = None
        engines = [("pool", False)] + ([("dask", True)] if args.dask else [])
        for engine, dask in engines:
            for n in counts:
                out = Path(tmp) / f"{engine}_{n}"
                wall = sweep(campaign, out, n, dask)
                table = _stable(out)
                same = first is None or table == first
                first = first or table
                rows.append(
                    {
                        "engine": engine,
                        "workers": n,
                        "cases": len(table),
                        "wall_s": round(wall, 2),
                        "same_table": same,
                    }
                )
    base = next(r["wall_s"] for r in rows if r["workers"] == counts[0])
    m = machine()
    print(f"{m['cpu']}, {cores} cores usable, {m['system']}, Python {m['python']}")
    print(f"{'engine':6} {'workers':>7} {'cases':>5} {'wall (s)':>9} {'speed-up':>8}  table")
    for r in rows:
        r["speedup"] = round(base / r["wall_s"], 2)
        print(
            f"{r['engine']:6} {r['workers']:7d} {r['cases']:5d} {r['wall_s']:9.1f} "
            f"{r['speedup']:8.2f}  {'same' if r['same_table'] else 'DIFFERENT'}"
        )
    if args.json is not None:
        args.json.write_text(json.dumps({"machine": m, "runs": rows}, indent=1) + "\n")
    return 0 if all(r["same_table"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
