"""Cost of ``mascot verify`` on the 20 s case-study run, against the run's own wall time.

Simulates the case study (scenarios/paper_case_study.toml) in process, writes its files
(no figures) to a temporary directory, and times:

* ``simulate``: the run itself (the wall time verification is compared with);
* ``write``: writing the four run files;
* ``load``: :func:`mascot.run.read.load_run` (parse and validate the files);
* ``verify, first``: the first :func:`mascot.verify.verify_run` in the process (includes the
  Spot translations of every task, which are cached afterwards);
* ``verify``: the median of further calls (a tool verifying many runs of one scenario).

Run: ``.venv/bin/python benchmarks/verify_bench.py [--repeat N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from mascot.run import load_run
from mascot.scenario import load_scenario
from mascot.sim.run import write_outputs
from mascot.sim.world import simulate
from mascot.verify import verify_record, verify_run

ROOT = Path(__file__).resolve().parents[1]
CASE_STUDY = ROOT / "scenarios" / "paper_case_study.toml"


def _timed(fn):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def measure(repeat: int = 5) -> dict[str, float | int | bool | str]:
    """Run the case study once and time its verification; seconds unless named otherwise."""
    sc = load_scenario(CASE_STUDY)
    result, t_sim = _timed(lambda: simulate(sc))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "case_study"
        _, t_write = _timed(lambda: write_outputs(result, out, figures=False))
        report, t_first = _timed(lambda: verify_run(out))
        loads, verifies = [], []
        for _ in range(repeat):
            run, t_load = _timed(lambda: load_run(out))
            _, t_check = _timed(lambda r=run: verify_record(r))
            loads.append(t_load)
            verifies.append(t_load + t_check)
    t_verify = statistics.median(verifies)
    return {
        "horizon": sc.horizon,
        "samples": len(result.trajectory),
        "events": len(result.events),
        "simulate": t_sim,
        "write": t_write,
        "load": statistics.median(loads),
        "verify_first": t_first,
        "verify": t_verify,
        "ratio_first": t_first / t_sim,
        "ratio": t_verify / t_sim,
        "ok": report.ok,
        "violations": len(report.violations),
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5, help="verifications after the first (median)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    m = measure(max(args.repeat, 1))
    if args.json:
        sys.stdout.write(json.dumps(m) + "\n")
        return 0
    console = Console()
    table = Table(
        title=f"mascot verify: {m['horizon']:g} s case study "
        f"({m['samples']} samples, {m['events']} events)"
    )
    table.add_column("step")
    table.add_column("seconds", justify="right")
    table.add_column("of the run", justify="right")
    for label, key in (
        ("simulate (the run)", "simulate"),
        ("write run files", "write"),
        ("load_run", "load"),
        ("verify, first in process", "verify_first"),
        ("verify (load + checks), median", "verify"),
    ):
        table.add_row(label, f"{m[key]:.3f}", f"{100 * m[key] / m['simulate']:.1f} %")
    console.print(table)
    verdict = "verifies clean" if m["ok"] else f"{m['violations']} violation(s)"
    console.print(f"run {verdict}; Python {m['python']} on {m['machine']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
