"""``mascot bench plan|replan|sim``: the benchmarks of docs/performance.md.

The planning instances and P_MAS_TG's baseline ship with the package
(:mod:`mascot.data`), so the command works from an installed wheel.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..data import BENCH_BASELINE, BENCH_INSTANCES

__all__ = ["configure", "run", "bench_table"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot bench``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("what", choices=["plan", "replan", "sim"], help="which benchmark")
    p.add_argument(
        "--instances",
        type=Path,
        default=BENCH_INSTANCES,
        help="planning instances (JSON; default: the ones shipped with mascot)",
    )
    p.add_argument("--runs", type=int, default=7, help="timed runs per case (median)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1000 else f"{v:.0f}"
    return "" if v is None else str(v)


_LONG = 16
"""Cells longer than this are free text that may wrap."""
_UNBOUNDED = 10_000
"""A width no table reaches: to measure a table's width unwrapped."""


def bench_table(
    title: str, rows: list[dict[str, Any]], columns: list[tuple[str, str]], out: Any
) -> None:
    """A benchmark table whose names and numbers are never cut.

    The first column (the row's name) is never cut or wrapped; the others are right-aligned
    and their headers wrap instead; where even so the table is wider than the console
    (80 columns in a pipe), its lines run longer than the console.

    Parameters
    ----------
    title
        The table's title.
    rows
        One dict per row.
    columns
        ``(key, header)`` pairs; the first is the row's name.
    out
        A rich console.
    """
    from rich import box
    from rich.measure import Measurement
    from rich.table import Table

    table = Table(
        title=title, box=box.SIMPLE_HEAD, show_edge=False, padding=(0, 1), collapse_padding=True
    )
    for k, (key, head) in enumerate(columns):
        cells = [_fmt(r.get(key)) for r in rows]
        # never narrower than its longest cell or header word: headers wrap between words
        width = max([len(c) for c in cells] + [len(w) for w in head.split()])
        if k == 0:
            table.add_column(head, no_wrap=True, min_width=width)
        elif width > _LONG:  # free text (a plan): wraps
            table.add_column(head, justify="left", overflow="fold")
        else:
            table.add_column(head.replace(" ", "\n"), justify="right", min_width=width)
    for r in rows:
        table.add_row(*(_fmt(r.get(k)) for k, _ in columns))
    # Never cut a number: where the console (80 columns in a pipe) is narrower than the
    # table's unwrapped width, the table gets its width and the lines run long.
    needed = Measurement.get(out, out.options.update(width=_UNBOUNDED), table).minimum
    out.print(table, width=max(out.width, needed), crop=False)


def _instances(path: Path) -> list[dict[str, Any]]:
    from .. import bench
    from ..errors import ScenarioError

    if not path.exists():
        raise ScenarioError(str(path), "", "no such file")
    try:
        return bench.load_instances(path)
    except (ValueError, KeyError, TypeError) as err:
        raise ScenarioError(str(path), "instances", f"not a benchmark file ({err})") from None


def run(args: argparse.Namespace) -> int:
    """``mascot bench plan|replan|sim [--json]``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from .. import bench
    from ..errors import ScenarioError
    from .console import Status, console

    if args.runs < 1:
        raise ScenarioError("--runs", "", "must be >= 1")
    con = console(bool(args.quiet))
    status = Status(quiet=bool(args.quiet))
    if args.what == "plan":
        instances = _instances(args.instances)
        with status.stage(f"bench plan: {len(instances)} instances"):
            rows = bench.bench_plan(instances, runs=max(args.runs, 5))
        if args.json:
            print(json.dumps({"machine": bench.machine(), "instances": rows}, indent=2))
            return 0
        base = {}
        if BENCH_BASELINE.exists():
            base = json.loads(BENCH_BASELINE.read_text())["instances"]
        for r in rows:
            b = base.get(r["name"])
            if b:
                r["baseline_ms"] = b["pmastg_ms_best"]
                r["speedup"] = b["pmastg_ms_best"] / r["median_ms"]
                r["optimum"] = b["optimum_cost"]
        bench_table(
            "planning (median, Spot translation included)",
            rows,
            [
                ("name", "instance"),
                ("M", "M"),
                ("buchi_states", "|Q|"),
                ("product_states", "product states"),
                ("median_ms", "ms"),
                ("baseline_ms", "P_MAS_TG ms"),
                ("speedup", "speed up"),
                ("cost", "cost"),
                ("optimum", "optimum"),
            ],
            con,
        )
        return 0
    if args.what == "replan":
        cases = bench.replan_cases(args.instances)
        with status.stage(f"bench replan: {len(cases)} cases"):
            rows = bench.bench_replan(cases, runs=args.runs)
        if args.json:
            print(json.dumps({"machine": bench.machine(), "cases": rows}, indent=2))
            return 0
        bench_table(
            "adding one service (feasibility check + replan)",
            rows,
            [("case", "case"), ("pending", "pending"), ("median_ms", "ms"), ("plan", "new plan")],
            con,
        )
        return 0
    scenarios = bench.sim_scenarios()
    runs = max(1, min(args.runs, 3))

    def started(k: int, sc: Any) -> None:
        status.line(
            f"bench sim: {k + 1}/{len(scenarios)} {sc.name} "
            f"({len(sc.agents)} agents, {sc.horizon:.0f} s, {runs + 1} runs) ..."
        )

    rows = bench.bench_sim(scenarios, runs=runs, on_scenario=started)
    if args.json:
        print(json.dumps({"machine": bench.machine(), "runs": rows}, indent=2))
        return 0
    bench_table(
        "simulation (no files)",
        rows,
        [
            ("scenario", "scenario"),
            ("agents", "N"),
            ("regions", "M"),
            ("horizon_s", "horizon s"),
            ("wall_s", "wall s"),
            ("real_time_factor", "x real time"),
        ],
        con,
    )
    return 0
