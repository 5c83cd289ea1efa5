"""``mascot figures RUN_DIR``: draw the figures of an existing run directory."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot figures``."""
    p.add_argument("run_dir", type=Path, help="a run directory written by mascot run")
    p.add_argument("--no-animation", action="store_true", help="skip the animation")


def run(args: argparse.Namespace) -> int:
    """``mascot figures RUN_DIR``: print the path of every file drawn."""
    from ..runfiles import load_run
    from ..viz import render_all

    paths = render_all(load_run(args.run_dir), args.run_dir, animation=not args.no_animation)
    if not args.quiet:
        for p in paths:
            print(p)
    return 0
