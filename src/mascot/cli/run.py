"""``mascot run SCENARIO --out DIR`` and ``mascot demo``: simulate, write, draw, verify.

The destination is checked before the simulation starts, and the run is written into a
fresh directory next to it that is renamed into place when complete
(:func:`mascot.run.directory.staged_run_dir`): ``DIR`` is always one whole run. Exit status 1
when the run's own verdict lists violations.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .argtypes import positive_seconds
from .console import Status

if TYPE_CHECKING:
    from ..run.summary import Summary
    from ..scenario import Scenario
    from ..verify import Report

__all__ = [
    "configure",
    "run",
    "configure_demo",
    "run_demo",
    "run_scenario",
    "RunOutcome",
    "RUN_FILES",
]

log = logging.getLogger("mascot.cli")

RUN_FILES = ("trajectory.csv", "events.jsonl", "formation.csv", "summary.json")
"""The four files of every run, in the order they are listed (docs/outputs.md)."""


@dataclass(frozen=True)
class RunOutcome:
    """What :func:`run_scenario` did.

    Attributes
    ----------
    summary
        The summary written (summary.json, its ``verdict`` included).
    report
        The verification of the run.
    wall_s
        The simulation's wall time (s).
    files
        The paths written (below the run directory), sorted.
    """

    summary: Summary
    report: Report
    wall_s: float
    files: list[Path]


def run_scenario(
    scenario: Scenario,
    out: Path,
    *,
    figures: bool,
    force: bool = False,
    status: Status | None = None,
    snapshots: Sequence[float] | None = None,
    horizon: float | None = None,
    animation: bool = True,
) -> RunOutcome:
    """Simulate, write the output files (and figures), verify the run; say what was done.

    The verdict of :func:`mascot.verify.verify_record` on the run's record (what its files
    hold) is part of ``summary.json`` (key ``verdict``); the outcome holds the summary, the
    report, the simulation's wall time and the paths written (below ``out``).

    Parameters
    ----------
    scenario
        The scenario to simulate.
    out
        The run directory (checked first; replaced whole when the run is complete).
    figures
        Also draw the figures and the animation.
    force
        ``--force``: replace a previous run in ``out`` (as without it; a directory holding
        what mascot did not write is refused either way).
    status
        Where progress goes (default: standard error, rich bars on a terminal).
    snapshots
        Times of Figure 3's panels (s); default: the paper's for the case study, spread
        over the run otherwise (docs/figures.md).
    animation
        With ``figures``, also draw the animation (the slowest figure).
    horizon
        Simulate this long (s, at most the scenario's horizon; ``None``: the scenario's):
        a shorter run, recorded and verified as one (summary.json ``horizon``).

    Raises
    ------
    RunDirError
        ``out`` cannot take a run; raised before the simulation.
    ScenarioError
        A local task with no accepting run.
    """
    from dataclasses import replace

    from ..errors import InfeasibleTaskError
    from ..run.directory import staged_run_dir
    from ..run.record import SUMMARY_FILE
    from ..run.write import write_logs, write_summary
    from ..sim.world import simulate
    from ..verify import verify_record
    from .plan import in_file

    status = status or Status()
    end = scenario.horizon if horizon is None else horizon
    with staged_run_dir(out, force=force) as stage:
        t0 = time.perf_counter()
        with status.simulation(end, f"simulating {scenario.name}") as tick:
            try:
                result = simulate(scenario, horizon=end, on_progress=tick)
            except InfeasibleTaskError as err:  # a local task with no accepting run
                raise in_file(scenario, err) from None
        wall = time.perf_counter() - t0
        record = replace(result, run_dir=stage)
        with status.stage("writing run files"):
            write_logs(stage, record)
        if figures:
            from ..viz import render_all

            with status.stage("drawing figures", spinner=False):  # the GIF has its own bar
                render_all(record, stage, times=snapshots, animation=animation, progress=status.tty)
        with status.stage("verifying"):
            report = verify_record(record)
        # summary.json is written once, whole: the run's summary with the verdict
        summary = record.summary.replace(verdict=report.verdict())
        write_summary(stage / SUMMARY_FILE, summary)
        written = sorted(p.relative_to(stage) for p in stage.rglob("*") if p.is_file())
    log.info(
        "simulated %.1f s in %.2f s (%.0fx real time)",
        scenario.horizon,
        wall,
        end / wall,
    )
    return RunOutcome(summary, report, wall, [out / p for p in written])


def _out_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    p.add_argument(
        "--no-animation",
        action="store_true",
        help="draw the figures but not the animation (most of the figures' time)",
    )
    p.add_argument("--snapshots", metavar="T1,T2,...", help="snapshot times (s), e.g. 5,10,30")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace a previous run in --out (as without it); a directory holding files "
        "mascot did not write is refused, with or without --force",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: the files written and the verdict",
    )
    p.add_argument(
        "--horizon",
        type=positive_seconds,
        default=None,
        help="simulated seconds, at most the scenario's horizon (default: the scenario's); "
        "the run is recorded and verified as a run of that horizon",
    )


def _run_horizon(scenario: Scenario, args: argparse.Namespace) -> float | None:
    """``--horizon``, checked against the scenario before anything runs (exit 2)."""
    h: float | None = getattr(args, "horizon", None)
    if h is not None and h > scenario.horizon:
        from ..errors import ScenarioError

        raise ScenarioError(
            scenario.source or scenario.name,
            "horizon",
            f"--horizon {h:g} s is longer than the scenario's {scenario.horizon:g} s "
            "(a run may be shortened; lengthen the scenario's horizon instead)",
        )
    return h


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot run``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="run directory to write (a previous run there is replaced whole)",
    )
    _out_args(p)


def json_summary(scenario: Scenario, out: Path, outcome: RunOutcome) -> dict[str, Any]:
    """The ``--json`` object of ``mascot run`` and ``mascot demo``.

    Parameters
    ----------
    scenario
        The scenario simulated.
    out
        The run directory.
    outcome
        :func:`run_scenario`'s result.
    """
    from .console import verdict_of

    return {
        "scenario": scenario.name,
        "source": scenario.source,
        "out": str(out),
        "horizon": outcome.summary.horizon,
        "wall_s": outcome.wall_s,
        "files": [str(p) for p in outcome.files],
        "requests": outcome.summary.requests,
        "verdict": verdict_of(outcome.report),
    }


def _snapshots(args: argparse.Namespace) -> tuple[float, ...] | None:
    """``--snapshots``, parsed before anything is simulated (a bad value is exit 2)."""
    if args.snapshots is None:
        return None
    from ..viz.snapshots import parse_snapshot_times

    return parse_snapshot_times(args.snapshots)


def _run_from_args(
    scenario: Scenario, args: argparse.Namespace, snapshots: tuple[float, ...] | None
) -> RunOutcome:
    """:func:`run_scenario` with the options ``mascot run`` and ``mascot demo`` share."""
    return run_scenario(
        scenario,
        args.out,
        figures=not args.no_figures,
        animation=not args.no_animation,
        force=args.force,
        status=Status(quiet=bool(args.quiet)),
        snapshots=snapshots,
        horizon=_run_horizon(scenario, args),
    )


def _exit_status(outcome: RunOutcome) -> int:
    return 0 if outcome.report.ok else 1


def run(args: argparse.Namespace) -> int:
    """``mascot run SCENARIO --out DIR``: exit 1 when the verdict lists violations.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..run.directory import check_destination
    from ..scenario import load_scenario
    from .console import console, print_requests, print_verdict

    check_destination(args.out, force=args.force)
    snapshots = _snapshots(args)
    sc = load_scenario(args.scenario)
    outcome = _run_from_args(sc, args, snapshots)
    if args.json:
        print(json.dumps(json_summary(sc, args.out, outcome), indent=2))
        return _exit_status(outcome)
    con = console(bool(args.quiet))
    print_requests(outcome.summary.to_json(), con)
    horizon, wall = outcome.summary.horizon, outcome.wall_s
    con.print(f"simulated {horizon:.1f} s in {wall:.2f} s; files in {args.out}")
    print_verdict(outcome.report, con)
    return _exit_status(outcome)


