"""The performance targets, each row measured as a new user meets it, in one run.

Every row is a whole ``mascot`` process (or the project's own benchmark script) started as a
shell starts it, timed from outside: wall seconds and the CPU seconds of the process and its
children (``getrusage(RUSAGE_CHILDREN)``), which a loaded machine inflates much less than
the wall time. A row's figure is the median of ``--runs`` runs after one warm-up, unless it
says otherwise. The rows (docs/performance.md states them, with today's figures):

* the case study in process: the simulator's CPU time (``simulate``, as ``mascot bench sim``
  reports it), and the whole ``mascot run scenarios/paper_case_study.toml --no-figures``;
* generated teams: ``mascot generate --agents N --regions 30 --seed N --no-check``, then
  ``mascot run --no-figures`` over its 60 s (the median of ``--runs`` runs, the first one
  with the tasks not yet in the Spot cache);
* the lockstep runtime: ``mascot launch --no-figures`` of the case study, against the
  in-process run of the same scenario (whole processes both), and its floor
  (``benchmarks/runtime_bench.py --floor-only``: a launch to ``--horizon 0.1`` plus 2001
  lockstep periods of a world and four agents over Zenoh that only exchange bytes);
* ``mascot plan`` of the case study (its Spot cache warm after the warm-up), beside the
  interpreter alone (``python -c pass``);
* planning: ``benchmarks/plan_bench.py`` (CPU minimum per plan against P_MAS_TG's best
  mode), the slowest speed-up at M <= 15 and at M = 100;
* with ``--suite``: the test suite as ``make test`` runs it (its pytest "passed in").

Before and after the rows, the CPU time of a fixed pure-Python loop
(:data:`REFERENCE_LOOP`, ``reference_loop_cpu_s``) says how fast the machine was: on a
shared VM the same process takes up to 1.5-2x longer from one quarter of an hour to the
next, so two tables are compared through it.

Run: ``.venv/bin/python benchmarks/targets.py [--runs 3] [--sizes 8,16,32,64] [--suite]
[--json]``. No test depends on these numbers.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
MASCOT = str(BIN / "mascot")
CASE_STUDY = "scenarios/paper_case_study.toml"
CASE_HORIZON = 20.0
GENERATED_HORIZON = 60.0
PLAN_TARGET_S = 0.22
"""P_MAS_TG's whole process on its own run of the case study (the issue's target)."""


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def whole_process(argv: Sequence[str], runs: int, warmup: bool = True) -> dict[str, float]:
    """Median wall and CPU seconds of ``runs`` runs of the command ``argv`` (in the
    project's directory, its output discarded; a run that fails is an error).

    Parameters
    ----------
    argv
        The command.
    runs
        Timed runs.
    warmup
        Whether one untimed run comes first.
    """
    if warmup:
        subprocess.run(argv, cwd=ROOT, capture_output=True, check=True)
    wall, cpu = [], []
    for _ in range(max(1, runs)):
        c0, t0 = _cpu(), time.perf_counter()
        p = subprocess.run(argv, cwd=ROOT, capture_output=True, check=False)
        wall.append(time.perf_counter() - t0)
        cpu.append(_cpu() - c0)
        if p.returncode != 0:
            raise SystemExit(f"{' '.join(argv)} exited {p.returncode}: {p.stderr.decode()[-500:]}")
    return {"wall_s": statistics.median(wall), "cpu_s": statistics.median(cpu), "runs": len(wall)}


REFERENCE_LOOP = "x = 0\nfor i in range(3_000_000):\n    x += i\n"
"""A fixed pure-Python workload, timed before and after the rows: this shared VM's speed
moves by up to 1.5-2x within minutes, so a table's figures are read against it."""


def reference_cpu(runs: int = 3) -> float:
    """The median CPU seconds of :data:`REFERENCE_LOOP` in a fresh interpreter (its start-up
    included, about 0.02 s)."""
    return whole_process([sys.executable, "-c", REFERENCE_LOOP], runs, warmup=False)["cpu_s"]


def machine() -> dict[str, object]:
    """What the figures were measured on (:func:`mascot.bench.machine`), when, at what load."""
    sys.path.insert(0, str(ROOT / "src"))
    from mascot.bench import machine as measured_on

    return {
        **measured_on(),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def rows_in_process(tmp: Path, runs: int) -> list[dict[str, object]]:
    """The case study in process, and the lockstep launch against it."""
    run = whole_process(
        [MASCOT, "run", CASE_STUDY, "--out", str(tmp / "run"), "--no-figures"], runs
    )
    launch = whole_process(
        [MASCOT, "launch", CASE_STUDY, "--out", str(tmp / "launch"), "--no-figures"], runs
    )
    ratio = launch["wall_s"] / run["wall_s"]
    bench = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "runtime_bench.py"), "--floor-only"]
        + ["--json", "--runs", str(runs)],
        cwd=ROOT,
        capture_output=True,
        check=True,
    )
    floors = json.loads(bench.stdout)
    floor, wired = floors["floor"], floors["floor_wire"]
    sim = simulator_cpu(max(runs, 3))
    return [
        {
            "row": "case study in process, 20 s: the simulator (`simulate`, CPU min)",
            "cpu_s": sim,
            "figure": f"{sim:.3f} s CPU, {CASE_HORIZON / sim:.0f}x real time",
            "target": ">= 80x real time",
            "met": CASE_HORIZON / sim >= 80,
        },
        {
            "row": "case study in process, 20 s: the whole `mascot run --no-figures`",
            **run,
            "figure": f"{run['wall_s']:.2f} s wall, {run['cpu_s']:.2f} s CPU "
            f"({CASE_HORIZON / run['wall_s']:.0f}x real time, start-up and files included)",
            "target": "-",
            "met": None,
        },
        {
            "row": "case study, lockstep `mascot launch --no-figures` / in-process run",
            **launch,
            "figure": f"{launch['wall_s']:.2f} s wall, {ratio:.1f}x the in-process run",
            "target": "<= 2x",
            "met": ratio <= 2.0,
        },
        *(
            {
                "row": f"its floor: a launch to `--horizon 0.1` + 2001 echo periods, {what}",
                "wall_s": f["launch_floor_s"],
                "figure": f"{f['startup_s']:.2f} s + 2001 x {f['ms_per_period']:.3f} ms = "
                f"{f['launch_floor_s']:.2f} s, {f['launch_floor_s'] / run['wall_s']:.1f}x the "
                f"in-process run; the launch is {launch['wall_s'] / f['launch_floor_s']:.2f}x it",
                "target": "-",
                "met": None,
            }
            for f, what in (
                (floor, "bytes only"),
                (wired, "every payload made, sealed, unsealed and validated"),
            )
        ),
    ]


