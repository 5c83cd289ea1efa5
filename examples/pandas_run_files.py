"""Reading the run files with pandas (docs/outputs.md): distances, modes, funnels, events.

The run files are plain CSV and JSON lines, so ``pandas.read_csv`` and ``pandas.read_json``
read them directly; ``mascot.to_pandas`` gives the same tables with the right types (agent
ids stay strings) from a run directory or straight from a simulation. Needs pandas
(``pip install 'mascot[pandas]'``).

    python examples/pandas_run_files.py                    # simulate the case study first
    python examples/pandas_run_files.py --run out/case_study   # an existing run directory
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

import mascot


def analyse(run_dir: Path) -> dict[str, pd.DataFrame]:
    """Per-agent distance and time in formation, per-formation funnel use, event counts."""
    # 1. The files themselves, with pandas alone. Ids are strings: keep them so.
    traj = pd.read_csv(run_dir / "trajectory.csv", dtype={"agent": str}, keep_default_na=False)
    form = pd.read_csv(
        run_dir / "formation.csv",
        dtype={"leader": str, "follower": str},
        true_values=["true"],
        false_values=["false"],
    )
    events = pd.read_json(run_dir / "events.jsonl", lines=True, dtype=False)

    # 2. Per agent: path length, and the share of samples in form mode (Figure 2's modes).
    step = traj.groupby("agent")[["x", "y"]].diff().fillna(0.0)
    traj["step"] = np.hypot(step["x"], step["y"])
    agents = traj.groupby("agent").agg(
        distance_m=("step", "sum"), form_share=("mode", lambda m: (m == "form").mean())
    )

    # 3. Per formation: how much of the funnel rho(t) of Eq. (5) the error mu(t) used.
    form["ratio"] = form["mu"] / form["rho"]
    formations = form.groupby("request").agg(
        follower=("follower", "first"),
        rows=("t", "size"),
        max_mu_over_rho=("ratio", "max"),
        h_always=("h", "all"),
    )

    # 4. What happened, by event type.
    kinds = events["type"].value_counts().rename_axis("type").to_frame("count")

    # mascot.to_pandas reads the same tables (and so does record.to_pandas() in memory).
    frames = mascot.to_pandas(run_dir)
    assert frames.trajectory[["t", "x", "y"]].equals(traj[["t", "x", "y"]])
    return {"agents": agents, "formations": formations, "events": kinds}


def main(argv: Sequence[str] | None = None) -> dict[str, pd.DataFrame]:
    """Analyse ``--run`` (or a fresh case-study run in ``--out``) and print the tables."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--run", type=Path, default=None, help="an existing run directory")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/examples/pandas_run"),
        help="where to simulate the case study when --run is not given (out/examples/pandas_run)",
    )
    p.add_argument("--horizon", type=float, default=None, help="simulated seconds (20)")
    args = p.parse_args(argv)
    run_dir = args.run
    if run_dir is None:
        result = mascot.simulate(mascot.load_case_study(), horizon=args.horizon)
        mascot.write_outputs(result, args.out, figures=False)
        run_dir = args.out
    tables = analyse(run_dir)
    with pd.option_context("display.width", 100, "display.precision", 3):
        for name, table in tables.items():
            print(f"\n{name}\n{table}")
    return tables


if __name__ == "__main__":
    main()
