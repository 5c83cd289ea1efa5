"""``mascot generate``: a random valid scenario (same seed, same file)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot generate``."""
    p.add_argument("--agents", type=int, required=True, help="number of agents N")
    p.add_argument("--regions", type=int, required=True, help="number of regions M")
    p.add_argument("--seed", type=int, required=True, help="random seed")
    p.add_argument("--horizon", type=float, default=60.0, help="horizon (s)")
    p.add_argument(
        "--comm-radius", type=float, default=None, help="communication radius (m); default 0.45 R"
    )
    p.add_argument("--out", type=Path, required=True, help="scenario file to write")


def run(args: argparse.Namespace) -> int:
    """``mascot generate``: write the scenario, print its path."""
    import tomllib

    from ..errors import ScenarioError
    from ..generate import generate, to_toml
    from ..runfiles import atomic_write_text
    from ..scenario import parse_scenario

    if args.agents < 1 or args.regions < 4:
        raise ScenarioError(str(args.out), "", "need --agents >= 1 and --regions >= 4")
    data = generate(
        args.agents, args.regions, args.seed, horizon=args.horizon, comm_radius=args.comm_radius
    )
    text = to_toml(data)
    parse_scenario(tomllib.loads(text), source=str(args.out))  # what we write is valid
    atomic_write_text(args.out, text)
    if not args.quiet:
        print(args.out)
    return 0