def simulator_cpu(runs: int) -> float:
    """The smallest CPU time of ``runs`` simulations of the case study in this process
    (after one warm-up): what ``mascot bench sim`` reports, without files or figures."""
    sys.path.insert(0, str(ROOT / "src"))
    from mascot.scenario import load_scenario
    from mascot.sim.world import simulate

    sc = load_scenario(ROOT / CASE_STUDY)
    simulate(sc)
    cpu = []
    for _ in range(runs):
        c0 = time.process_time()
        simulate(sc)
        cpu.append(time.process_time() - c0)
    return min(cpu)


def rows_generated(tmp: Path, sizes: Sequence[int], runs: int = 1) -> list[dict[str, object]]:
    """One row per team size: the whole ``mascot run`` of a generated scenario, the median
    of ``runs`` runs after the generation, which is not timed (the first run translates
    the tasks with Spot, the others find them in the Spot cache)."""
    out = []
    for n in sizes:
        sc = tmp / f"gen{n}.toml"
        subprocess.run(
            [MASCOT, "generate", "--agents", str(n), "--regions", "30", "--seed", str(n),
             "--no-check", "--out", str(sc)],
            cwd=ROOT, capture_output=True, check=True,
        )  # fmt: skip
        r = whole_process(
            [MASCOT, "run", str(sc), "--out", str(tmp / f"gen{n}"), "--no-figures"],
            runs,
            warmup=False,
        )
        factor = GENERATED_HORIZON / r["wall_s"]
        out.append(
            {
                "row": f"N = {n} agents, M = 30, 60 s (whole `mascot run --no-figures`)",
                **r,
                "figure": f"{r['wall_s']:.1f} s wall ({factor:.1f}x real time), "
                f"{r['cpu_s']:.1f} s CPU",
                "target": ">= 5x real time" if n == 64 else "cost linear in N",
                "met": factor >= 5.0 if n == 64 else None,
            }
        )
    return out


