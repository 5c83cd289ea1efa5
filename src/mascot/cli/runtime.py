"""The distributed runtime's process commands, ``mascot agent`` and ``mascot world``, and
what they share with ``mascot launch`` (:mod:`mascot.cli.launch`): the Zenoh, clock and
secret arguments and the signal handling.

The commands parse their arguments and call the library :mod:`mascot.runtime`
(:class:`~mascot.runtime.agent_node.AgentNode`, :class:`~mascot.runtime.world_node.WorldNode`).
They are registered in :data:`mascot.cli.registry.COMMANDS` (``configure_*`` adds a
command's arguments, ``cmd_*`` runs it); this module is imported only when one of the
runtime's commands is chosen. ``world`` and ``agent`` log at INFO by default (their
start-up lines). Bad input raises a :class:`~mascot.errors.MascotError` (one line, exit
status 2); SIGINT and SIGTERM stop a command cleanly (exit status 130 when a run was cut
short; ``mascot agent`` exits 0). Every status is listed in docs/runtime.md ("Exit
statuses").
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import MascotError
from ..runtime.keys import KeyExprError, check_segment
from ..scenario import load_scenario

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = [
    "DEFAULT_ENDPOINT",
    "configure_agent",
    "configure_world",
    "cmd_agent",
    "cmd_world",
    "stop_on_signals",
    "team_of",
    "add_world_args",
    "run_options",
    "secret_of",
    "bus_args",
    "bus_config",
    "secret_arg",
    "timestamped_logs",
]

log = logging.getLogger(__name__)

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


# ---------------------------------------------------------------------- shared


def stop_on_signals() -> threading.Event:
    """An event set by SIGINT or SIGTERM (repeated signals only set it again).

    Returns
    -------
    threading.Event
        Set when the process is asked to stop; the runtime's loops poll it.
    """
    stop = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        if not stop.is_set():
            log.warning("%s received; stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def timestamped_logs() -> None:
    """Process logs with wall-clock times (they are read side by side)."""
    fmt = logging.Formatter(
        "%(asctime)s.%(msecs)03d %(levelname)s %(name)s: %(message)s", "%H:%M:%S"
    )
    for h in logging.getLogger().handlers:
        h.setFormatter(fmt)


def team_of(args: argparse.Namespace, scenario: Scenario) -> str:
    """The team namespace: ``--team``, else the scenario's name, checked as a key segment.

    Parameters
    ----------
    args
        The parsed command line (its ``team``).
    scenario
        The loaded scenario.

    Raises
    ------
    MascotError
        The name cannot be a key-expression segment.
    """
    team = args.team if args.team is not None else scenario.name
    try:
        return check_segment("--team", team)
    except KeyExprError as err:
        if args.team is None:
            raise MascotError(
                f"scenario name {team!r} cannot be a team name; give --team"
            ) from None
        raise MascotError(str(err)) from None


def bus_args(p: argparse.ArgumentParser, *, listen_default: str | None) -> None:
    """Add the Zenoh options every runtime command shares (``--endpoint``, ``--listen``,
    ``--mode``, ``--scouting``, ``--zenoh-config``, ``--team``).

    Parameters
    ----------
    p
        The command's parser.
    listen_default
        The endpoint the command listens on when ``--listen`` is not given (its help says
        so), or ``None`` for a command that connects by default.
    """
    g = p.add_argument_group("Zenoh")
    g.add_argument(
        "--endpoint",
        action="append",
        default=None,
        metavar="LOCATOR",
        help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)"
        + ("" if listen_default else f"; default {DEFAULT_ENDPOINT}"),
    )
    g.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="LOCATOR",
        help="endpoint to listen on (repeatable)"
        + (f"; default {listen_default}" if listen_default else ""),
    )
    g.add_argument(
        "--mode", choices=["peer", "client"], default="peer", help="Zenoh mode (default peer)"
    )
    g.add_argument(
        "--scouting",
        action="store_true",
        help="turn on Zenoh's multicast scouting (off by default)",
    )
    g.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="Zenoh configuration file (JSON5: TLS, authentication; docs/runtime.md)",
    )
    g.add_argument(
        "--team", default=None, help="team namespace mascot/<team>/ (default: the scenario's name)"
    )


def bus_config(
    args: argparse.Namespace, *, listen_default: str | None, connect_default: str | None
) -> Any:
    """The :class:`~mascot.runtime.bus.BusConfig` of :func:`bus_args`' options.

    Parameters
    ----------
    args
        The parsed command line.
    listen_default
        The endpoint listened on without ``--listen``, or ``None``.
    connect_default
        The endpoint connected to without ``--endpoint`` (and without ``--listen``), or
        ``None``.

    Raises
    ------
    MascotError
        A bad locator, or a ``--zenoh-config`` that is no file.
    """
    from ..runtime.bus import BusConfig, endpoints
    from ..runtime.launch import check_endpoint

    connect = endpoints(args.endpoint) or (
        (connect_default,) if connect_default and not args.listen else ()
    )
    listen = endpoints(args.listen) or ((listen_default,) if listen_default else ())
    for e in (*connect, *listen):
        check_endpoint(e)
    if args.zenoh_config is not None and not args.zenoh_config.is_file():
        raise MascotError(f"--zenoh-config {args.zenoh_config}: no such file")
    return BusConfig(
        connect=connect,
        listen=listen,
        mode=args.mode,
        multicast_scouting=args.scouting,
        config_file=args.zenoh_config,
    )


def add_world_args(p: argparse.ArgumentParser) -> None:
    """Add the arguments ``mascot world`` and ``mascot launch`` share (the clock, the
    radio's fault model, the horizon, the timeouts; :class:`~mascot.runtime.options.RunOptions`).

    Parameters
    ----------
    p
        The subcommand's parser.
    """
    p.add_argument(
        "--clock",
        choices=["lockstep", "realtime"],
        default="lockstep",
        help="lockstep (default: deterministic, waits for every agent) or realtime (wall clock)",
    )
    p.add_argument(
        "--pace",
        type=float,
        default=None,
        metavar="X",
        help="lockstep: at most X times real time (default: as fast as the agents answer)",
    )
    p.add_argument(
        "--drop-rate", type=float, default=0.0, help="probability a message is lost (seeded)"
    )
    p.add_argument("--delay", type=float, default=0.0, help="extra message latency (s)")
    p.add_argument(
        "--jitter",
        type=float,
        default=0.0,
        metavar="S",
        help="variable message latency: each message a further U[0, S] s late, per-link "
        "order kept (seeded with --seed; default 0)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the drop and jitter generator")
    p.add_argument(
        "--horizon", type=float, default=None, help="simulated seconds (default: the scenario's)"
    )
    p.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    p.add_argument(
        "--start-timeout",
        type=float,
        default=60.0,
        help="seconds to wait for every agent (default 60)",
    )
    p.add_argument(
        "--answer-timeout",
        type=float,
        default=None,
        help="seconds an agent may take to answer its tick before it is taken for lost "
        "(default 10 lockstep, 1 realtime)",
    )
    p.add_argument(
        "--checkpoint",
        type=float,
        default=5.0,
        metavar="SECONDS",
        help="write the run files every SECONDS of wall time while running, so that a "
        "killed world leaves the part that ran (default 5; 0: never)",
    )


def run_options(args: argparse.Namespace) -> dict[str, Any]:
    """The shared run options of the parsed arguments, validated
    (:meth:`~mascot.runtime.options.RunOptions.from_args`).

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..runtime.options import RunOptions

    return RunOptions.from_args(args)


def secret_arg(p: argparse.ArgumentParser) -> None:
    """Add ``--secret-file`` (read by :func:`secret_of`).

    Parameters
    ----------
    p
        The command's parser.
    """
    p.add_argument(
        "--secret-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="the team's shared secret (first line; mode 600), used to authenticate every "
        "payload; default $MASCOT_SECRET, else none (docs/runtime.md, threat model)",
    )


def secret_of(args: argparse.Namespace) -> bytes | None:
    """The team's secret: ``--secret-file``, else ``$MASCOT_SECRET``, else None
    (:func:`~mascot.runtime.auth.load_secret`).

    Parameters
    ----------
    args
        The parsed command line (its ``secret_file``).
    """
    from ..runtime.auth import load_secret

    return load_secret(args.secret_file)


# ----------------------------------------------------------------------- agent


def configure_agent(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot agent``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file (the same for every process)")
    p.add_argument("--id", required=True, help="the agent this process runs")
    p.add_argument(
        "--journal",
        type=Path,
        default=None,
        help="journal file: a restarted process replays it and rejoins with its state",
    )
    secret_arg(p)
    bus_args(p, listen_default=None)


def cmd_agent(args: argparse.Namespace) -> int:
    """``mascot agent SCENARIO --id I``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..runtime.agent_node import AgentNode, AgentOptions

    sc = load_scenario(args.scenario)
    bus = bus_config(args, listen_default=None, connect_default=DEFAULT_ENDPOINT)
    team = team_of(args, sc)
    opts = AgentOptions(team=team, bus=bus, journal=args.journal, secret=secret_of(args))
    node = AgentNode(sc, str(args.id), opts)
    timestamped_logs()
    log.info(
        "agent %s of %s: team %s, connecting to %s",
        args.id,
        args.scenario,
        team,
        ", ".join(bus.connect) or "(listening only)",
    )
    return node.run(stop_on_signals())


# ----------------------------------------------------------------------- world


def configure_world(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot world``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    add_world_args(p)
    secret_arg(p)
    bus_args(p, listen_default=DEFAULT_ENDPOINT)


def cmd_world(args: argparse.Namespace) -> int:
    """``mascot world SCENARIO --out DIR``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..run.directory import check_destination
    from ..runtime.world_node import WorldNode, WorldOptions

    run = run_options(args)
    sc = load_scenario(args.scenario)
    check_destination(args.out)
    bus = bus_config(args, listen_default=DEFAULT_ENDPOINT, connect_default=None)
    opts = WorldOptions(
        team=team_of(args, sc), bus=bus, out=args.out, secret=secret_of(args), **run
    )
    timestamped_logs()
    log.info(
        "world of %s: team %s, %s clock, %d agents, listening on %s; files to %s",
        args.scenario,
        opts.team,
        opts.clock,
        len(sc.agents),
        ", ".join(bus.listen) or "(connecting only)",
        args.out,
    )
    return WorldNode(sc, opts).run(stop_on_signals())
