"""``mascot generate``: a random scenario in which every request happens (same seed, same
file); the screening by simulation is :mod:`mascot.sim.generate_checked`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["configure", "run"]

DESCRIPTION = (
    "Write a random scenario in which every request happens: the scenario is drawn (every "
    "task feasible), simulated with the deterministic world, requests that were not sent, "
    "confirmed and finished or whose funnel did not hold are removed and the rest simulated "
    "again, until the run is clean and verify reports no violation; a candidate that does "
    "not get there is replaced by the next draw. Same arguments, same file. --no-check "
    "skips the simulation (only static validity)."
)


def _horizon(text: str) -> float | str:
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is neither 'auto' nor a number") from None
    if not (value > 0.0 and value < 1e6):
        raise argparse.ArgumentTypeError(f"{text!r} is not a horizon in (0, 1e6) s")
    return value


def _count(what: str, low: int) -> Any:
    """An argparse type: a whole number of ``what`` from ``low`` to the scenario format's
    limit (``mascot.scenario.limits``), so that a bad count is blamed on its option."""

    def parse(text: str) -> int:
        from ..scenario import limits

        high = {"agents": limits.MAX_AGENTS, "regions": limits.MAX_REGIONS}[what]
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{value} {what}: between {low} and {high} are allowed"
            )
        return value

    return parse


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a probability in [0, 1]")
    return value


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot generate``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.description = DESCRIPTION
    p.add_argument(
        "--agents", type=_count("agents", 1), required=True, help="number of agents N (1 to 64)"
    )
    p.add_argument(
        "--regions",
        type=_count("regions", 4),
        required=True,
        help="number of regions M (4 to 200)",
    )
    p.add_argument("--seed", type=int, required=True, help="random seed")
    p.add_argument(
        "--horizon",
        type=_horizon,
        default="auto",
        help="horizon (s), or auto (default): the last request's finish plus 5 s, rounded up",
    )
    p.add_argument(
        "--comm-radius", type=float, default=None, help="communication radius (m); default 0.45 R"
    )
    p.add_argument(
        "--services",
        type=_probability,
        default=0.6,
        help="probability of a service request per neighbour pair and direction (0.6)",
    )
    p.add_argument(
        "--formations",
        type=_probability,
        default=0.3,
        help="probability of a formation request per neighbour pair and direction (0.3)",
    )
    p.add_argument(
        "--forbidden-followers",
        type=_probability,
        default=0.0,
        help="probability that a formation may go to a follower whose task forbids a region",
    )
    p.add_argument(
        "--unicycles",
        type=_probability,
        default=0.0,
        help="probability that an agent is a unicycle robot (the rest single integrators)",
    )
    p.add_argument(
        "--no-check",
        action="store_true",
        help="do not simulate: statically valid only (horizon auto becomes 60 s)",
    )
    p.add_argument("--out", type=Path, required=True, help="scenario file to write")


def run(args: argparse.Namespace) -> int:
    """``mascot generate``: write the scenario, print its path (exit 1 if no candidate is
    clean).

    Parameters
    ----------
    args
        The parsed command line.
    """
    import tomllib

    from ..generate import generate, to_toml
    from ..run.write import atomic_write_text
    from ..scenario import parse_scenario

    options = {
        "comm_radius": args.comm_radius,
        "service_probability": args.services,
        "formation_probability": args.formations,
        "forbidden_followers": args.forbidden_followers,
        "unicycles": args.unicycles,
    }
    if args.no_check:
        horizon = 60.0 if args.horizon == "auto" else args.horizon
        data = generate(args.agents, args.regions, args.seed, horizon=horizon, **options)
    else:
        from ..sim.generate_checked import ScreeningError, generate_checked

        def progress(line: str) -> None:
            if not args.quiet:
                print(f"mascot: generate: {line}", file=sys.stderr)

        try:
            data = generate_checked(
                args.agents,
                args.regions,
                args.seed,
                horizon=args.horizon,
                progress=progress,
                **options,
            )
        except ScreeningError as e:
            print(f"mascot generate: {e}", file=sys.stderr)
            return 1
    text = to_toml(data)
    parse_scenario(tomllib.loads(text), source=str(args.out))  # what we write is valid
    atomic_write_text(args.out, text)
    if not args.quiet:
        print(args.out)
    return 0
