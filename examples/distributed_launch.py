"""A distributed run on one machine: one process per robot over Zenoh (``mascot launch``).

``mascot launch`` starts a world process and one ``mascot agent`` process per robot
(docs/runtime.md), all on this machine, and the world writes the same run files as
``mascot run``. With the default lockstep clock the run is deterministic: this example
checks that the trajectories equal those of the in-process simulator, then verifies the
files (a shortened run, ``--horizon``, is verified as a run of that horizon). It exits 0
when the trajectories agree and the verdict has no violation, else 1. The same agents run
on separate machines with ``mascot world`` / ``mascot agent``.

    python examples/distributed_launch.py                  # the case study, 20 s
    python examples/distributed_launch.py --horizon 3 --out out/dist3
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import mascot

CASE_STUDY = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case_study.toml"


def launch(scenario: Path, out: Path, horizon: float | None, timeout: float = 600.0) -> Path:
    """Run ``mascot launch SCENARIO --out OUT`` (no figures) and return ``OUT``."""
    cmd = [sys.executable, "-m", "mascot.cli", "launch", str(scenario), "--out", str(out)]
    cmd += ["--no-figures"] + ([] if horizon is None else ["--horizon", str(horizon)])
    print("$ mascot", " ".join(cmd[3:]))
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    # 1: the run completed and its verdict lists violations, which main() prints
    if done.returncode not in (0, 1):
        raise RuntimeError(f"mascot launch failed ({done.returncode}):\n{done.stderr}")
    return out


def main(argv: Sequence[str] | None = None) -> bool:
    """Launch, compare with the simulator, verify; return whether the trajectories agree
    and the run has no violation."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenario", type=Path, default=CASE_STUDY, help="the scenario to launch")
    p.add_argument(
        "--horizon",
        type=float,
        default=None,
        help="simulated seconds, at most the scenario's (default: the scenario's horizon)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("out/examples/distributed"), help="the run directory"
    )
    args = p.parse_args(argv)

    distributed = mascot.load_run(launch(args.scenario, args.out, args.horizon))
    local = mascot.to_record(
        mascot.simulate(mascot.load_scenario(args.scenario), horizon=args.horizon)
    )
    same = all(
        np.array_equal(distributed.trajectories[a].x, local.trajectories[a].x)
        and np.array_equal(distributed.trajectories[a].y, local.trajectories[a].y)
        for a in local.agents
    )
    logs = sorted(p.name for p in (args.out / "logs").glob("*.log"))
    print(f"processes' logs: {', '.join(logs)}")
    print(f"trajectories equal to the in-process simulator: {same}")
    report = mascot.verify_run(distributed)
    print(report.format_text().splitlines()[0])
    return same and report.ok


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
