"""Whole-process start-up of the ``mascot`` command (docs/performance.md, "Start-up").

Times ``N`` runs of each command as a fresh process (as a shell would start it) and prints
the minimum and the median wall time, and the median CPU time (user + system) of the child
process, which a loaded machine inflates much less than the wall time; the first run is a
warm-up and is not counted.

Run: ``.venv/bin/python benchmarks/startup_bench.py [--runs 20] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MASCOT = str(Path(sys.executable).parent / "mascot")

#: (label, argv after ``mascot``)
COMMANDS: list[tuple[str, list[str]]] = [
    ("mascot --help", ["--help"]),
    ("mascot --version", ["--version"]),
    ("mascot plan case study", ["plan", "scenarios/paper_case_study.toml"]),
    ("mascot plan case study --json", ["plan", "scenarios/paper_case_study.toml", "--json"]),
    ("mascot plan, Spot cache off", ["plan", "scenarios/paper_case_study.toml"]),
    ("python -c pass", []),
    ("python -c 'import numpy'", []),
]
"""The commands; the Spot cache (mascot.spot_adapter.cache) is warm after the warm-up run,
except in the row that turns it off with ``MASCOT_NO_CACHE=1``. The two ``python`` rows are
floors: the interpreter alone and numpy's import, which the planner needs."""

_PYTHON = {"python -c pass": ["-c", "pass"], "python -c 'import numpy'": ["-c", "import numpy"]}


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_command(
    argv: list[str], runs: int, env: dict[str, str] | None = None, exe: str = MASCOT
) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of ``runs`` whole-process runs of ``mascot ARGV``.

    Parameters
    ----------
    argv
        The arguments after ``mascot``.
    runs
        How many timed runs (after one warm-up).
    env
        The environment (``None``: this process's).
    exe
        The program (``mascot`` by default).
    """
    cmd = [exe, *argv]
    subprocess.run(cmd, cwd=ROOT, capture_output=True, check=False, env=env)
    wall, cpu = [], []
    for _ in range(runs):
        c0 = _cpu()
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, capture_output=True, check=False, env=env)
        wall.append(time.perf_counter() - t0)
        cpu.append(_cpu() - c0)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    """Time every command and print one line (or one JSON object) per command."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20, help="timed runs per command (default 20)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    rows = []
    for label, cmd in COMMANDS:
        env = {**os.environ, "MASCOT_NO_CACHE": "1"} if "cache off" in label else None
        if label in _PYTHON:
            wall, cpu = time_command(_PYTHON[label], max(1, args.runs), exe=sys.executable)
        else:
            wall, cpu = time_command(cmd, max(1, args.runs), env)
        rows.append(
            {
                "command": label,
                "runs": len(wall),
                "min_s": min(wall),
                "median_s": statistics.median(wall),
                "cpu_median_s": statistics.median(cpu),
            }
        )
    if args.json:
        print(json.dumps({"python": sys.version.split()[0], "commands": rows}, indent=2))
        return 0
    print(f"{'command':32} {'runs':>5} {'min s':>8} {'median s':>9} {'cpu s':>7}")
    for r in rows:
        print(
            f"{r['command']:32} {r['runs']:>5} {r['min_s']:>8.3f} {r['median_s']:>9.3f}"
            f" {r['cpu_median_s']:>7.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
