"""Case III end to end: `repeat` requests are sent again after the previous round finished."""

from __future__ import annotations

from pathlib import Path

import pytest

from mascot.run import load_run
from mascot.scenario import load_scenario
from mascot.sim.run import write_outputs
from mascot.sim.world import simulate

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "repeat_requests.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repeat")
    write_outputs(simulate(load_scenario(SCENARIO)), out, figures=False)
    return load_run(out)


@pytest.mark.parametrize("name", ["S12", "S21"])
def test_rounds_follow_each_other(run, name):
    rounds = [r for r in run.summary["requests"] if r["name"] == name]
    assert len(rounds) >= 2
    assert [r["round"] for r in rounds] == [f"{name}#{k + 1}" for k in range(len(rounds))]
    for prev, nxt in zip(rounds, rounds[1:], strict=False):
        assert prev["finished_at"] is not None
        assert nxt["sent_at"] > prev["finished_at"]  # Case III: only after it finished
    for r in rounds:
        assert r["sent_at"] <= r["confirmed_at"] <= r["finished_at"]


def test_the_server_serves_every_round(run):
    done = [e["round"] for e in run.events if e["type"] == "service_done" and e["request"] == "S12"]
    assert done == sorted(set(done)) and len(done) >= 2
