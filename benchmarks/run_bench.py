"""The whole ``mascot run`` of large teams (docs/performance.md, "The whole `mascot run`").

For each N, writes the scenario as a new user would (``mascot generate --agents N --regions
30 --seed N --no-check``, 60 s) and times whole processes of ``mascot run S --out RUN
--no-figures -q``: the minimum and the median CPU time (user + system, of the child, which
a loaded machine inflates much less than the wall time) and wall time, after one warm-up
run that is not counted. Prints one table with the machine, the date and the load average.

Run: ``.venv/bin/python benchmarks/run_bench.py [--agents 8,16,32,64] [--runs 3] [--json]
[--keep DIR] [--compare SRC]`` (``--keep``: the scenarios and the last run of each N stay in
DIR, e.g. to compare two trees' run files with ``cmp``; ``--compare SRC``: also time the
``src`` directory of another checkout, e.g. ``git worktree add /tmp/before COMMIT`` and
``--compare /tmp/before/src``, its runs alternating with this tree's so that both see the
same load; its run directories are ``run_nN_compare``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MASCOT = str(Path(sys.executable).parent / "mascot")
HORIZON = 60.0
"""Simulated seconds of every run (``--no-check`` makes the horizon 60 s)."""


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _mascot(*argv: str, src: str | None = None) -> tuple[float, float]:
    """Wall and CPU seconds of one whole ``mascot ARGV`` process (exit status 0 or 1), of
    the package in ``src`` when given (``PYTHONPATH``)."""
    env = None if src is None else {**os.environ, "PYTHONPATH": src}
    c0, w0 = _cpu(), time.perf_counter()
    proc = subprocess.run([MASCOT, *argv], capture_output=True, text=True, check=False, env=env)
    wall, cpu = time.perf_counter() - w0, _cpu() - c0
    if proc.returncode not in (0, 1):
        raise SystemExit(f"mascot {' '.join(argv)}: exit {proc.returncode}\n{proc.stderr}")
    return wall, cpu


def _figures(prefix: str, times: list[tuple[float, float]]) -> dict[str, float]:
    walls, cpus = zip(*times, strict=True)
    return {
        f"{prefix}cpu_min_s": min(cpus),
        f"{prefix}cpu_median_s": statistics.median(cpus),
        f"{prefix}wall_min_s": min(walls),
        f"{prefix}wall_median_s": statistics.median(walls),
    }


def bench_run(n: int, runs: int, where: Path, compare: str | None = None) -> dict[str, float | int]:
    """Time ``runs`` whole ``mascot run`` processes of the generated scenario of ``n`` agents.

    Parameters
    ----------
    n
        Number of agents (also the seed); 30 regions.
    runs
        Timed runs after one warm-up.
    where
        Directory for the scenario and the run directory.
    compare
        Another checkout's ``src``, timed in alternation with this tree (keys
        ``compare_*``).
    """
    sc = where / f"generated_n{n}.toml"
    _mascot(
        "generate", "--agents", str(n), "--regions", "30", "--seed", str(n), "--no-check",
        "--out", str(sc),
    )  # fmt: skip
    argv = ("run", str(sc), "--out", str(where / f"run_n{n}"), "--no-figures", "-q")
    other = ("run", str(sc), "--out", str(where / f"run_n{n}_compare"), "--no-figures", "-q")
    # warm-up: page cache, byte code, the Spot cache of the user's cache directory
    _mascot(*argv)
    if compare is not None:
        _mascot(*other, src=compare)
    ours, theirs = [], []
    for _ in range(runs):
        ours.append(_mascot(*argv))
        if compare is not None:
            theirs.append(_mascot(*other, src=compare))
    row: dict[str, float | int] = {"N": n, "runs": runs, **_figures("", ours)}
    row["x_real_time_cpu_min"] = HORIZON / row["cpu_min_s"]
    if compare is not None:
        row.update(_figures("compare_", theirs))
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", default="8,16,32,64", help="comma-separated N (default 8..64)")
    ap.add_argument("--runs", type=int, default=3, help="timed runs per N (after a warm-up)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    ap.add_argument("--keep", type=Path, help="keep scenarios and runs in this directory")
    ap.add_argument("--compare", help="another checkout's src directory, timed alternately")
    args = ap.parse_args()
    ns = [int(s) for s in args.agents.split(",") if s]
    started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        where = args.keep or Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        rows = [bench_run(n, args.runs, where, args.compare) for n in ns]
    load1 = os.getloadavg()[0]
    if args.json:
        print(json.dumps({"date": started, "load": [load0, load1], "rows": rows}, indent=2))
        return 0
    print(
        f"# whole `mascot run --no-figures`, M = 30, {HORIZON:g} s simulated; {started}; "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}; load average {load0:.1f} -> {load1:.1f}"
    )
    if args.compare is None:
        print("| N | CPU min (s) | CPU median (s) | wall min (s) | wall median (s) | x real time |")
        print("| --- | --- | --- | --- | --- | --- |")
        for r in rows:
            print(
                f"| {r['N']} | {r['cpu_min_s']:.2f} | {r['cpu_median_s']:.2f} | "
                f"{r['wall_min_s']:.2f} | {r['wall_median_s']:.2f} | "
                f"{r['x_real_time_cpu_min']:.1f}x |"
            )
        return 0
    print(f"(compare: {args.compare})")
    print(
        "| N | CPU min compare (s) | CPU min (s) | wall min compare (s) | wall min (s) "
        "| x real time (CPU min) |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['N']} | {r['compare_cpu_min_s']:.2f} | {r['cpu_min_s']:.2f} | "
            f"{r['compare_wall_min_s']:.2f} | {r['wall_min_s']:.2f} | "
            f"{r['x_real_time_cpu_min']:.1f}x |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
