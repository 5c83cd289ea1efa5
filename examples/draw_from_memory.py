"""A run verified and drawn straight from memory: no trajectory.csv, no events.jsonl.

``mascot.simulate`` returns the run's ``RunRecord``, equal to what ``mascot verify`` and
``mascot figures`` would read from the files, so the figures of Section V (Figure 3's
snapshots, Figure 4's engagement chart and formation errors) are drawn without writing the
run first. Only the figures are written.

    python examples/draw_from_memory.py                    # the case study, 20 s
    python examples/draw_from_memory.py --horizon 7 --out out/quick
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import mascot


def main(argv: Sequence[str] | None = None) -> list[Path]:
    """Simulate the case study, print the verification, write its figures; return them."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--horizon", type=float, default=None, help="simulated seconds (20)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/examples/draw_from_memory"),
        help="directory for the figures (out/examples/draw_from_memory)",
    )
    args = p.parse_args(argv)

    scenario = mascot.load_case_study()
    record = mascot.simulate(scenario, horizon=args.horizon)  # what load_run would give

    print(mascot.verify_run(record).format_text())

    args.out.mkdir(parents=True, exist_ok=True)
    end = record.t_end
    times = [t for t in (4.2, 10.5, 17.0, 20.0) if t < end] + [end]  # Figure 3, clipped
    written = [args.out / "snapshots.png", args.out / "engagement.png"]
    mascot.snapshot_panels(record, times, written[0], dpi=80)
    mascot.engagement_chart(record, written[1], dpi=80)
    for name, trace in record.formations.items():  # Figure 4 right: mu_ij against rho_ij
        path = args.out / f"formation_{name}.png"
        mascot.formation_error(record, name, path, dpi=80)
        written.append(path)
        print(f"{name}: follower {trace.follower}, max mu/rho = {max(trace.mu / trace.rho):.3f}")
    print("wrote", ", ".join(str(p) for p in written))
    return written


if __name__ == "__main__":
    main()