def rows_plan(tmp: Path, runs: int) -> list[dict[str, object]]:
    """The whole ``mascot plan`` of the case study, and the planning speed-ups."""
    plan = whole_process([MASCOT, "plan", CASE_STUDY], max(runs, 5))
    bare = whole_process([sys.executable, "-c", "pass"], max(runs, 5))
    out: list[dict[str, object]] = [
        {
            "row": "whole `mascot plan` process, case study (Spot cache warm)",
            **plan,
            "figure": f"{plan['wall_s']:.3f} s wall, {plan['cpu_s']:.3f} s CPU "
            f"({plan['wall_s'] / bare['wall_s']:.0f}x bare `python -c pass`)",
            "target": f"<= {PLAN_TARGET_S} s",
            "met": plan["wall_s"] <= PLAN_TARGET_S,
        }
    ]
    p = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "plan_bench.py"), "--runs", str(max(runs, 10)),
         "--json"],
        cwd=ROOT, capture_output=True, text=True, check=False,
    )  # fmt: skip
    inst = json.loads(p.stdout)["instances"]
    small = min(r["speedup"] for r in inst if r["M"] <= 15)
    large = min(r["speedup"] for r in inst if r["M"] == 100)
    optimal = all(r["at_optimum"] for r in inst)
    out += [
        {
            "row": "planning, `benchmarks/plan_bench.py`, slowest at M <= 15 (CPU min)",
            "figure": f"{small:.1f}x P_MAS_TG" + ("" if optimal else " (NOT all at the optimum)"),
            "target": ">= 10x",
            "met": small >= 10 and optimal,
        },
        {
            "row": "planning, `benchmarks/plan_bench.py`, slowest at M = 100 (CPU min)",
            "figure": f"{large:.1f}x P_MAS_TG",
            "target": ">= 100x",
            "met": large >= 100 and optimal,
        },
    ]
    return out


def row_suite() -> dict[str, object]:
    """The test suite as ``make test`` runs it (pytest's own "passed in" figure)."""
    c0, t0 = _cpu(), time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n", "auto", "--dist", "loadgroup"],
        cwd=ROOT, capture_output=True, text=True, check=False,
    )  # fmt: skip
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    m = re.search(r"(\d+) passed.* in ([\d.]+)s", p.stdout)
    pytest_s = float(m.group(2)) if m else wall
    return {
        "row": "the test suite (`make test`'s pytest)",
        "wall_s": wall,
        "cpu_s": cpu,
        "figure": f"{pytest_s:.0f} s (pytest), {cpu:.0f} s CPU; "
        + (f"{m.group(1)} passed" if m and p.returncode == 0 else "FAILED"),
        "target": "<= 120 s",
        "met": pytest_s <= 120 and p.returncode == 0,
    }


def main(argv: list[str] | None = None) -> int:
    """Measure every row and print a table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="timed runs per row (default 3)")
    ap.add_argument(
        "--sizes", default="8,16,32,64", help="team sizes of the generated rows (default: all)"
    )
    ap.add_argument("--suite", action="store_true", help="also run the test suite (minutes)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",") if x.strip()]
    info = machine()
    before = reference_cpu()
    with tempfile.TemporaryDirectory(prefix="mascot-targets-") as d:
        tmp = Path(d)
        rows = rows_in_process(tmp, args.runs)
        rows += rows_generated(tmp, sizes, args.runs)
        rows += rows_plan(tmp, args.runs)
        if args.suite:
            rows.append(row_suite())
    info["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    info["reference_loop_cpu_s"] = [round(before, 3), round(reference_cpu(), 3)]
    if args.json:
        print(json.dumps({"machine": info, "rows": rows}, indent=2))
        return 0
    print(f"machine: {info}")
    print("| row | figure | target | met |")
    print("| --- | --- | --- | --- |")
    for r in rows:
        met = {True: "yes", False: "no", None: "-"}[r["met"]]  # type: ignore[index]
        print(f"| {r['row']} | {r['figure']} | {r['target']} | {met} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
