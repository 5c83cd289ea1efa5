"""A custom workspace layout: a ring of stations around a depot, generated in code.

``n`` stations sit evenly on a ring of radius 2 m, the depot in the centre. Robot ``k``
patrols stations ``k`` and ``k + n/2`` (across the ring) and must never enter the depot
(``G !depot``, a safety part of its local task). The example checks the layout, prints
every robot's initial plan (Section IV-D1), simulates a short while and draws the run in
Figure 3's style, straight from memory.

    python examples/custom_layout.py                           # 6 stations, 3 robots
    python examples/custom_layout.py --stations 8 --out out/ring8
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import mascot
from mascot import AgentSpec, RegionSpec, WorkspaceSpec


def ring(stations: int, *, ring_radius: float = 2.0, horizon: float = 20.0) -> mascot.Scenario:
    """``stations`` regions ``S0..`` on a ring, a depot in the middle, ``stations // 2`` robots."""
    if stations < 4 or stations % 2:
        raise ValueError(f"need an even number of stations >= 4, got {stations}")
    angle = [2 * math.pi * k / stations for k in range(stations)]
    regions = [RegionSpec(name="depot", center=(0.0, 0.0), radius=0.5)]
    regions += [
        RegionSpec(
            name=f"S{k}",
            center=(round(ring_radius * math.cos(a), 4), round(ring_radius * math.sin(a), 4)),
            radius=0.25,
        )
        for k, a in enumerate(angle)
    ]
    robots = stations // 2
    ids = [str(k + 1) for k in range(robots)]
    agents = []
    for k, aid in enumerate(ids):
        a = angle[k] + math.pi / stations  # start between two stations, just inside the ring
        agents.append(
            AgentSpec(
                id=aid,
                start=(round(1.4 * math.cos(a), 4), round(1.4 * math.sin(a), 4)),
                neighbors=tuple(i for i in ids if i != aid),
                task=f"GF S{k} & GF S{k + robots} & G !depot",
            )
        )
    return mascot.build_scenario(
        name=f"ring{stations}",
        description=f"{stations} stations on a ring, {robots} robots, a forbidden depot",
        workspace=WorkspaceSpec(center=(0.0, 0.0), radius=ring_radius + 0.6),
        regions=regions,
        agents=agents,
        comm_radius=1.0,
        dwell_time=0.1,
        horizon=horizon,
    )


def main(argv: Sequence[str] | None = None) -> Path:
    """Build the ring, print the plans, simulate, write ``OUT/ring.png``; return its path."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--stations", type=int, default=6, help="stations on the ring, one agent each (6)"
    )
    p.add_argument("--horizon", type=float, default=8.0, help="simulated seconds (8)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/examples/custom_layout"),
        help="run directory to write (out/examples/custom_layout)",
    )
    args = p.parse_args(argv)
    sc = ring(args.stations, horizon=args.horizon)
    for aid, plan in mascot.plan_scenario(sc).items():
        print(f"{plan.notation(f'tau_{aid}')}    cost {plan.cost:.3f}")
    record = mascot.to_record(mascot.simulate(sc))
    times = [args.horizon * f for f in (0.25, 0.5, 1.0)]
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "ring.png"
    mascot.snapshot_panels(record, times, path, dpi=80)
    report = mascot.verify_run(record)
    print(f"verdict: {'ok' if report.ok else 'VIOLATED'}; figure: {path}")
    return path


if __name__ == "__main__":
    main()
