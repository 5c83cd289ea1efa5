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
    p.add_argument(
        "--tolerance",
        metavar="NAME=VALUE",
        action="append",
        type=_tolerance,
        default=[],
        help="set one slack of the comparisons (repeatable), e.g. numeric=1e-4 or "
        "distance=0.001; names: " + ", ".join(_names()) + " (docs/verification.md)",
    )


def _names() -> list[str]:
    from dataclasses import fields

    from ..verify import Tolerances

    return [f.name for f in fields(Tolerances)]


def _tolerance(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` of ``--tolerance``: a field of :class:`~mascot.verify.Tolerances` and
    a finite number >= 0 (else argparse's one-line error, exit 2)."""
    import math

    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or name not in _names():
        raise argparse.ArgumentTypeError(
            f"{text!r}: give NAME=VALUE with NAME one of {', '.join(_names())}"
        )
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: a tolerance is a finite number >= 0")
    return name, v


def run(args: argparse.Namespace) -> int:
    """``mascot verify RUN_DIR [--json] [--scenario FILE] [--strict] [--tolerance NAME=VALUE]``.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..verify import Tolerances, main_verify

    given = dict(getattr(args, "tolerance", None) or [])
    return main_verify(
        args.run_dir,
        args.json,
        scenario=args.scenario,
        strict=args.strict,
        tolerances=Tolerances(**given) if given else None,
    )