# ------------------------------------------------------------------------------ demo


def configure_demo(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot demo``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument(
        "--out", type=Path, default=Path("out/case_study"), help="run directory to write"
    )
    _out_args(p)


def run_demo(args: argparse.Namespace) -> int:
    """``mascot demo``: the case study's plans, run, timeline against the paper, verdict.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from .. import data
    from ..run.directory import check_destination
    from ..scenario import load_scenario
    from .console import console, print_verdict, seconds
    from .plan import initial_plans, print_plans

    check_destination(args.out, force=args.force)
    snapshots = _snapshots(args)
    sc = load_scenario(data.CASE_STUDY)
    con = console(bool(args.quiet) or args.json)
    plans = initial_plans(sc)
    print_plans(sc, plans, con)
    outcome = _run_from_args(sc, args, snapshots)
    if args.json:
        obj = json_summary(sc, args.out, outcome)
        obj["plans"] = [{k: v for k, v in p.items() if k != "notation"} for p in plans]
        obj["paper_timeline"] = {
            k: {"confirmed": c, "finished": f} for k, (c, f) in data.paper_timeline().items()
        }
        print(json.dumps(obj, indent=2))
        return _exit_status(outcome)
    from rich.table import Table

    paper_timeline = data.paper_timeline()
    table = Table(
        title="timeline: the paper (Section V-B) and this run",
    )
    for col in ("task", "paper confirmed", "paper finished", "confirmed", "finished"):
        table.add_column(col)
    order = sorted(
        outcome.summary.requests,
        key=lambda r: (r["confirmed_at"] is None, r["confirmed_at"] or 0),
    )
    for r in order:
        paper = paper_timeline.get(r["name"], (None, None))
        table.add_row(
            r["name"],
            seconds(paper[0]),
            seconds(paper[1]),
            seconds(r["confirmed_at"]),
            seconds(r["finished_at"]),
        )
    con.print(table)
    con.print(
        f"simulated {outcome.summary.horizon:.1f} s in {outcome.wall_s:.2f} s; "
        f"files and figures in {args.out}"
    )
    con.print(
        "why this timeline differs from the paper's (its times cannot hold with the 1 m "
        "communication radius; requests are sent when robots first meet; S13 and F31 are "
        "confirmed at one meeting): docs/case-study.md, Timeline"
    )
    print_verdict(outcome.report, con)
    return _exit_status(outcome)
