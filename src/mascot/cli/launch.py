"""``mascot launch``: a world process and one process per agent on this machine, and the
report of the run it printed (a table, or ``--json``).

The supervision is the library's :class:`~mascot.runtime.launch.Launcher`; this module
parses the arguments, hands the launcher the command line's entry point (what each forked
child runs) and prints the report from the run files. It exits with the launcher's status:
the world's, 2 when an agent failed on its input, 3 when the world process died without
finishing; a completed run whose verdict (:func:`mascot.verify.verify_run` on its files)
lists violations exits 1, as ``mascot run`` does (docs/runtime.md, "Exit statuses").
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from ..errors import MascotError, RunDirError
from ..scenario import load_scenario
from .runtime import add_world_args, run_options, secret_of, stop_on_signals, team_of

__all__ = ["configure_launch", "cmd_launch", "CHILD_PRELOAD"]

CHILD_PRELOAD = ("mascot.cli.runtime", "mascot.runtime.world_node", "mascot.runtime.agent_node")
"""Modules the launcher's fork server imports once, so that every process forked from it
(a ``mascot world`` or ``mascot agent``) starts with them."""


def configure_launch(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot launch``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    add_world_args(p)
    p.add_argument(
        "--team", default=None, help="team namespace mascot/<team>/ (default: the scenario's name)"
    )
    p.add_argument(
        "--endpoint",
        default=None,
        metavar="LOCATOR",
        help="where the world listens and the agents connect (default: a free tcp/127.0.0.1 port)",
    )
    p.add_argument(
        "--respawn",
        type=float,
        default=None,
        metavar="SECONDS",
        help="restart an agent process that died after this delay (default: never)",
    )
    p.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="Zenoh configuration file passed to every process (docs/runtime.md)",
    )
    p.add_argument(
        "--secret-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="the team's secret (first line; mode 600) for every process, e.g. to add an "
        "agent from another machine (default: a fresh secret for each run)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: the files written, the runtime's record and the verdict",
    )


def cmd_launch(args: argparse.Namespace) -> int:
    """``mascot launch SCENARIO --out DIR``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..runtime.forks import fork_server
    from .main import main

    run = run_options(args)
    if args.respawn is not None and args.respawn < 0:
        raise MascotError(f"--respawn must be >= 0, got {args.respawn}")
    if args.zenoh_config is not None and not args.zenoh_config.is_file():
        raise MascotError(f"--zenoh-config {args.zenoh_config}: no such file")
    # the fork server first: its imports of the runtime (about 0.5 s) run while this
    # process imports the launcher and checks the scenario and the destination
    forks = fork_server(main, CHILD_PRELOAD)
    if forks is not None:
        forks.start_server()
    from ..run.directory import check_destination
    from ..runtime.keys import KeyExprError
    from ..runtime.launch import Launcher, LaunchOptions, check_endpoint, free_endpoint
    from ..runtime.team import Team

    sc = load_scenario(args.scenario)
    check_destination(args.out)
    try:
        Team(sc)  # ids usable as key segments
    except KeyExprError as err:
        raise MascotError(f"{args.scenario}: {err}") from None
    opts = LaunchOptions(
        scenario_path=args.scenario.resolve(),
        out=args.out.resolve(),
        team=team_of(args, sc),
        endpoint=check_endpoint(args.endpoint) if args.endpoint else free_endpoint(),
        respawn=args.respawn,
        zenoh_config=args.zenoh_config.resolve() if args.zenoh_config else None,
        # world and agent log at INFO by default; -v more (launch -vv: their debug lines)
        verbose=max(0, getattr(args, "verbose", 0) - 1),
        secret=secret_of(args),
        **run,
    )
    t0 = time.perf_counter()
    launcher = Launcher(sc, opts, child_main=main, child_preload=CHILD_PRELOAD, forks=forks)
    rc = launcher.run(stop_on_signals())
    wall = time.perf_counter() - t0
    report = _verdict(opts.out) if rc == 0 else None
    # as `mascot run`: a completed run whose verdict lists violations exits 1
    status = 1 if rc == 0 and report is not None and not report.ok else rc
    if getattr(args, "json", False):
        obj = _json_report(opts.out, rc, wall)
        obj["exit_status"] = status
        print(json.dumps(obj, indent=2))
    else:
        _report(opts.out, rc, wall, quiet=bool(getattr(args, "quiet", 0)), verdict=report)
    return status


def _verdict(out: Path) -> Any:
    """The :class:`~mascot.verify.Report` of the run files in ``out`` (None: none written,
    or unreadable, which the report says)."""
    from ..run.record import SUMMARY_FILE

    if not (out / SUMMARY_FILE).exists():
        return None
    from ..verify import verify_run

    try:
        return verify_run(out)
    except RunDirError:
        return None


def _json_report(out: Path, rc: int, wall: float) -> dict[str, Any]:
    """``mascot launch --json``: what was written, the runtime's record and the verdict."""
    from ..run.read import read_summary_json

    obj: dict[str, Any] = {"out": str(out), "status": rc, "wall_s": wall, "files": []}
    obj["files"] = sorted(str(p) for p in out.rglob("*") if p.is_file())
    summary = read_summary_json(out)
    if summary is None:
        obj.update(runtime=None, requests=None, verdict=None)
        return obj
    from ..verify import verify_run
    from .console import verdict_of

    obj["runtime"] = summary.get("runtime")
    obj["requests"] = summary.get("requests")
    try:
        obj["verdict"] = verdict_of(verify_run(out))
    except RunDirError as err:
        obj["verdict"] = {"ok": False, "error": str(err)}
    return obj


def _report(out: Path, rc: int, wall: float, *, quiet: bool = False, verdict: Any = None) -> None:
    from ..run.read import read_summary_json
    from .console import console as make_console
    from .console import print_requests, print_verdict

    console = make_console(quiet)
    summary = read_summary_json(out)
    if summary is None:
        console.print(f"no run files written (status {rc}); logs in {out / 'logs'}")
        return
    print_requests(summary, console, title="contingent requests (distributed run)")
    rt = summary.get("runtime", {})
    lost = rt.get("agents_lost") or []
    state = "completed" if rt.get("completed") else f"stopped at t = {rt.get('t_end', 0):.2f} s"
    if rt.get("checkpoint"):
        state += " (the world died: these are its last checkpoint's files)"
    console.print(
        f"{rt.get('clock', '?')} run {state} in {wall:.1f} s wall; "
        f"{len(lost)} agent losses; rejected payloads {rt.get('rejected_payloads') or 0}; "
        f"files in {out}"
    )
    if verdict is not None:
        print_verdict(verdict, console)
