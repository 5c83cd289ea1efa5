"""The sweep scripts as campaign files (campaigns/): the same numbers as the scripts."""

from __future__ import annotations

import json

import pytest

from mascot.campaign import Engine, expand, load_campaign, run_campaign, run_case
from mascot.campaign.execute import Task

from .conftest import ROOT, load_script

CAMPAIGNS = ROOT / "campaigns"


def test_patrol_radio_has_the_times_of_the_example(tmp_path, capsys):
    example = load_script(ROOT / "examples" / "scenario_sweep.py", "scenario_sweep_example")
    rows = example.main([])
    capsys.readouterr()
    res = run_campaign(
        load_campaign(CAMPAIGNS / "patrol_radio.toml"), tmp_path / "o", engine=Engine(workers=1)
    )
    for row in res.rows:
        mine = json.loads(row["finish_s"])
        theirs = {
            q["round"]: round(q["finished_at"] - q["sent_at"], 6)
            for q in rows
            if q["r"] == row["comm_radius"]
        }
        assert mine == theirs and row["verdict"] == "pass"
        assert {q["verdict"] for q in rows if q["r"] == row["comm_radius"]} == {"ok"}


@pytest.mark.slow
def test_generated_sizes_has_the_numbers_of_generate_sweep():
    """One case (4 x 15, seed 6, the shortest) against benchmarks/results/generate_sweep.json."""
    ref = json.loads((ROOT / "benchmarks" / "results" / "generate_sweep.json").read_text())
    want = next(r for r in ref if (r["N"], r["M"], r["seed"]) == (4, 15, 6))
    c = load_campaign(CAMPAIGNS / "generated_sizes.toml")
    case = next(k for k in expand(c) if k.params == {"agents": 4, "regions": 15, "seed": 6})
    rec = run_case(Task(c, case))
    row = rec["row"]
    assert row["status"] == "ok", row["error"]
    assert (row["requests"], row["finished"], row["violations"]) == (
        want["requests"],
        want["finished"],
        want["violations"],
    )
    assert round(row["mu_rho_max"] or 0.0, 4) == want["max_mu_over_rho"]
    assert rec["summary"]["horizon"] == want["horizon"]
