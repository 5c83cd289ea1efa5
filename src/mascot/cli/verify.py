"""``mascot verify RUN_DIR``: judge a recorded run (exit 1 on violations)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot verify``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.add_argument(
        "run_dir", type=Path, help="a run directory (mascot run, mascot launch, or robot logs)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--scenario", type=Path, help="original scenario file to judge against")
    p.add_argument("--strict", action="store_true", help="obligations pending at the end fail")


def run(args: argparse.Namespace) -> int:
    """``mascot verify RUN_DIR [--json] [--scenario FILE] [--strict]``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..verify import main_verify

    return main_verify(args.run_dir, args.json, scenario=args.scenario, strict=args.strict)
