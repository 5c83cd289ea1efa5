"""summary.json as a type (mascot.run.summary): built once, in docs/outputs.md's key order,
written once by each writer, read back equal."""

from __future__ import annotations

import json

import pytest

import mascot
from mascot.generate import generate
from mascot.run import Summary, load_run, write_run
from mascot.scenario import parse_scenario

DOCUMENTED = ["scenario", "requests", "agents", "dt", "horizon", "max_normalised_error"]


@pytest.fixture(scope="module")
def small():
    """A 2-agent generated scenario, 2 s."""
    return parse_scenario(generate(2, 4, 1, horizon=2.0), source="small.toml")


def test_the_world_builds_the_summary_in_the_documented_order(small):
    res = mascot.simulate(small)
    assert isinstance(res.summary, Summary)
    assert list(res.summary.to_json()) == DOCUMENTED
    assert list(res.summary.replace(verdict={"ok": True}).to_json()) == [*DOCUMENTED, "verdict"]
    assert res.summary["requests"] == res.summary.requests == res.requests
    assert res.summary.get("runtime") is None and "runtime" not in res.summary


def test_the_summary_read_back_is_equal_and_writes_the_same_bytes(small, tmp_path):
    res = mascot.simulate(small)
    mascot.write_outputs(res, tmp_path / "a", figures=False)
    back = load_run(tmp_path / "a")
    assert back.summary == res.summary
    write_run(tmp_path / "b", back)
    for name in ("summary.json", "trajectory.csv", "events.jsonl", "formation.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_extra_keys_keep_their_place(tmp_path, small):
    res = mascot.simulate(small)
    obj = res.summary.to_json()
    obj = {"note": "by hand", **obj}
    again = Summary.from_json(obj)
    assert list(again.to_json()) == list(obj) and again.extra == {"note": "by hand"}


def test_the_world_takes_the_runtime_part(small):
    from mascot.sim.world import World

    w = World(small)
    for _ in range(5):
        w.step()
    rec = w.result(0.04, runtime={"clock": "lockstep", "seed": (1,)})
    assert rec.summary.runtime == {"clock": "lockstep", "seed": [1]}  # as JSON gives it back
    assert list(rec.summary.to_json())[-1] == "runtime"


def test_mascot_run_writes_summary_json_once_with_its_verdict(small, tmp_path, monkeypatch):
    from mascot.cli.run import run_scenario
    from mascot.run import write

    calls = []
    real = write.write_summary

    def counting(path, summary):
        calls.append(summary)
        return real(path, summary)

    monkeypatch.setattr(write, "write_summary", counting)
    outcome = run_scenario(small, tmp_path / "run", figures=False)
    assert len(calls) == 1 and calls[0].verdict == outcome.report.verdict()
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert list(on_disk) == [*DOCUMENTED, "verdict"]
    assert on_disk["verdict"] == outcome.report.verdict()
