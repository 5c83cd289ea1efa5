"""The ``mascot`` command line: the thin shell around the library.

Bad input never produces a traceback: every :class:`~mascot.errors.MascotError` becomes
one line on standard error and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .errors import InfeasibleTaskError, MascotError, ScenarioError
from .scenario import Scenario, load_scenario

__all__ = ["main"]

log = logging.getLogger("mascot")

Handler = Callable[[argparse.Namespace], int]
_COMMANDS: dict[str, tuple[Callable[[argparse.ArgumentParser], None], Handler, str]] = {}


def command(name: str, help_text: str, configure: Callable[[argparse.ArgumentParser], None]):  # type: ignore[no-untyped-def]
    """Register ``def handler(args) -> int`` as a sub-command; ``configure`` adds its arguments."""

    def deco(fn: Handler) -> Handler:
        _COMMANDS[name] = (configure, fn, help_text)
        return fn

    return deco


# ------------------------------------------------------------------------------ plan


def _in_file(scenario: Scenario, err: InfeasibleTaskError) -> ScenarioError:
    """An infeasible local task, reported against the scenario file's field."""
    for i, a in enumerate(scenario.agents):
        if a.id == err.agent:
            return ScenarioError(scenario.source, f"agents[{i}].task (agent {a.id})", err.reason)
    return ScenarioError(scenario.source, "", str(err))


def initial_plans(scenario: Scenario) -> list[dict[str, Any]]:
    """Each agent's initial plan (Section IV-D1) with the time it took, as JSON data."""
    from .planning import plan_task

    ws = scenario.workspace_geometry()
    out = []
    for a in scenario.agents:
        t0 = time.perf_counter()
        try:
            plan = plan_task(
                ws,
                a.start,
                a.task,
                suffix_weight=scenario.planner.suffix_weight,
                objective=scenario.planner.objective,
                agent=a.id,
            )
        except InfeasibleTaskError as err:
            raise _in_file(scenario, err) from None
        ms = (time.perf_counter() - t0) * 1000.0
        out.append(
            {
                "id": a.id,
                "start_region": plan.start_label,
                "prefix": list(plan.prefix),
                "suffix": list(plan.suffix),
                "cost": plan.cost,
                "plan_ms": ms,
                "notation": plan.notation(f"tau_{a.id}"),
            }
        )
    return out


def _configure_plan(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--json", action="store_true", help="print one JSON object")


@command("plan", "print each agent's initial plan (Section IV-D1)", _configure_plan)
def cmd_plan(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    plans = initial_plans(sc)
    if args.json:
        agents = [{k: v for k, v in p.items() if k != "notation"} for p in plans]
        print(json.dumps({"scenario": sc.resolved(), "agents": agents}, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"initial plans: {sc.name} (objective: {sc.planner.objective})")
    table.add_column("agent")
    table.add_column("plan")
    table.add_column("cost", justify="right")
    table.add_column("planning", justify="right")
    for p in plans:
        table.add_row(p["id"], p["notation"], f"{p['cost']:.3f}", f"{p['plan_ms']:.1f} ms")
    Console().print(table)
    return 0


# ------------------------------------------------------------------------------ run


class _LazyProgress:
    """A rich progress bar that appears only once a run has taken more than a second."""

    def __init__(self, total: float, label: str) -> None:
        self.total = total
        self.label = label
        self.t0 = time.perf_counter()
        self.bar: Any = None
        self.task: Any = None

    def __call__(self, t: float) -> None:
        if self.bar is None:
            if time.perf_counter() - self.t0 < 1.0:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.completed:.1f}/{task.total:.1f} s"),
                TimeRemainingColumn(),
                transient=True,
            )
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=self.total)
        self.bar.update(self.task, completed=min(t, self.total))

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def run_scenario(scenario: Scenario, out: Path, *, figures: bool) -> dict[str, Any]:
    """Simulate, write the output files (and figures), verify them; return the summary.

    The verdict of :func:`mascot.verify.verify_run` on the written files is added to
    ``summary.json`` (key ``verdict``) and returned under ``report``.
    """
    from . import runfiles
    from .sim.run import write_outputs
    from .sim.world import simulate
    from .verify import verify_run

    bar = _LazyProgress(scenario.horizon, f"simulating {scenario.name}")
    t0 = time.perf_counter()
    try:
        result = simulate(scenario, on_progress=bar)
    except InfeasibleTaskError as err:  # a local task with no accepting run
        raise _in_file(scenario, err) from None
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    summary = write_outputs(result, out, figures=figures, progress=True)
    report = verify_run(out)
    summary["verdict"] = {"ok": report.ok, "violations": len(report.violations)}
    runfiles.write_summary(out / runfiles.SUMMARY_FILE, summary)
    summary["wall_s"] = wall
    summary["report"] = report
    log.info(
        "simulated %.1f s in %.2f s (%.0fx real time)",
        scenario.horizon,
        wall,
        scenario.horizon / wall,
    )
    return summary


