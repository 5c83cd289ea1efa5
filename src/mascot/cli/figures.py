"""``mascot figures RUN_DIR``: draw the figures of an existing run directory."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot figures``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("run_dir", type=Path, help="a run directory written by mascot run")
    p.add_argument("--no-animation", action="store_true", help="skip the animation")
    p.add_argument("--snapshots", metavar="T1,T2,...", help="snapshot times (s), e.g. 5,10,30")


def run(args: argparse.Namespace) -> int:
    """``mascot figures RUN_DIR``: print the path of every file drawn.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..run.read import load_run
    from ..viz import parse_snapshot_times, render_all

    times = None if args.snapshots is None else parse_snapshot_times(args.snapshots)
    run = load_run(args.run_dir)
    paths = render_all(run, args.run_dir, times=times, animation=not args.no_animation)
    if not args.quiet:
        for p in paths:
            print(p)
    return 0
