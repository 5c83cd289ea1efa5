"""The field mode's commands (docs/runtime.md, "Field mode"): ``mascot robot`` (one robot,
as it runs on the robot's computer), ``mascot field`` (the whole team here, with ``sim``
ports) and ``mascot record`` (the passive recorder, or with ``--merge`` a run's files
from its robots' journals and a recorder's copies).

The library does the work (:mod:`mascot.field`); this module parses, calls and prints.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from ..errors import MascotError
from ..scenario import Scenario, load_scenario
from .ros2 import ros2_args, ros2_factory
from .runtime import (
    bus_args,
    bus_config,
    secret_arg,
    secret_of,
    stop_on_signals,
    team_of,
    timestamped_logs,
)

__all__ = [
    "configure_robot",
    "cmd_robot",
    "configure_field",
    "cmd_field",
    "configure_record",
    "cmd_record",
]

log = logging.getLogger(__name__)


def _team_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--team", default=None, help="team namespace mascot/<team>/ (default: the scenario's name)"
    )


def _positive(name: str, value: float | None) -> float | None:
    if value is not None and not value > 0:
        raise MascotError(f"{name} must be > 0, got {value}")
    return value


def _age_bound(sc: Scenario, max_age: float | None) -> float:
    """The age bound of neighbour poses the run uses, checked against every formation
    (docs/control.md 9.12): ``--max-age`` (refused if a formation cannot take it), or 3 dt
    (a formation that takes less is named in a warning)."""
    from ..field.loop import DEFAULT_AGE_PERIODS
    from ..scenario.field_checks import field_age_bound

    age = _positive("--max-age", max_age)
    return field_age_bound(sc, age, DEFAULT_AGE_PERIODS * sc.controller.dt)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pace",
        type=float,
        default=1.0,
        metavar="X",
        help="the robots' clocks run X times as fast as the wall clock (default 1: real time)",
    )
    p.add_argument(
        "--max-age",
        type=float,
        default=None,
        metavar="S",
        help="a neighbour's pose is used while younger than S seconds (default 3 dt); an S "
        "with which a formation's funnel is not guaranteed is refused",
    )
    p.add_argument(
        "--horizon", type=float, default=None, help="seconds to run (default: the scenario's)"
    )
    p.add_argument(
        "--start-timeout",
        type=float,
        default=60.0,
        metavar="S",
        help="seconds to wait for the start (default 60)",
    )


# ----------------------------------------------------------------------- robot


def configure_robot(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot robot``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file (the same on every robot)")
    p.add_argument("--id", required=True, help="the agent this robot runs")
    p.add_argument(
        "--port",
        default="sim",
        metavar="PORT",
        help="the robot port: sim (the robot's model, integrated here; default), ros2 (a "
        "ROS 2 robot through rmw_zenoh: docs/robots.md) or package.module:Class (a driver: "
        "Class(agent, clock) with read, command, stop)",
    )
    p.add_argument(
        "--run", default=None, help="the run's id (default: one made from the start time)"
    )
    when = p.add_mutually_exclusive_group()
    when.add_argument(
        "--start-at",
        type=float,
        default=None,
        metavar="EPOCH",
        help="the wall time (s since 1970) at which the robots' clocks read 0 "
        "(default: 2 s from now)",
    )
    when.add_argument(
        "--start-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="wait, once ready, for FILE to name the start time (mascot field writes it)",
    )
    p.add_argument(
        "--journal",
        type=Path,
        default=None,
        help="the robot's journal (its samples, events and messages; a restart replays it)",
    )
    _common(p)
    secret_arg(p)
    bus_args(p, listen_default=None)
    ros2_args(p)


def cmd_robot(args: argparse.Namespace) -> int:
    """``mascot robot SCENARIO --id I``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..field.node import RobotNode, RobotOptions
    from ..runtime.keys import KeyExprError, check_segment

    sc = load_scenario(args.scenario)
    bus = bus_config(args, listen_default=None, connect_default=None)
    team = team_of(args, sc)
    start = args.start_at
    if start is None and args.start_file is None:
        start = time.time() + 2.0
    run = args.run if args.run is not None else f"field{int(start or 0)}"
    try:
        check_segment("--run", run)
    except KeyExprError as err:
        raise MascotError(str(err)) from None
    pace = _positive("--pace", args.pace) or 1.0
    # the port first: a port that cannot be made is the one error to report
    port = ros2_factory(args, sc, pace) if args.port == "ros2" else args.port
    opts = RobotOptions(
        team=team,
        bus=bus,
        run=run,
        start=start,
        start_file=args.start_file,
        start_timeout=_positive("--start-timeout", args.start_timeout) or 60.0,
        journal=args.journal,
        secret=secret_of(args),
        pace=pace,
        max_age=_positive("--max-age", args.max_age),
        horizon=_positive("--horizon", args.horizon),
    )
    node = RobotNode(sc, str(args.id), opts, port=port)
    timestamped_logs()
    # once every option is known good: the age bound against every formation (a refusal
    # is the one error; a default the funnels do not take, a warning each)
    _age_bound(sc, args.max_age)
    return node.run(stop_on_signals())