def _configure_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--no-figures", action="store_true", help="skip figures and animation")


def print_requests(
    summary: dict[str, Any], console: Any, title: str = "contingent requests"
) -> None:
    """The summary's request rounds as a table: sent, confirmed, finished."""
    from rich.table import Table

    table = Table(title=title)
    for col in ("request", "from", "to", "kind", "sent", "confirmed", "finished"):
        table.add_column(col)
    for r in summary["requests"]:
        table.add_row(
            r["name"],
            r["from"],
            r["to"],
            r["kind"],
            *(_s(r[k]) for k in ("sent_at", "confirmed_at", "finished_at")),
        )
    console.print(table)


def _s(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f} s"


@command("run", "simulate a scenario and write its output files", _configure_run)
def cmd_run(args: argparse.Namespace) -> int:
    from rich.console import Console

    sc = load_scenario(args.scenario)
    summary = run_scenario(sc, args.out, figures=not args.no_figures)
    console = Console()
    print_requests(summary, console)
    console.print(f"simulated {sc.horizon:.1f} s in {summary['wall_s']:.2f} s; files in {args.out}")
    _print_verdict(summary["report"], console)
    return 0


def _print_verdict(report: Any, console: Any) -> None:
    if report.ok:
        console.print("verify: every local task, service, formation and protocol rule holds")
        return
    console.print(f"verify: {len(report.violations)} violation(s):")
    for v in report.violations:
        console.print("  " + v.format_line(), markup=False)


