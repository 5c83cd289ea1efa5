"""A scenario built in code, swept over the communication radius r.

Two robots patrol a 3 m disk: robot 1 visits A and B forever, robot 2 visits C and D.
Robot 2 asks robot 1 for the service S21 (``F C``); robot 1 asks robot 2 to hold formation
F12 while it reaches B. Requests are sent when the robots are first within r of each other
(Section IV-C), so r decides when the contingent tasks start and finish: with a small r
the robots meet later, and the follower, which knows its leader only within r, keeps the
funnel from what it sensed (docs/control.md section 9).

    python examples/scenario_sweep.py                      # r = 0.6, 1.2, 2.4
    python examples/scenario_sweep.py --radii 1 2 --horizon 10
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import mascot
from mascot import AgentSpec, RegionSpec, RequestSpec, WorkspaceSpec

STATIONS = {"A": (1.6, 0.0), "B": (-1.6, 0.0), "C": (0.0, 1.6), "D": (0.0, -1.6)}


def patrol(comm_radius: float, horizon: float = 12.0) -> mascot.Scenario:
    """The two-robot patrol with radio range ``comm_radius`` (m)."""
    return mascot.build_scenario(
        name=f"patrol_r{comm_radius:g}",
        workspace=WorkspaceSpec(center=(0.0, 0.0), radius=3.0),
        regions=[RegionSpec(name=n, center=c, radius=0.3) for n, c in STATIONS.items()],
        agents=[
            AgentSpec(id="1", start=(1.2, 1.0), neighbors=("2",), task="GF A & GF B"),
            AgentSpec(id="2", start=(-1.2, -1.0), neighbors=("1",), task="GF C & GF D"),
        ],
        requests=[
            RequestSpec(name="S21", from_="2", to="1", kind="service", task="F C"),
            RequestSpec(
                name="F12",
                from_="1",
                to="2",
                kind="formation",
                task="F B",
                offset=(0.4, 0.0),  # p_1 - p_2 should approach (0.4, 0)
                rho0=2.0,  # the funnel rho(t) of Eq. (5): from 2.0 m^2 ...
                rho_inf=0.1,  # ... down to 0.1 m^2
                rate=1.0,
            ),
        ],
        comm_radius=comm_radius,
        dwell_time=0.1,
        horizon=horizon,
    )


def _t(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def main(argv: Sequence[str] | None = None) -> list[dict[str, object]]:
    """Simulate the patrol for every radius; print and return one row per request."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--radii",
        type=float,
        nargs="+",
        default=[0.6, 1.2, 2.4],
        help="communication radii r to try (m; 0.6 1.2 2.4)",
    )
    p.add_argument("--horizon", type=float, default=12.0, help="simulated seconds (12)")
    args = p.parse_args(argv)
    rows: list[dict[str, object]] = []
    print(f"{'r':>5}  {'request':8} {'sent':>6} {'confirmed':>9} {'finished':>8}  verdict")
    for r in args.radii:
        result = mascot.simulate(patrol(r, args.horizon))  # in memory, no files
        record = mascot.to_record(result)
        verdict = "ok" if mascot.verify_run(record).ok else "VIOLATED"
        for q in record.requests:
            rows.append({"r": r, "verdict": verdict, **q})
            print(
                f"{r:5.2f}  {q['name']:8} {_t(q['sent_at']):>6} {_t(q['confirmed_at']):>9} "
                f"{_t(q['finished_at']):>8}  {verdict}"
            )
    return rows


if __name__ == "__main__":
    main()
