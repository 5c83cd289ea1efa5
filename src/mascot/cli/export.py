"""``mascot export RUN_DIR --mcap FILE``: a run as a ROS 2 bag in MCAP (docs/export.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot export``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument("run_dir", type=Path, help="a run directory (mascot run, mascot launch)")
    p.add_argument("--mcap", type=Path, required=True, help="ROS 2 bag to write (MCAP file)")


def run(args: argparse.Namespace) -> int:
    """``mascot export``: write the bag, print its path.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..export import export_mcap

    path = export_mcap(args.run_dir, args.mcap)
    if not args.quiet:
        print(path)
    return 0
