"""Where the test suite's wall time and CPU go: every test's start, end and CPU, per worker.

Runs the suite as ``make test`` runs it (``pytest -q -n auto --dist loadgroup``) with this
file loaded as a pytest plugin (``-p suite_timeline``), which records, for every test, its
wall-clock start and end and the CPU seconds of the worker and of the worker's waited-for
children over it (``getrusage``). It then prints:

* per worker: its tests, when its last test ended, and the CPU in its tests;
* on the worker that runs the process tests, its three ranks (``tests.conftest``'s
  ``process_order``: the lockstep and other untimed process tests; the tests that read the
  field runs ahead; the other paced field runs), each with its wall time and CPU;
* the modules that took the most CPU;
* the two floors of the suite's wall time: the machine's CPU over the run (busy time from
  ``/proc/stat``, which also counts the processes that no test waits for, such as a
  launch's fork server's children) over its cores, and the process worker's span.

A test's "children" CPU counts only the descendants its worker waited for, so the per-test
and per-module CPU figures are lower bounds; the machine's busy time is the whole of it
(and whatever else ran on the machine meanwhile).

Run: ``.venv/bin/python benchmarks/suite_timeline.py [--top 15] [--json]``. No test
depends on these numbers.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OUT_ENV = "MASCOT_SUITE_TIMELINE_DIR"
RANK_NAMES = (
    "lockstep and untimed process tests",
    "readers of the field runs ahead",
    "the other paced field runs",
)

# --------------------------------------------------------------------------- the plugin

_log: Any = None


def _rank(item: Any) -> int | None:
    """The process worker's rank of ``item`` (None for a test outside the process group)."""
    conftest = sys.modules.get("tests.conftest")
    if conftest is None or conftest.process_group(item) is None:
        return None
    return int(conftest.process_order(item))


def _cpu(who: int) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


try:
    import pytest

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(item: Any, nextitem: Any) -> Generator[None, None, None]:
        """Record one test's wall-clock span and CPU (the worker's and its children's)."""
        global _log
        out = os.environ.get(OUT_ENV)
        if out is None:
            yield
            return
        if _log is None:
            worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
            _log = open(Path(out) / f"{worker}.jsonl", "a", buffering=1)  # noqa: SIM115
        s0, c0, t0 = _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN), time.time()
        yield
        t1 = time.time()
        row = {
            "worker": os.environ.get("PYTEST_XDIST_WORKER", "main"),
            "test": item.nodeid,
            "start": t0,
            "end": t1,
            "self_cpu": _cpu(resource.RUSAGE_SELF) - s0,
            "children_cpu": _cpu(resource.RUSAGE_CHILDREN) - c0,
            "rank": _rank(item),
        }
        _log.write(json.dumps(row) + "\n")

except ImportError:  # the script's own summary needs no pytest
    pass

# --------------------------------------------------------------------------- the script


def _busy_s() -> float:
    """The machine's busy CPU seconds since boot, from ``/proc/stat`` (all but idle, iowait)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def summarise(rows: list[dict[str, Any]], top: int) -> dict[str, Any]:
    """Per worker, per rank of the process worker and per module: tests, wall and CPU."""
    t0 = min(r["start"] for r in rows)
    workers: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    for r in rows:
        workers[r["worker"]].append(r)
    per_worker = {
        w: {
            "tests": len(rs),
            "last_end_s": max(r["end"] for r in rs) - t0,
            "cpu_s": sum(r["self_cpu"] + r["children_cpu"] for r in rs),
        }
        for w, rs in sorted(workers.items())
    }
    ranks = []
    for k, name in enumerate(RANK_NAMES):
        rs = [r for r in rows if r["rank"] == k]
        if rs:
            ranks.append(
                {
                    "rank": k + 1,
                    "what": name,
                    "tests": len(rs),
                    "wall_s": max(r["end"] for r in rs) - min(r["start"] for r in rs),
                    "cpu_s": sum(r["self_cpu"] + r["children_cpu"] for r in rs),
                }
            )
    modules: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0, 0.0])
    for r in rows:
        m = modules[r["test"].split("::", 1)[0]]
        m[0] += 1
        m[1] += r["end"] - r["start"]
        m[2] += r["self_cpu"] + r["children_cpu"]
    by_cpu = sorted(modules.items(), key=lambda kv: -kv[1][2])[:top]
    return {
        "workers": per_worker,
        "process_ranks": ranks,
        "modules": [
            {"module": m, "tests": int(v[0]), "wall_s": v[1], "cpu_s": v[2]} for m, v in by_cpu
        ],
    }


def main(argv: list[str] | None = None) -> int:
    """Run the suite with the plugin and print where its time went."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=15, help="modules to list by CPU (default 15)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="suite-timeline-") as out:
        env = dict(os.environ, **{OUT_ENV: out})
        env["PYTHONPATH"] = os.pathsep.join(
            [str(ROOT / "benchmarks")] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
        )
        busy0, c0, w0 = _busy_s(), _cpu(resource.RUSAGE_CHILDREN), time.perf_counter()
        cmd = [sys.executable, "-m", "pytest", "-q", "-n", "auto", "--dist", "loadgroup"]
        p = subprocess.run(
            [*cmd, "-p", "suite_timeline"],
            cwd=ROOT, env=env, capture_output=True, text=True, check=False,
        )  # fmt: skip
        wall = time.perf_counter() - w0
        busy, waited = _busy_s() - busy0, _cpu(resource.RUSAGE_CHILDREN) - c0
        rows = [json.loads(line) for f in Path(out).glob("*.jsonl") for line in f.open()]
    if not rows:
        print(p.stdout[-2000:] + p.stderr[-2000:], file=sys.stderr)
        return 1
    m = re.search(r"(\d+) passed.* in ([\d.]+)s", p.stdout)
    summary = summarise(rows, args.top)
    cores = os.cpu_count() or 1
    summary |= {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "cores": cores,
        "pytest_s": float(m.group(2)) if m else None,
        "passed": int(m.group(1)) if m else None,
        "exit_status": p.returncode,
        "wall_s": wall,
        "waited_cpu_s": waited,
        "machine_busy_s": busy,
        "cpu_floor_s": busy / cores,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0 if p.returncode == 0 else 1
    print(f"# the test suite's timeline, {summary['date']}, {cores} cores")
    print(f"pytest {summary['pytest_s']} s, {summary['passed']} passed, exit {p.returncode}")
    print(f"machine busy {busy:.1f} CPU s over the run ({waited:.1f} s in waited-for processes):")
    print(f"  the CPU floor of the wall time on {cores} cores is {busy / cores:.1f} s")
    print("\n| worker | tests | last test ended (s) | CPU in its tests (s) |")
    print("| --- | --- | --- | --- |")
    for w, v in summary["workers"].items():
        print(f"| {w} | {v['tests']} | {v['last_end_s']:.1f} | {v['cpu_s']:.1f} |")
    print("\n| process worker's rank | tests | wall (s) | CPU (s) |\n| --- | --- | --- | --- |")
    for r in summary["process_ranks"]:
        print(f"| {r['rank']}: {r['what']} | {r['tests']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} |")
    print("\n| module | tests | wall (s) | CPU (s) |\n| --- | --- | --- | --- |")
    for r in summary["modules"]:
        print(f"| {r['module']} | {r['tests']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} |")
    return 0 if p.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