# ----------------------------------------------------------------------- field


def configure_field(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot field``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    _team_arg(p)
    _common(p)
    p.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    p.add_argument(
        "--port",
        choices=("sim", "ros2"),
        default="sim",
        help="the robots' port: sim (default), or ros2 against one ROS 2 robot stand-in "
        "per robot (mascot ros2-standin; docs/robots.md)",
    )
    p.add_argument(
        "--udp",
        action="store_true",
        help="each robot also listens and connects on UDP and its pose broadcasts take it, "
        "as on a lossy network (docs/runtime.md; default: every link TCP, the loopback "
        "loses nothing)",
    )
    p.add_argument(
        "--secret-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="the team's secret (first line; mode 600) for every robot "
        "(default: a fresh secret for each run)",
    )


def cmd_field(args: argparse.Namespace) -> int:
    """``mascot field SCENARIO --out RUN``: 0 when the run verifies, 1 on violations, 3 when
    a robot failed.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..field.team import FieldOptions, FieldTeam
    from ..run.directory import check_destination
    from ..runtime.keys import KeyExprError
    from ..runtime.team import Team

    sc = load_scenario(args.scenario)
    _age_bound(sc, args.max_age)  # refused here, before anything starts; robots check again
    check_destination(args.out)
    try:
        Team(sc)
    except KeyExprError as err:
        raise MascotError(f"{args.scenario}: {err}") from None
    if args.port == "ros2":
        from ..field.ros2.messages import Codec

        Codec("jazzy")  # rosbags installed? (one line naming the extra if not)
    opts = FieldOptions(
        scenario_path=args.scenario.resolve(),
        out=args.out.resolve(),
        team=team_of(args, sc),
        pace=_positive("--pace", args.pace) or 1.0,
        max_age=_positive("--max-age", args.max_age),
        horizon=_positive("--horizon", args.horizon),
        start_timeout=_positive("--start-timeout", args.start_timeout) or 60.0,
        figures=not args.no_figures,
        secret=secret_of(args) if args.secret_file is not None else None,
        verbose=max(0, getattr(args, "verbose", 0) - 1),
        port=args.port,
        pose_udp=args.udp,
    )
    t0 = time.perf_counter()
    rc = FieldTeam(sc, opts).run(stop_on_signals())
    return _report(opts.out, rc, time.perf_counter() - t0, quiet=bool(getattr(args, "quiet", 0)))


def _report(out: Path, rc: int, wall: float, *, quiet: bool) -> int:
    from ..run.read import read_summary_json
    from ..verify import verify_run
    from .console import console as make_console
    from .console import print_requests, print_verdict

    console = make_console(quiet)
    summary = read_summary_json(out)
    if summary is None:
        console.print(f"no run files written (status {rc}); logs in {out / 'logs'}")
        return rc or 3
    print_requests(summary, console, title="contingent requests (field run)")
    rt = summary.get("runtime", {})
    report = verify_run(out)
    console.print(
        f"field run of {len(rt.get('robots', {}))} robots in {wall:.1f} s wall; "
        f"{rt.get('late_periods', 0)} late and {rt.get('missed_periods', 0)} missed periods; "
        f"verify: {'OK' if report.ok else f'{len(report.violations)} violation(s)'}; "
        f"files in {out}"
    )
    if not report.ok:
        print_verdict(report, console)  # which violations, as `mascot launch` lists them
    if rc:
        return rc
    return 0 if report.ok else 1


# ---------------------------------------------------------------------- record


def configure_record(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot record``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file the robots run")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument(
        "--merge",
        nargs="+",
        type=Path,
        default=None,
        metavar="JOURNAL",
        help="merge these journals (the robots' own, a recorder's copies in RUN/heard/) into "
        "the run's files, with no network; without --merge: record the team live",
    )
    p.add_argument(
        "--horizon", type=float, default=None, help="the horizon (default: the scenario's)"
    )
    p.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    live = p.add_argument_group("recording live (without --merge; --team below)")
    live.add_argument(
        "--run", default=None, help="the run to record (default: the first one heard)"
    )
    live.add_argument(
        "--idle",
        type=float,
        default=10.0,
        metavar="S",
        help="end when nothing has arrived for S seconds (default 10); it ends anyway "
        "once every robot has ended",
    )
    live.add_argument(
        "--wait",
        type=float,
        default=120.0,
        metavar="S",
        help="seconds to wait for the first line (default 120)",
    )
    secret_arg(p)
    bus_args(p, listen_default=None)


def cmd_record(args: argparse.Namespace) -> int:
    """``mascot record SCENARIO --out RUN`` (live) or ``... --merge JOURNAL...``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..field.team import merge_files
    from ..run.directory import check_destination
    from ..sim.run import write_outputs

    sc = load_scenario(args.scenario)
    check_destination(args.out)
    horizon = _positive("--horizon", args.horizon)
    if args.merge is None:
        return _record_live(args, sc, horizon)
    for p in args.merge:
        if not p.is_file():
            raise MascotError(f"--merge {p}: no such file")
    record = merge_files(sc, list(args.merge), horizon=horizon)
    write_outputs(record, args.out, figures=not args.no_figures)
    print(f"merged {len(args.merge)} journals into {args.out}")
    return 0


def _record_live(args: argparse.Namespace, sc: Scenario, horizon: float | None) -> int:
    from ..field.merge import merge_journals
    from ..field.recorder import Recorder, RecorderOptions
    from ..sim.run import write_outputs

    opts = RecorderOptions(
        team=team_of(args, sc),
        bus=bus_config(args, listen_default=None, connect_default=None),
        out=args.out,
        secret=secret_of(args),
        run=args.run,
        idle=_positive("--idle", args.idle) or 10.0,
        wait=_positive("--wait", args.wait) or 120.0,
    )
    rec = Recorder(sc, opts)
    timestamped_logs()
    heard = rec.run(stop_on_signals())
    if not heard:
        raise MascotError(f"recorder: nothing heard from team {opts.team}")
    record = merge_journals(
        sc,
        heard,
        horizon=horizon,
        runtime={"team": opts.team, "authenticated": opts.secret is not None},
    )
    write_outputs(record, args.out, figures=not args.no_figures)
    gaps = rec.heard.gaps()
    print(
        f"recorded {rec.lines} lines of {len(heard)} robots of run {rec.heard.run} into "
        f"{args.out} (periods not heard between first and last, missed ones included: "
        f"{sum(gaps.values())}; rejected: {sum(rec.rejected.values())}); "
        f"fill the gaps with mascot record --merge {args.out}/heard/*.jsonl JOURNAL..."
    )
    return 0