def _configure_verify(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "run_dir", type=Path, help="a run directory (mascot run, mascot launch, or robot logs)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


@command(
    "verify", "judge a recorded run against every agent's specification (7)-(9)", _configure_verify
)
def cmd_verify(args: argparse.Namespace) -> int:
    from .verify import main_verify

    return main_verify(args.run_dir, args.json)


def _configure_figures(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", type=Path, help="a run directory written by mascot run")
    p.add_argument("--no-animation", action="store_true", help="skip the animation")


@command("figures", "draw the figures of an existing run directory", _configure_figures)
def cmd_figures(args: argparse.Namespace) -> int:
    from .runfiles import load_run
    from .viz import render_all

    paths = render_all(load_run(args.run_dir), args.run_dir, animation=not args.no_animation)
    for p in paths:
        print(p)
    return 0


# -------------------------------------------------------------------------- generate


def _configure_generate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--agents", type=int, required=True, help="number of agents N")
    p.add_argument("--regions", type=int, required=True, help="number of regions M")
    p.add_argument("--seed", type=int, required=True, help="random seed")
    p.add_argument("--horizon", type=float, default=60.0, help="horizon (s)")
    p.add_argument(
        "--comm-radius", type=float, default=None, help="communication radius (m); default 0.45 R"
    )
    p.add_argument(
        "--forbidden-followers",
        type=float,
        default=0.0,
        help="chance that a formation may go to a follower whose task forbids regions",
    )
    p.add_argument(
        "--unicycles", type=float, default=0.0, help="chance that an agent is a unicycle robot"
    )
    p.add_argument("--out", type=Path, required=True, help="scenario file to write")


@command("generate", "write a random valid scenario (same seed, same file)", _configure_generate)
def cmd_generate(args: argparse.Namespace) -> int:
    from .generate import generate, to_toml
    from .runfiles import atomic_write_text
    from .scenario import parse_scenario

    if args.agents < 1 or args.regions < 4:
        raise ScenarioError(str(args.out), "", "need --agents >= 1 and --regions >= 4")
    data = generate(
        args.agents,
        args.regions,
        args.seed,
        horizon=args.horizon,
        comm_radius=args.comm_radius,
        forbidden_followers=args.forbidden_followers,
        unicycles=args.unicycles,
    )
    text = to_toml(data)
    import tomllib

    parse_scenario(tomllib.loads(text), source=str(args.out))  # what we write is valid
    atomic_write_text(args.out, text)
    print(args.out)
    return 0


# ----------------------------------------------------------------------------- bench

DEFAULT_INSTANCES = (
    Path(__file__).resolve().parents[2] / "benchmarks" / "data" / "planning_instances.json"
)
DEFAULT_BASELINE = DEFAULT_INSTANCES.with_name("baseline.json")


def _configure_bench(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=["plan", "replan", "sim"], help="which benchmark")
    p.add_argument(
        "--instances", type=Path, default=DEFAULT_INSTANCES, help="planning instances (JSON)"
    )
    p.add_argument("--runs", type=int, default=7, help="timed runs per case (median)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _bench_table(title: str, rows: list[dict[str, Any]], columns: list[tuple[str, str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for _, head in columns:
        table.add_column(head, justify="right")
    for r in rows:
        table.add_row(*(_fmt(r.get(k)) for k, _ in columns))
    Console().print(table)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1000 else f"{v:.0f}"
    return "" if v is None else str(v)


@command("bench", "benchmarks: plan, replan or sim (docs/performance.md)", _configure_bench)
def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    if args.runs < 1:
        raise ScenarioError("--runs", "", "must be >= 1")
    if args.what == "plan":
        if not args.instances.exists():
            raise ScenarioError(str(args.instances), "", "no such file")
        try:
            instances = bench.load_instances(args.instances)
        except (ValueError, KeyError) as err:
            raise ScenarioError(
                str(args.instances), "instances", f"not a benchmark file ({err})"
            ) from None
        rows = bench.bench_plan(instances, runs=max(args.runs, 5))
        if args.json:
            print(json.dumps({"machine": bench.machine(), "instances": rows}, indent=2))
            return 0
        base = {}
        if DEFAULT_BASELINE.exists():
            base = json.loads(DEFAULT_BASELINE.read_text())["instances"]
        for r in rows:
            b = base.get(r["name"])
            if b:
                r["baseline_ms"] = b["pmastg_ms_best"]
                r["speedup"] = b["pmastg_ms_best"] / r["median_ms"]
                r["optimum"] = b["optimum_cost"]
        _bench_table(
            "planning (median, Spot translation included)",
            rows,
            [
                ("name", "instance"),
                ("M", "M"),
                ("buchi_states", "|Q|"),
                ("product_states", "product states"),
                ("median_ms", "ms"),
                ("baseline_ms", "P_MAS_TG ms"),
                ("speedup", "speed-up"),
                ("cost", "cost"),
                ("optimum", "optimum"),
            ],
        )
        return 0
    if args.what == "replan":
        rows = bench.bench_replan(bench.replan_cases(args.instances), runs=args.runs)
        if args.json:
            print(json.dumps({"machine": bench.machine(), "cases": rows}, indent=2))
            return 0
        _bench_table(
            "adding one service (feasibility check + replan)",
            rows,
            [("case", "case"), ("pending", "pending"), ("median_ms", "ms"), ("plan", "new plan")],
        )
        return 0
    rows = bench.bench_sim(bench.sim_scenarios(), runs=max(1, min(args.runs, 3)))
    if args.json:
        print(json.dumps({"machine": bench.machine(), "runs": rows}, indent=2))
        return 0
    _bench_table(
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
    )
    return 0


# ------------------------------------------------------------------------------ demo

CASE_STUDY = Path(__file__).resolve().parent / "data" / "paper_case_study.toml"
"""The built-in case study (``scenarios/paper_case_study.toml`` links to it)."""

PAPER_TIMELINE = {  # Section V-B (CASE_STUDY_NOTES.md)
    "F43": (0.1, 5.5),
    "S12": (0.6, 4.2),
    "S31": (0.6, 7.1),
    "S13": (5.5, 14.8),
    "F24": (7.7, 9.4),
    "F31": (14.8, 17.1),
}


def _configure_demo(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("out/case_study"), help="output directory")
    p.add_argument("--no-figures", action="store_true", help="skip figures and animation")


@command("demo", "run the paper's case study (Section V) into ./out/case_study", _configure_demo)
def cmd_demo(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    sc = load_scenario(CASE_STUDY)
    console = Console()
    cmd_plan(argparse.Namespace(scenario=CASE_STUDY, json=False))
    summary = run_scenario(sc, args.out, figures=not args.no_figures)
    table = Table(title="timeline: the paper (Section V-B) and this run")
    for col in ("task", "paper confirmed", "paper finished", "confirmed", "finished"):
        table.add_column(col)
    order = sorted(
        summary["requests"], key=lambda r: (r["confirmed_at"] is None, r["confirmed_at"] or 0)
    )
    for r in order:
        paper = PAPER_TIMELINE.get(r["name"], (None, None))
        table.add_row(
            r["name"], _s(paper[0]), _s(paper[1]), _s(r["confirmed_at"]), _s(r["finished_at"])
        )
    console.print(table)
    console.print(
        f"simulated {sc.horizon:.1f} s in {summary['wall_s']:.2f} s; "
        f"files and figures in {args.out}"
    )
    _print_verdict(summary["report"], console)
    return 0


# ------------------------------------------------------------------------------ main


def _plugin_commands() -> None:
    """Sub-commands defined next to the code they drive (``COMMANDS`` lists of
    ``(name, help, configure, handler)``): the distributed runtime's ``agent``/``launch``."""
    import importlib

    for module in ("mascot.runtime.cli",):
        try:
            mod = importlib.import_module(module)
        except ImportError as err:  # the runtime needs eclipse-zenoh
            log.debug("commands of %s unavailable: %s", module, err)
            continue
        for name, help_text, configure, handler in getattr(mod, "COMMANDS", ()):
            _COMMANDS.setdefault(name, (configure, handler, help_text))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    _plugin_commands()
    parser = argparse.ArgumentParser(
        prog="mascot",
        description="Multi-agent LTL planning with contingent service and formation requests.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (configure, _, help_text) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        configure(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mascot`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    handler = _COMMANDS[args.command][1]
    try:
        return handler(args)
    except MascotError as err:
        print(f"mascot: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mascot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
