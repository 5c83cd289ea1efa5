"""The formation sweep (docs/control.md section 9.10), small: the case study, the repeat
scenario, the unicycle case study and generated scenarios with formations toward followers
with forbidden regions and a mix of robot models. The judge recomputes every formation's
mu/rho at every sample from trajectory.csv (benchmarks/formation_sweep.py, Eq. (3)-(5)
written out at the control points) and asks `mascot verify` for the rest (no agent in a
region its task forbids, every request, every protocol rule)."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from .conftest import ROOT, load_script

sweep = load_script(ROOT / "benchmarks" / "formation_sweep.py")

SEEDS = 3
IDS = [Path(f).stem for f in sweep.FIXED] + [f"generated_s{s}" for s in range(1, SEEDS + 1)]


@functools.cache
def scenario(index: int):
    """Scenario ``index`` of the small sweep, built on first use (not at collection, which
    every parallel worker repeats: drawing the generated ones is seconds of the rule for k)."""
    return sweep.scenario(index, 5, 16, 30.0)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(IDS)), ids=IDS)
def test_every_funnel_holds_at_every_sample_and_verify_is_clean(index, tmp_path):
    sc = scenario(index)
    row = sweep.run_one(sc, tmp_path)
    assert row["verify_ok"], row["violations"]
    assert all(r < 1.0 for r in row["ratios"].values()), row["ratios"]
    assert row["restarts"] == 0


def test_the_sweep_has_formations_toward_forbidden_followers_and_unicycles():
    gen = [scenario(i) for i in range(len(sweep.FIXED), len(IDS))]
    assert any(a.robot.model == "unicycle" for sc in gen for a in sc.agents)
    assert any(
        r.kind == "formation" and "G !" in sc.agent(r.to).task for sc in gen for r in sc.requests
    )


def test_the_judge_sees_a_broken_funnel(tmp_path):
    import shutil

    from mascot.scenario import load_scenario
    from mascot.sim.run import write_outputs
    from mascot.sim.world import simulate

    sc = load_scenario(ROOT / "scenarios" / "paper_case_study.toml")
    write_outputs(simulate(sc, horizon=3.0), tmp_path, figures=False)
    good = sweep.funnel_ratios(tmp_path)
    assert good and max(good.values()) < 1.0
    # move the follower of F43 by 20 cm at one sample: the judge must see it
    bad = tmp_path / "bad"
    shutil.copytree(tmp_path, bad, ignore=shutil.ignore_patterns("bad"))
    lines = (bad / "trajectory.csv").read_text().splitlines()
    for i, line in enumerate(lines):
        f = line.split(",")
        if f[0] == "2.000000" and f[1] == "3":
            f[2] = repr(float(f[2]) + 0.2)
            lines[i] = ",".join(f)
    (bad / "trajectory.csv").write_text("\n".join(lines) + "\n")
    assert max(sweep.funnel_ratios(bad).values()) > 1.0
